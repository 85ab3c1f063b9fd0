/* fuzz_peaks.c: the measured-peaks CSV reader, and pairing on what it accepts. */
#include "fio.h"
#include "fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ident_data *d;
    if (fio_read_peaks(fuzz_file(data, size, ".csv"), 3, IDENT_UNIT_NORM, &d, NULL) == FIO_OK) {
        static const double freq[7] = { 0, 0, 0, 2.79, 8.25, 12.7, 13.3 };
        static const flex_family fam[7] = { 't', 'r', 'r', 't', 'r', 'r', 't' };
        int np = ident_data_npeaks(d);
        double *w = malloc((size_t)np * sizeof *w), *meas = malloc((size_t)np * sizeof *meas);
        int mode_of[IDENT_MAX_PEAKS_PER_CONFIG];
        for (int k = 0; w && meas && k < np; k++) {
            w[k] = 1;
            meas[k] = ident_data_peak(d, k)->freq;
        }
        for (int c = 0; w && meas && c < ident_data_nconfigs(d); c++)
            ident_pair(d, c, meas, w, 7, freq, fam, IDENT_LOSS_L2, 0.05, 1.0, mode_of);
        free(w);
        free(meas);
        ident_data_free(d);
    }
    return 0;
}
