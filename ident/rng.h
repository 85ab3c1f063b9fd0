/* rng.h: the seeded pseudo-random numbers of the toolkit (splitmix64): reproducible across
 * platforms and thread counts, so the same seed gives the same data and the same fit. */
#ifndef IDENT_RNG_H
#define IDENT_RNG_H

#include "flex.h"

#include <math.h>
#include <stdint.h>

static inline uint64_t ident_rng_next(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static inline double ident_rng_uniform(uint64_t *state)
{
    return (double)(ident_rng_next(state) >> 11) / 9007199254740992.0;
}

/* Standard normal (Box-Muller; one of the pair). */
static inline double ident_rng_normal(uint64_t *state)
{
    double u = ident_rng_uniform(state), v = ident_rng_uniform(state);
    return sqrt(-2 * log(1 - u)) * cos(2 * FLEX_PI * v);
}

#endif
