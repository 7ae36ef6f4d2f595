/* Fuzz target: the target spec parser (common/target.h).
 *
 * Input: byte 0 picks the error buffer size, the rest is the spec. The spec
 * is passed without a NUL and the error buffer is exactly as large as
 * asked, so a read past the spec or a write past the buffer is an ASan
 * report. Invariants: a parsed target validates, formats to a canonical
 * spec that re-parses to the same struct and formats to the same string;
 * every object point fits; a coded board's big dots are coded.h's, 1.5x
 * DIAMETER with 0.3 PITCH between; a refusal always leaves a terminated
 * message. Raw structs take their coded flag from byte 15 when there is one. */
#include <string.h>

#include "common/coded.h"
#include "common/target.h"
#include "tests/fuzz/fuzz_util.h"

static void check_same_target(const dc_target *a, const dc_target *b)
{
    FUZZ_CHECK(a->kind == b->kind);
    FUZZ_CHECK(a->cols == b->cols && a->rows == b->rows);
    FUZZ_CHECK(a->pitch_um == b->pitch_um && a->diameter_um == b->diameter_um);
    FUZZ_CHECK(a->has_marker == b->has_marker);
    FUZZ_CHECK(a->coded == b->coded);
}

static void check_parsed(const dc_target *t)
{
    FUZZ_CHECK(dc_target_validate(t) == 0);
    char text[DC_TARGET_SPEC_MAX + 1];
    int n = dc_target_format(t, text, sizeof text);
    FUZZ_CHECK(n > 0 && n <= DC_TARGET_SPEC_MAX);
    FUZZ_CHECK((size_t)n == strlen(text));
    /* One byte short of the string and its NUL must be refused, not overrun. */
    char *tight = malloc((size_t)n);
    FUZZ_CHECK(tight != NULL);
    FUZZ_CHECK(dc_target_format(t, tight, (size_t)n) == -1);
    free(tight);

    dc_target again;
    char err[DC_TARGET_ERR_MAX];
    FUZZ_CHECK(dc_target_parse(text, (size_t)n, &again, err, sizeof err) == 0);
    check_same_target(t, &again);
    char text2[DC_TARGET_SPEC_MAX + 1];
    FUZZ_CHECK(dc_target_format(&again, text2, sizeof text2) == n);
    FUZZ_CHECK(memcmp(text, text2, (size_t)n + 1) == 0);

    /* The far corner is the largest object point; it must not overflow. */
    int32_t x_um = 0, y_um = 0;
    dc_target_object_point(t, t->rows - 1, t->cols - 1, &x_um, &y_um);
    FUZZ_CHECK(x_um > 0 && y_um > 0);
    FUZZ_CHECK(y_um == (int32_t)(t->rows - 1) * t->pitch_um);

    /* A coded board: big dots exactly where coded.h says, 1.5x DIAMETER,
     * with 0.3 PITCH of paper between two of them. */
    if (t->coded) {
        FUZZ_CHECK(t->kind == DC_GRID_SYMMETRIC && !t->has_marker && t->diameter_um > 0);
        FUZZ_CHECK(dc_coded_size_ok(t->cols, t->rows));
        int32_t big = 0;
        for (int32_t r = 0; r < t->rows; r++)
            for (int32_t c = 0; c < t->cols; c++) {
                int is_big = dc_target_dot_is_big(t, r, c);
                FUZZ_CHECK(is_big == dc_coded_bit(t->cols, t->rows, r, c));
                int32_t d = dc_target_dot_diameter_um(t, r, c);
                FUZZ_CHECK(d == (is_big ? (t->diameter_um * 3 + 1) / 2 : t->diameter_um));
                big += is_big;
            }
        FUZZ_CHECK(big > 0 && big < (int32_t)dc_target_dot_count(t));
        FUZZ_CHECK((int64_t)10 * t->pitch_um - 15 * (int64_t)t->diameter_um >= 3 * (int64_t)t->pitch_um);
    } else {
        FUZZ_CHECK(!dc_target_dot_is_big(t, 0, 0));
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    size_t err_cap = data[0] % (DC_TARGET_ERR_MAX + 8);
    const char *spec = (const char *)data + 1;
    size_t len = size - 1;

    char *err = err_cap > 0 ? malloc(err_cap) : NULL;
    dc_target t;
    memset(&t, 0xA5, sizeof t);
    int rc = dc_target_parse(spec, len, &t, err, err_cap);
    FUZZ_CHECK(rc == 0 || rc == -1);
    if (rc == 0) {
        FUZZ_CHECK(len <= DC_TARGET_SPEC_MAX);
        check_parsed(&t);
    } else if (err_cap > 0) {
        FUZZ_CHECK(memchr(err, '\0', err_cap) != NULL);
        FUZZ_CHECK(err_cap == 1 || err[0] != '\0');
    }
    free(err);

    /* The binary form of a target arrives unchecked elsewhere: whatever the
     * bytes, validate and format must agree and never overrun. */
    if (size >= 1 + 15) {
        const uint8_t *b = data + 1;
        dc_target raw;
        raw.kind = (dc_grid_kind)(b[0] % 3);
        raw.cols = (uint16_t)(b[1] | b[2] << 8);
        raw.rows = (uint16_t)(b[3] | b[4] << 8);
        raw.pitch_um = (int32_t)((uint32_t)b[5] | (uint32_t)b[6] << 8 | (uint32_t)b[7] << 16 | (uint32_t)b[8] << 24);
        raw.diameter_um =
            (int32_t)((uint32_t)b[9] | (uint32_t)b[10] << 8 | (uint32_t)b[11] << 16 | (uint32_t)b[12] << 24);
        raw.has_marker = b[13];
        raw.coded = size >= 1 + 16 ? b[14] : 0;
        char text[DC_TARGET_SPEC_MAX + 1];
        int n = dc_target_format(&raw, text, sizeof text);
        FUZZ_CHECK((n < 0) == (dc_target_validate(&raw) != 0));
        if (n > 0) {
            dc_target back;
            FUZZ_CHECK(dc_target_parse(text, (size_t)n, &back, NULL, 0) == 0);
            check_same_target(&raw, &back);
        }
    }
    return 0;
}
