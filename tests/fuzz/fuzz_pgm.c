/* Fuzz target: the PGM header parser of the file camera
 * (firmware/hal/linux/camera_file.c, dc_linux_pgm_parse).
 *
 * Input: the file's bytes, in an exactly sized heap copy, so any read past
 * the end is an ASan report. Invariants: an accepted header gives a size in
 * 1..8192 and a pixel offset inside the input (or just at its end); a
 * refusal always names its reason; a header accepted once is accepted again
 * with the same answer when the pixels are cut off (the parser must never
 * look at them). */
#include <string.h>

#include "firmware/hal/linux/linux.h"
#include "tests/fuzz/fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *copy = malloc(size ? size : 1);
    FUZZ_CHECK(copy != NULL);
    memcpy(copy, data, size);
    int32_t w = -1, h = -1;
    size_t offset = 0;
    const char *why = NULL;
    int rc = dc_linux_pgm_parse(copy, size, &w, &h, &offset, &why);
    if (rc == 0) {
        FUZZ_CHECK(why == NULL);
        FUZZ_CHECK(w >= 1 && h >= 1 && w <= 8192 && h <= 8192);
        FUZZ_CHECK(offset >= 4 && offset <= size);
        int32_t w2, h2;
        size_t offset2;
        FUZZ_CHECK(dc_linux_pgm_header(copy, offset, &w2, &h2, &offset2) == 0);
        FUZZ_CHECK(w2 == w && h2 == h && offset2 == offset);
    } else {
        FUZZ_CHECK(rc == -1 && why != NULL && why[0] != '\0');
    }
    free(copy);
    return 0;
}
