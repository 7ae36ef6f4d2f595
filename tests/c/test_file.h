/* Reading a whole file, for the tests and for gen_vectors, which is built
 * without cmocka (so it cannot include test_util.h). */
#ifndef DC_TEST_FILE_H
#define DC_TEST_FILE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* The length of the file at path, of at most cap bytes read into buf; -1
 * when it cannot be opened, -2 when it holds more than cap bytes. */
static inline long dc_test_read_file(const char *path, uint8_t *buf, size_t cap)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return -1;
    size_t n = fread(buf, 1, cap, f);
    int more = fgetc(f) != EOF;
    fclose(f);
    return more ? -2 : (long)n;
}

#endif
