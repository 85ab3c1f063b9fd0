/* peaks.h: measured resonance peaks (interface.md, "flexid fit"): one row per peak, grouped
 * into configurations; and their pairing with model modes. */
#ifndef IDENT_PEAKS_H
#define IDENT_PEAKS_H

#include "flex.h"

#include <stddef.h>

enum { IDENT_IDLEN = 64, IDENT_MAX_PEAKS_PER_CONFIG = 64 };

typedef struct {
    int config;          /* index into ident_data.configs */
    double freq;         /* model units (normalized) after unit conversion, > 0 */
    double sigma;        /* standard uncertainty in the same unit; 0 = not given */
    char family;         /* 't', 'r' or 0 (either) */
    int pin;             /* model mode number (1-based) it must pair with; 0 = free */
    int line;            /* line in the file, for messages */
} ident_peak;

typedef struct {
    char id[IDENT_IDLEN];
    double deg[FLEX_MAX_JOINTS];   /* joint angles, degrees */
    unsigned locks;                /* lock bit set */
    int npeaks;
    int *peak;                     /* indices into ident_data.peaks, in input order */
    int line;                      /* first line of the config */
} ident_config;

typedef struct {
    char path[256];
    int njoints;
    int npeaks, nconfigs;
    ident_peak *peaks;
    ident_config *configs;
    int *peak_index;               /* storage behind configs[].peak */
    int has_sigma;
    char comments[4096];           /* the file's leading # comments (provenance, truth) */
} ident_data;

/* Read a measured-peaks CSV ("-" = stdin). Frequencies are divided by `unit` (model units per
 * file unit: 1 for normalized data, omega/(2 pi) for Hz, omega for rad/s). Returns NULL with
 * "FILE:LINE: what" in err on any malformed input. */
ident_data *ident_data_read(const char *path, int njoints, double unit, char *err, size_t errlen);
void ident_data_free(ident_data *d);   /* NULL-safe */
/* A copy without configuration `config` (for leave-one-out); NULL on allocation failure. */
ident_data *ident_data_without(const ident_data *d, int config);

/* Penalty for a peak the model cannot pair, in units of a squared weighted relative residual:
 * as costly as being off by 100%, so a fit always prefers to explain a peak. */
#define IDENT_UNPAIRED_COST 1.0

/* Pair the peaks of one configuration with distinct non-rigid, stable model modes of a
 * compatible family, minimizing the summed squared weighted relative error (exact assignment);
 * a peak may stay unpaired at IDENT_UNPAIRED_COST. weight[k] multiplies the relative error of
 * peak k. mode_of[k] = 0-based mode or -1. Returns the total cost. */
double ident_pair_config(const ident_data *d, const ident_config *c, const double *weight,
                         int nmodes, const double *freq, const char *family, int *mode_of);

#endif
