/* Fuzz target: the calibration record (common/calib.h): validate, decode,
 * encode and the camera's undistortion.
 *
 * Input: byte 0 options (bit 0: seal the record, i.e. write the right
 * total_length and CRC so the field checks are reached; bit 1: build the
 * record from the next 12 bytes instead, see build_record; bits 2-7: the
 * number of points to undistort), then the record, then the points, 8
 * bytes each (u, v as i32 Q16.16) at the end of the input.
 * Invariants: decode and validate agree; a valid record re-encodes to the
 * same bytes (exactly, when it holds only the sections the encoder knows),
 * its stored CRC is the CRC of the rest, one byte less is refused; every
 * table node undistorts exactly onto its own offset; any point, however
 * far outside the image, undistorts without overflow. */
#include <string.h>

#include "common/calib.h"
#include "common/crc32c.h"
#include "common/image.h"
#include "tests/fuzz/fuzz_record.h"
#include "tests/fuzz/fuzz_util.h"

static uint8_t again[DC_CALIB_MAX_SIZE];

static void check_same_calib(const dc_calib *a, const dc_calib *b)
{
    FUZZ_CHECK(a->sequence == b->sequence && strcmp(a->serial, b->serial) == 0);
    FUZZ_CHECK(a->width == b->width && a->height == b->height && a->model == b->model);
    FUZZ_CHECK(a->fx == b->fx && a->fy == b->fy && a->cx == b->cx && a->cy == b->cy && a->skew == b->skew);
    FUZZ_CHECK(memcmp(a->dist, b->dist, sizeof a->dist) == 0);
    FUZZ_CHECK(a->has_pose == b->has_pose && a->has_table == b->has_table);
    if (a->has_pose) {
        FUZZ_CHECK(memcmp(a->rotation, b->rotation, sizeof a->rotation) == 0);
        FUZZ_CHECK(memcmp(a->translation_mm, b->translation_mm, sizeof a->translation_mm) == 0);
    }
    if (a->has_table) {
        FUZZ_CHECK(a->table_step_px == b->table_step_px);
        FUZZ_CHECK(a->table_nodes_x == b->table_nodes_x && a->table_nodes_y == b->table_nodes_y);
        FUZZ_CHECK(memcmp(a->table_data, b->table_data, 8u * a->table_nodes_x * a->table_nodes_y) == 0);
    }
}

static void check_nodes(const dc_calib *c)
{
    for (uint32_t iy = 0; iy < c->table_nodes_y; iy++) {
        for (uint32_t ix = 0; ix < c->table_nodes_x; ix++) {
            int64_t x = (int64_t)ix * c->table_step_px, y = (int64_t)iy * c->table_step_px;
            if (x > 32767 || y > 32767)
                continue; /* not a Q16.16 pixel position */
            dc_q16 du, dv, u, v;
            dc_calib_table_node(c, ix, iy, &du, &dv);
            FUZZ_CHECK(dc_calib_undistort(c, (dc_q16)(x << 16), (dc_q16)(y << 16), &u, &v) == 0);
            FUZZ_CHECK(u == dc_sat32((x << 16) + du) && v == dc_sat32((y << 16) + dv));
        }
    }
}

