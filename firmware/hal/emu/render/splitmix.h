/* SplitMix64: the emulator's random numbers. A 64-bit state stepped by the
 * golden ratio and mixed; each user (the renderer's noise and texture, the
 * simulated operator's poses) keeps its own seeded state, so a scenario
 * replays exactly. Header-only: motion.c is outside the renderer library. */
#ifndef DC_EMU_RENDER_SPLITMIX_H
#define DC_EMU_RENDER_SPLITMIX_H

#include <stdint.h>

static inline uint64_t dc_splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1): the top 53 bits over 2^53. */
static inline double dc_splitmix_uniform(uint64_t *state)
{
    return (double)(dc_splitmix64(state) >> 11) * (1.0 / 9007199254740992.0);
}

#endif
