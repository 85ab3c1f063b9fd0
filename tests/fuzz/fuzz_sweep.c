/* fuzz_sweep.c: the swept-sine CSV reader and the peak finder on what it accepts. */
#include "fio.h"
#include "fuzz_util.h"

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ident_sweep *s;
    if (fio_read_sweep(fuzz_file(data, size, ".csv"), IDENT_UNIT_NORM, &s, NULL) == FIO_OK) {
        ident_found_peak found[64];
        int n = 0;
        ident_find_peaks(s, 3, found, 64, &n);
        for (int i = 0; i < n; i++)
            if (!isfinite(found[i].freq) || !(found[i].freq > 0)) abort();   /* a finding */
        ident_sweep_free(s);
    }
    return 0;
}
