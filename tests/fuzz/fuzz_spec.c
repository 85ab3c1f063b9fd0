/* fuzz_spec.c: the fit specification reader. */
#include "fio.h"
#include "fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fio_spec spec;
    fio_read_spec(fuzz_file(data, size, ".fit"), &spec, NULL);
    return 0;
}