static void check_valid(const uint8_t *rec, size_t len, const uint8_t *points, size_t points_len)
{
    dc_calib c;
    FUZZ_CHECK(dc_calib_decode(rec, len, &c) == DC_CALIB_OK);
    FUZZ_CHECK(dc_calib_stored_crc(rec, len) == dc_crc32c(rec, len - 4));
    FUZZ_CHECK(c.width >= 1 && c.height >= 1 && c.serial[0] != '\0');

    size_t written = 0;
    FUZZ_CHECK(dc_calib_encode(&c, again, sizeof again, &written) == DC_CALIB_OK);
    FUZZ_CHECK(written == dc_calib_encoded_size(&c));
    if (fuzz_record_known_sections(rec, len))
        FUZZ_CHECK(written == len && memcmp(again, rec, len) == 0);
    else
        FUZZ_CHECK(written < len);
    size_t ignored = 0;
    FUZZ_CHECK(dc_calib_encode(&c, again, written - 1, &ignored) == DC_CALIB_E_SPACE);
    FUZZ_CHECK(dc_calib_encode(&c, again, sizeof again, &written) == DC_CALIB_OK);
    dc_calib back;
    FUZZ_CHECK(dc_calib_decode(again, written, &back) == DC_CALIB_OK);
    check_same_calib(&c, &back);

    dc_q16 u, v;
    if (!c.has_table) {
        FUZZ_CHECK(dc_calib_undistort(&c, 0, 0, &u, &v) == -1);
        return;
    }
    check_nodes(&c);
    static const dc_q16 extremes[] = {INT32_MIN, -1, 0, 1, INT32_MAX};
    for (size_t i = 0; i < 5; i++)
        for (size_t j = 0; j < 5; j++)
            FUZZ_CHECK(dc_calib_undistort(&c, extremes[i], extremes[j], &u, &v) == 0);
    for (size_t at = 0; at + 8 <= points_len; at += 8) {
        dc_q16 pu = (dc_q16)dc_get_u32le(points + at), pv = (dc_q16)dc_get_u32le(points + at + 4);
        FUZZ_CHECK(dc_calib_undistort(&c, pu, pv, &u, &v) == 0);
    }
}

/* Q16 px per cell of build_record's affine field: within the offset limit
 * at the far node. */
static int64_t affine_slope(uint8_t byte, uint32_t nodes, int64_t limit)
{
    return (int64_t)(byte - 128) * limit / (128 * (int64_t)(nodes - 1));
}

/* A valid record with an undistortion table of input-chosen geometry and
 * offsets (random, alternating or at the limit), which byte mutation of a
 * record alone seldom reaches: 12 bytes of parameters. Returns its length. */
static size_t build_record(const uint8_t *p, uint8_t *out, size_t cap)
{
    static uint8_t table[8u * DC_CALIB_TABLE_MAX_NODES];
    dc_calib c;
    memset(&c, 0, sizeof c);
    c.sequence = 1;
    memcpy(c.serial, "FUZZ", 5);
    c.model = DC_CALIB_MODEL_OPENCV5;
    uint32_t step = 1u << (2 + p[0] % 7), nx = 2 + p[1] % 64, ny = 2 + p[2] % 64;
    uint32_t span_x = (nx - 1) * step + 1, span_y = (ny - 1) * step + 1;
    uint32_t w = 1 + (span_x - 1) * p[3] / 255, h = 1 + (span_y - 1) * p[4] / 255;
    c.width = (uint16_t)(w > DC_IMAGE_MAX_WIDTH ? DC_IMAGE_MAX_WIDTH : w);
    c.height = (uint16_t)(h > DC_IMAGE_MAX_HEIGHT ? DC_IMAGE_MAX_HEIGHT : h);
    c.fx = c.fy = (int64_t)1000 << 32;
    c.cx = (int64_t)c.width << 31;
    c.cy = (int64_t)c.height << 31;
    if (p[5] & 1) {
        c.has_pose = 1;
        c.rotation[0] = c.rotation[4] = c.rotation[8] = DC_Q30_ONE;
        c.translation_mm[2] = (int64_t)500 << 32;
    }
    int64_t limit = (int64_t)(c.width > c.height ? c.width : c.height) * DC_Q16_ONE;
    uint32_t rng = (uint32_t)p[6] | (uint32_t)p[7] << 8 | (uint32_t)p[8] << 16 | (uint32_t)p[9] << 24;
    for (uint32_t i = 0; i < nx * ny; i++) {
        int64_t du, dv;
        switch (p[5] >> 1 & 3) {
        case 0: /* random within the limit */
            du = (int64_t)(fuzz_next(&rng) % (uint32_t)(2 * limit + 1)) - limit;
            dv = (int64_t)(fuzz_next(&rng) % (uint32_t)(2 * limit + 1)) - limit;
            break;
        case 1: /* alternating extremes: the steepest field there is */
            du = dv = ((i % nx + i / nx) % 2) ? limit : -limit;
            break;
        case 2: /* a constant shift */
            du = limit * (p[10] - 128) / 128;
            dv = limit * (p[11] - 128) / 128;
            break;
        default: /* an affine field, which the interpolation reproduces */
            du = (int64_t)(i % nx) * affine_slope(p[10], nx, limit);
            dv = (int64_t)(i / nx) * affine_slope(p[11], ny, limit);
            break;
        }
        dc_put_u32le(table + 8 * i, (uint32_t)(int32_t)du);
        dc_put_u32le(table + 8 * i + 4, (uint32_t)(int32_t)dv);
    }
    c.has_table = 1;
    c.table_step_px = (uint16_t)step;
    c.table_nodes_x = (uint16_t)nx;
    c.table_nodes_y = (uint16_t)ny;
    c.table_data = table;
    size_t written = 0;
    FUZZ_CHECK(dc_calib_encode(&c, out, cap, &written) == DC_CALIB_OK);
    return written;
}

