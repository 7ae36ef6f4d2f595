/* Shared by the fuzz targets in tests/fuzz/: the invariant check and a
 * small deterministic generator for choices the input drives (chunk sizes,
 * buffer sizes), so every run of one input does exactly the same thing. */
#ifndef DC_FUZZ_UTIL_H
#define DC_FUZZ_UTIL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* An invariant that failed is a finding: say which, then abort so that
 * libFuzzer (and the replay program) treat it as a crash. */
#define FUZZ_CHECK(cond)                                                                                     \
    do {                                                                                                     \
        if (!(cond)) {                                                                                       \
            fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond);                   \
            abort();                                                                                         \
        }                                                                                                    \
    } while (0)

/* xorshift32; never returns to 0 once seeded non-zero. */
static inline uint32_t fuzz_next(uint32_t *state)
{
    uint32_t x = *state ? *state : 0x9E3779B9u;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *state = x;
    return x;
}

/* Splits the input: the first n bytes are options (missing ones read 0). */
static inline uint8_t fuzz_option(const uint8_t *data, size_t size, size_t i) { return i < size ? data[i] : 0; }

#endif
