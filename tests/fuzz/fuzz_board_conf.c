/* Fuzz target: the board.conf parser (firmware/hal/linux/board_conf.c).
 *
 * Input: byte 0 picks the error buffer size (0..63), the rest is the file's
 * text, passed without a NUL in an exactly sized copy. Invariants: a
 * refusal leaves a terminated message inside the buffer; an accepted file
 * gives terminated strings, a sensor mode inside the frame limits and a
 * store path; parsing the same text twice gives the same answer. */
#include <string.h>

#include "firmware/hal/linux/board_conf.h"
#include "tests/fuzz/fuzz_util.h"

static int terminated(const char *s, size_t cap) { return memchr(s, '\0', cap) != NULL; }

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t err_cap = fuzz_option(data, size, 0) % 64;
    const uint8_t *text = size > 0 ? data + 1 : data;
    size_t len = size > 0 ? size - 1 : 0;
    char *copy = malloc(len ? len : 1);
    char *err = malloc(err_cap ? err_cap : 1);
    FUZZ_CHECK(copy != NULL && err != NULL);
    memcpy(copy, text, len);
    dc_board_conf conf, again;
    int rc = dc_board_conf_parse(&conf, copy, len, "fuzz.conf", err, err_cap);
    if (rc == 0) {
        FUZZ_CHECK(terminated(conf.name, sizeof conf.name) && terminated(conf.serial, sizeof conf.serial));
        FUZZ_CHECK(terminated(conf.store, sizeof conf.store) && terminated(conf.images, sizeof conf.images));
        FUZZ_CHECK(terminated(conf.serial_device, sizeof conf.serial_device));
        FUZZ_CHECK(conf.width >= 1 && conf.height >= 1 && conf.width <= 8192 && conf.height <= 8192);
    } else {
        FUZZ_CHECK(rc == -1);
        FUZZ_CHECK(err_cap == 0 || terminated(err, err_cap));
    }
    char err2[64];
    FUZZ_CHECK(dc_board_conf_parse(&again, copy, len, "fuzz.conf", err2, sizeof err2) == rc);
    free(copy);
    free(err);
    return 0;
}