/* For the affine field of build_record: inside the image the interpolation
 * gives the field itself, up to rounding and the truncation of the position
 * to 1/65536 cell (|slope| / 65536 LSB). */
static void check_affine(const uint8_t *p, const uint8_t *rec, size_t len, const uint8_t *points, size_t points_len)
{
    dc_calib c;
    FUZZ_CHECK(dc_calib_decode(rec, len, &c) == DC_CALIB_OK);
    int64_t limit = (int64_t)(c.width > c.height ? c.width : c.height) * DC_Q16_ONE;
    int64_t ax = affine_slope(p[10], c.table_nodes_x, limit), ay = affine_slope(p[11], c.table_nodes_y, limit);
    int64_t tol_u = 2 + (ax < 0 ? -ax : ax) / DC_Q16_ONE, tol_v = 2 + (ay < 0 ? -ay : ay) / DC_Q16_ONE;
    int64_t cell = (int64_t)c.table_step_px << 16;
    for (size_t at = 0; at + 8 <= points_len; at += 8) {
        int64_t u = (int64_t)(dc_get_u32le(points + at) % ((uint32_t)c.width << 16));
        int64_t v = (int64_t)(dc_get_u32le(points + at + 4) % ((uint32_t)c.height << 16));
        dc_q16 uo, vo;
        FUZZ_CHECK(dc_calib_undistort(&c, (dc_q16)u, (dc_q16)v, &uo, &vo) == 0);
        /* slope * (u / cell), split so the product stays in range */
        int64_t want_du = (u / cell) * ax + (u % cell) * ax / cell;
        int64_t want_dv = (v / cell) * ay + (v % cell) * ay / cell;
        int64_t err_u = uo - u - want_du, err_v = vo - v - want_dv;
        FUZZ_CHECK(err_u >= -tol_u && err_u <= tol_u && err_v >= -tol_v && err_v <= tol_v);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    uint8_t options = data[0];
    size_t len = size - 1;
    size_t points_len = (size_t)(options >> 2) * 8;
    if (points_len > len)
        points_len = len - len % 8;
    len -= points_len;
    const uint8_t *points = data + 1 + len;
    if (options & 2) {
        if (len < 12)
            return 0;
        static uint8_t built[DC_CALIB_MAX_SIZE];
        size_t n = build_record(data + 1, built, sizeof built);
        uint8_t *rec = malloc(n);
        FUZZ_CHECK(rec != NULL);
        memcpy(rec, built, n);
        FUZZ_CHECK(dc_calib_validate(rec, n) == DC_CALIB_OK);
        check_valid(rec, n, points, points_len);
        if ((data[1 + 5] >> 1 & 3) == 3)
            check_affine(data + 1, rec, n, points, points_len);
        free(rec);
        return 0;
    }
    /* An exactly sized copy: a read past the record is an ASan report. */
    uint8_t *rec = malloc(len ? len : 1);
    FUZZ_CHECK(rec != NULL);
    if (len > 0)
        memcpy(rec, data + 1, len);
    if (options & 1)
        fuzz_record_seal(rec, len);

    dc_calib_status s = dc_calib_validate(rec, len);
    FUZZ_CHECK(dc_calib_status_text(s) != NULL);
    FUZZ_CHECK(s <= DC_CALIB_OK && s >= DC_CALIB_E_TABLE);
    dc_calib c;
    FUZZ_CHECK(dc_calib_decode(rec, len, &c) == s);
    if (s == DC_CALIB_OK)
        check_valid(rec, len, points, points_len);
    free(rec);
    return 0;
}
