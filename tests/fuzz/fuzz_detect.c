/* Fuzz target: the detector (firmware/vision/detect.h) on small images.
 *
 * Input: a 6-byte header, then the pixels row by row (missing ones are 0):
 *   0 width - 1 (mod 64), 1 height - 1 (mod 64), 2 low 3 bits: stride
 *     padding, bit 3: arena one 16th of what it needs, bits 4-7: the
 *     padding's grey level;
 *   3 target: cols 2 + bits 0-1, rows 2 + bits 2-3, bit 4 asymmetric,
 *     bit 5 marker (refused for asymmetric grids: a BAD_TARGET case),
 *     bit 6 coded (then cols and rows are 4 + those bits; refused with a
 *     marker, an asymmetric grid, no diameter or one over 7/16 of the pitch);
 *   4 pitch 1 + bits 0-3 mm, diameter (bits 4-7)/16 of the pitch (0: none);
 *   5 polarity (mod 3), bit 2 allow partial grids.
 * The image and the arena are exactly as large as the view and
 * dc_detect_arena_bytes say, so any read or write beyond them is an ASan
 * report. Invariants: status and reason agree with the return value; the
 * dots are inside the image, proper ellipses, strictly row-major on the
 * board; the arena is handed back as it was; and what the camera would
 * send (a DOTS message of the result) passes the wire encoder's checks. */
#include <string.h>

#include "common/wire.h"
#include "firmware/vision/detect.h"
#include "tests/fuzz/fuzz_util.h"

#define HEADER 6
#define SIDE_MAX 64
#define DOTS_MAX 49 /* a 7 x 7 coded board */

static dc_dot dots[DOTS_MAX + 1];
static dc_wire_dot wire_dots[DOTS_MAX];
static uint8_t wire_out[DC_DOTS_FIXED_SIZE + DOTS_MAX * DC_DOT_SIZE];

static void check_dot(const dc_dot *d, const dc_dot *prev, const dc_image *img, const dc_target *t)
{
    FUZZ_CHECK(d->row >= 0 && d->row < t->rows && d->col >= 0 && d->col < t->cols);
    if (prev != NULL)
        FUZZ_CHECK(d->row > prev->row || (d->row == prev->row && d->col > prev->col));
    const dc_blob *e = &d->ellipse;
    FUZZ_CHECK(e->u >= -DC_Q16_HALF && e->u <= (int64_t)img->width * DC_Q16_ONE - DC_Q16_HALF);
    FUZZ_CHECK(e->v >= -DC_Q16_HALF && e->v <= (int64_t)img->height * DC_Q16_ONE - DC_Q16_HALF);
    FUZZ_CHECK(e->minor >= 0 && e->major >= e->minor);
    FUZZ_CHECK(e->angle_deg >= 0 && e->angle_deg < 180 * DC_Q16_ONE);
    FUZZ_CHECK(e->residual >= 0);
    FUZZ_CHECK(e->polarity == DC_POLARITY_DARK || e->polarity == DC_POLARITY_LIGHT);
}

