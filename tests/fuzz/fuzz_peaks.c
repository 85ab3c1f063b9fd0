/* fuzz_peaks.c: the measured-peaks CSV reader, and pairing on what it accepts. */
#include "fuzz_util.h"
#include "peaks.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[512];
    ident_data *d = ident_data_read(fuzz_file(data, size, ".csv"), 3, 1, err, sizeof err);
    if (d) {
        static const double freq[7] = { 0, 0, 0, 2.79, 8.25, 12.7, 13.3 };
        static const char fam[7] = { 't', 'r', 'r', 't', 'r', 'r', 't' };
        double *w = malloc((size_t)d->npeaks * sizeof *w);
        int mode_of[IDENT_MAX_PEAKS_PER_CONFIG];
        for (int k = 0; w && k < d->npeaks; k++) w[k] = 1;
        for (int c = 0; w && c < d->nconfigs; c++) ident_pair_config(d, &d->configs[c], w, 7, freq, fam, mode_of);
        free(w);
    }
    ident_data_free(d);
    return 0;
}
