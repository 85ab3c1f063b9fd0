/* fuzz_sweep.c: the swept-sine reader (instrument exports: preamble, delimiters, units) and the
 * peak finders on what it accepts (magnitude only, and the modal estimator where the file has a
 * phase). */
#include "fio.h"
#include "fuzz_util.h"

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ident_sweep *s;
    /* with and without a fallback unit, by the input's length */
    fio_sweep_opts o = fio_sweep_opts_default();
    o.has_unit = (int)(size & 1);
    if (fio_read_sweep_opts(fuzz_file(data, size, ".csv"), &o, &s, NULL) == FIO_OK) {
        ident_found_peak found[64];
        int n = 0;
        ident_find_peaks(s, 3, found, 64, &n);
        for (int i = 0; i < n; i++)
            if (!isfinite(found[i].freq) || !(found[i].freq > 0)) abort();   /* a finding */
        ident_peak_opts po = ident_peak_opts_default();
        po.keep_rejected = 1;
        if (ident_estimate_peaks(s, &po, found, 64, &n) != IDENT_OK) abort();
        for (int i = 0; i < n; i++)
            if (!isfinite(found[i].freq) || !(found[i].freq > 0) || !(found[i].quality >= 0 && found[i].quality <= 1) ||
                (found[i].sigma < 0))
                abort();
        ident_sweep_free(s);
    }
    return 0;
}