/* The camera's next step: the result as a DOTS message. */
static void check_encodes(const dc_image *img, const dc_detect_result *res)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_DOTS;
    m.u.dots.status = (uint8_t)res->status;
    m.u.dots.reason = (uint8_t)res->reason;
    m.u.dots.width = (uint16_t)img->width;
    m.u.dots.height = (uint16_t)img->height;
    m.u.dots.dot_count = (uint16_t)res->dot_count;
    m.u.dots.candidate_count = (uint16_t)(res->candidate_count > 0xFFFF ? 0xFFFF : res->candidate_count);
    m.u.dots.dots = wire_dots;
    for (uint32_t i = 0; i < res->dot_count; i++) {
        const dc_blob *e = &dots[i].ellipse;
        dc_wire_dot w = {dots[i].row, dots[i].col, e->u, e->v, e->major, e->minor, e->angle_deg,
                         e->residual, e->contrast, e->edge_points, 0, 0, 0};
        wire_dots[i] = w;
    }
    size_t written = 0;
    FUZZ_CHECK(dc_wire_encode(&m, wire_out, sizeof wire_out, &written) == DC_WIRE_OK);
    FUZZ_CHECK(written == DC_DOTS_FIXED_SIZE + res->dot_count * DC_DOT_SIZE);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < HEADER)
        return 0;
    int32_t width = 1 + data[0] % SIDE_MAX, height = 1 + data[1] % SIDE_MAX;
    int32_t stride = width + (data[2] & 7);
    int tight_arena = (data[2] >> 3) & 1;
    uint8_t padding = (uint8_t)(data[2] & 0xF0);
    dc_target target;
    memset(&target, 0, sizeof target);
    target.cols = (uint16_t)(2 + (data[3] & 3));
    target.rows = (uint16_t)(2 + ((data[3] >> 2) & 3));
    target.kind = (data[3] >> 4) & 1 ? DC_GRID_ASYMMETRIC : DC_GRID_SYMMETRIC;
    target.has_marker = (data[3] >> 5) & 1;
    target.coded = (data[3] >> 6) & 1;
    if (target.coded) {
        target.cols = (uint16_t)(target.cols + 2);
        target.rows = (uint16_t)(target.rows + 2);
    }
    target.pitch_um = 1000 * (1 + (data[4] & 15));
    target.diameter_um = target.pitch_um / 16 * (data[4] >> 4);
    dc_detect_params params = {(dc_polarity)(data[5] % 3), (uint8_t)((data[5] >> 2) & 1)};

    size_t bytes = (size_t)stride * (size_t)(height - 1) + (size_t)width;
    uint8_t *pixels = malloc(bytes);
    FUZZ_CHECK(pixels != NULL);
    memset(pixels, padding, bytes);
    const uint8_t *src = data + HEADER;
    size_t left = size - HEADER;
    for (int32_t y = 0; y < height; y++) {
        uint8_t *row = pixels + (size_t)y * (size_t)stride;
        size_t n = left < (size_t)width ? left : (size_t)width;
        memcpy(row, src, n);
        memset(row + n, 0, (size_t)width - n);
        src += n;
        left -= n;
    }

    dc_image img;
    FUZZ_CHECK(dc_image_init(&img, width, height, stride, pixels) == 0);
    size_t need = dc_detect_arena_bytes(width, height, &target);
    FUZZ_CHECK((need == 0) == (dc_target_validate(&target) != 0));
    size_t cap = need == 0 ? 64 : (tight_arena ? need / 16 : need);
    uint8_t *scratch = malloc(cap);
    FUZZ_CHECK(scratch != NULL);
    dc_arena arena;
    dc_arena_init(&arena, scratch, cap);

    uint32_t total = dc_target_dot_count(&target);
    memset(&dots[total], 0x5A, sizeof dots[total]);
    dc_detect_result res;
    int rc = dc_detect(&img, &target, &params, &arena, dots, total, &res);

#ifdef FUZZ_VERBOSE
    fprintf(stderr, "%dx%d %ux%u: rc %d status %d reason %d dots %u candidates %u peak %zu of %zu\n", width,
            height, target.cols, target.rows, rc, res.status, res.reason, res.dot_count, res.candidate_count,
            res.arena_peak, cap);
#endif
    dc_dot guard;
    memset(&guard, 0x5A, sizeof guard);
    FUZZ_CHECK(memcmp(&dots[total], &guard, sizeof guard) == 0);
    FUZZ_CHECK(arena.used == 0 && res.arena_peak <= cap);
    FUZZ_CHECK(dc_detect_reason_text(res.reason) != NULL);
    if (rc == 0) {
        FUZZ_CHECK(res.status == DC_DETECT_FOUND || res.status == DC_DETECT_PARTIAL);
        FUZZ_CHECK(res.reason == DC_REASON_NONE);
        FUZZ_CHECK(res.status == DC_DETECT_PARTIAL ? params.allow_partial && res.dot_count < total
                                                    : res.dot_count == total);
        FUZZ_CHECK(res.dot_count > 0 && res.dot_count <= res.candidate_count);
        if (target.coded) /* grid_coded.h: never fewer */
            FUZZ_CHECK(res.dot_count >= 20);
        for (uint32_t i = 0; i < res.dot_count; i++)
            check_dot(&dots[i], i > 0 ? &dots[i - 1] : NULL, &img, &target);
    } else {
        FUZZ_CHECK(rc == -1);
        FUZZ_CHECK(res.status == DC_DETECT_NOT_FOUND && res.reason != DC_REASON_NONE);
        FUZZ_CHECK(res.reason <= DC_REASON_BAD_ARGUMENT);
        res.dot_count = 0;
        if (need == 0)
            FUZZ_CHECK(res.reason == DC_REASON_BAD_TARGET || res.reason == DC_REASON_BAD_IMAGE);
        if (tight_arena && res.reason != DC_REASON_BAD_TARGET)
            FUZZ_CHECK(res.reason == DC_REASON_ARENA_TOO_SMALL || res.reason == DC_REASON_BAD_IMAGE);
    }
    check_encodes(&img, &res);
    free(scratch);
    free(pixels);
    return 0;
}
