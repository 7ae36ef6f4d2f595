/* Writes the golden vectors of golden.h into a folder: the one program that
 * makes tests/vectors/, run only by `make vectors` for a deliberate,
 * versioned format change (tests/vectors/README.md). Tests never write
 * vectors.
 *
 *   gen_vectors OUT_DIR [COMMITTED_DIR]
 *
 * writes every vector into OUT_DIR (which must exist) and, given
 * COMMITTED_DIR, prints for each file how the candidate differs from the
 * file of the same name there, so a change is seen before it replaces
 * anything. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/c/common/golden.h"
#include "tests/c/test_file.h"

static int path_of(char *path, size_t cap, const char *dir, const char *name)
{
    int n = snprintf(path, cap, "%s/%s", dir, name);
    return n > 0 && (size_t)n < cap ? 0 : -1;
}

static int write_file(const char *dir, const char *name, const uint8_t *bytes, size_t len)
{
    char path[1024];
    if (path_of(path, sizeof path, dir, name) != 0)
        return -1;
    FILE *f = fopen(path, "wb");
    if (f == NULL)
        return -1;
    size_t n = fwrite(bytes, 1, len, f);
    return fclose(f) == 0 && n == len ? 0 : -1;
}

/* Length of the file, -1 when it is missing, -2 when it is over cap. */
static long read_file(const char *dir, const char *name, uint8_t *buf, size_t cap)
{
    char path[1024];
    if (path_of(path, sizeof path, dir, name) != 0)
        return -1;
    return dc_test_read_file(path, buf, cap);
}

static void describe_change(const char *dir, const char *name, const uint8_t *bytes, size_t len)
{
    static uint8_t old[GOLDEN_MAX_VECTOR];
    long n = read_file(dir, name, old, sizeof old);
    if (n == -1) {
        printf("%-20s new, %zu bytes\n", name, len);
        return;
    }
    if (n < 0) {
        printf("%-20s the committed file is over %d bytes; replaced by %zu bytes\n", name,
               GOLDEN_MAX_VECTOR, len);
        return;
    }
    size_t common = (size_t)n < len ? (size_t)n : len, at = 0;
    while (at < common && old[at] == bytes[at])
        at++;
    if ((size_t)n == len && at == len)
        printf("%-20s unchanged (%zu bytes)\n", name, len);
    else
        printf("%-20s %ld -> %zu bytes, first difference at offset %zu\n", name, n, len, at);
}

static int emit(const char *out_dir, const char *committed, const char *name, const uint8_t *bytes,
                size_t len)
{
    if (committed != NULL)
        describe_change(committed, name, bytes, len);
    if (write_file(out_dir, name, bytes, len) != 0) {
        fprintf(stderr, "gen_vectors: cannot write %s/%s\n", out_dir, name);
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: %s OUT_DIR [COMMITTED_DIR]\n", argv[0]);
        return 2;
    }
    const char *out_dir = argv[1], *committed = argc == 3 ? argv[2] : NULL;
    golden_build_record();
    if (golden_record_len == 0) {
        fprintf(stderr, "gen_vectors: the golden record does not encode\n");
        return 1;
    }
    static golden_case cases[GOLDEN_COUNT];
    golden_messages(cases);
    static uint8_t frame[GOLDEN_MAX_VECTOR];
    for (int i = 0; i < GOLDEN_COUNT; i++) {
        size_t n = golden_frame(&cases[i], frame, sizeof frame);
        if (n == 0) {
            fprintf(stderr, "gen_vectors: %s does not encode\n", cases[i].file);
            return 1;
        }
        if (emit(out_dir, committed, cases[i].file, frame, n) != 0)
            return 1;
    }
    return emit(out_dir, committed, "calib_record.bin", golden_record, golden_record_len) != 0;
}
