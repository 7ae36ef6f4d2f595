/* Shared includes for the cmocka tests. cmocka needs these before it. */
#ifndef DC_TEST_UTIL_H
#define DC_TEST_UTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "tests/c/test_file.h"

/* Most test programs' main() only lists their tests, run as one group with
 * no group setup: DC_TEST_MAIN(cmocka_unit_test(a), cmocka_unit_test(b)). */
#define DC_TEST_MAIN(...)                                                                                      \
    int main(void)                                                                                             \
    {                                                                                                          \
        const struct CMUnitTest tests[] = {__VA_ARGS__};                                                       \
        return cmocka_run_group_tests(tests, NULL, NULL);                                                      \
    }

/* A fake link's read: up to cap bytes of what a test queued in in[0..len),
 * from *pos on; how many. */
static inline int32_t dc_test_link_take(const uint8_t *in, size_t len, size_t *pos, uint8_t *buf, size_t cap)
{
    size_t n = len - *pos;
    if (n > cap)
        n = cap;
    memcpy(buf, in + *pos, n);
    *pos += n;
    return (int32_t)n;
}

/* Reads a whole file of at most cap bytes; returns its length or -1. The
 * path is relative to $DOTCAL_VECTORS (default tests/vectors). */
static inline long dc_test_read_vector(const char *name, uint8_t *buf, size_t cap)
{
    const char *dir = getenv("DOTCAL_VECTORS");
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir ? dir : "tests/vectors", name);
    long n = dc_test_read_file(path, buf, cap);
    return n < 0 ? -1 : n;
}

#endif
