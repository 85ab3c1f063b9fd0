/* fuzz_sweep.c: the swept-sine CSV reader and the peak finders (magnitude only, and the modal
 * estimator where the file has a phase) on what it accepts. */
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
        ident_peak_opts o = ident_peak_opts_default();
        o.keep_rejected = 1;
        if (ident_estimate_peaks(s, &o, found, 64, &n) != IDENT_OK) abort();
        for (int i = 0; i < n; i++)
            if (!isfinite(found[i].freq) || !(found[i].freq > 0) || !(found[i].quality >= 0 && found[i].quality <= 1) ||
                (found[i].sigma < 0))
                abort();
        ident_sweep_free(s);
    }
    return 0;
}
