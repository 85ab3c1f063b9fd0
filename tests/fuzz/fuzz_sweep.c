/* fuzz_sweep.c: the swept-sine CSV reader and the peak finder on what it accepts. */
#include "fuzz_util.h"
#include "sweep.h"

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[512];
    ident_sweep *s = ident_sweep_read(fuzz_file(data, size, ".csv"), 1, err, sizeof err);
    if (s) {
        ident_found_peak found[64];
        int n = ident_find_peaks(s, 3, found, 64);
        for (int i = 0; i < n; i++)
            if (!isfinite(found[i].freq) || !(found[i].freq > 0)) abort();   /* a finding */
    }
    ident_sweep_free(s);
    return 0;
}
