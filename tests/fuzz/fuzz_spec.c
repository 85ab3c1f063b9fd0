/* fuzz_spec.c: the fit specification reader. */
#include "fuzz_util.h"
#include "spec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[512];
    static ident_spec spec;
    ident_spec_read(fuzz_file(data, size, ".fit"), &spec, err, sizeof err);
    return 0;
}
