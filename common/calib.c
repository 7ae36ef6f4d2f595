#include "common/calib.h"

#include <string.h>

#include "common/bytes.h"
#include "common/crc32c.h"
#include "common/image.h"

#define Q32_ONE ((int64_t)1 << 32)
#define FOCAL_MIN_PX 1
#define FOCAL_MAX_PX 1000000
/* Orthonormality tolerance for the pose rotation, in Q60 (2^-12 = 2.4e-4). */
#define ROTATION_TOL_Q60 ((int64_t)1 << 48)

/* Field offsets in the fixed part (PROTOCOL.md, "Calibration record"). */
enum {
    OFF_MAGIC = 0,
    OFF_VERSION = 4,
    OFF_RESERVED0 = 6,
    OFF_TOTAL = 8,
    OFF_SEQUENCE = 12,
    OFF_SERIAL = 16,
    OFF_WIDTH = 48,
    OFF_HEIGHT = 50,
    OFF_MODEL = 52,
    OFF_RESERVED1 = 53,
    OFF_INTRINSICS = 56,
    OFF_DIST = 96,
};

static int64_t get_i64(const uint8_t *p) { return (int64_t)dc_get_u64le(p); }
static int32_t get_i32(const uint8_t *p) { return (int32_t)dc_get_u32le(p); }

static uint64_t table_bytes(uint32_t nodes_x, uint32_t nodes_y) { return (uint64_t)nodes_x * nodes_y * 8u; }

size_t dc_calib_encoded_size(const dc_calib *c)
{
    if (c == NULL)
        return 0;
    uint64_t n = DC_CALIB_FIXED_SIZE + 4;
    if (c->has_pose)
        n += DC_CALIB_SECTION_HEADER + DC_CALIB_POSE_BODY;
    if (c->has_table)
        n += DC_CALIB_SECTION_HEADER + DC_CALIB_TABLE_HEADER + table_bytes(c->table_nodes_x, c->table_nodes_y);
    return n > SIZE_MAX ? SIZE_MAX : (size_t)n;
}

dc_calib_status dc_calib_encode(const dc_calib *c, uint8_t *out, size_t cap, size_t *written)
{
    if (c == NULL || out == NULL || written == NULL || (c->has_table && c->table_data == NULL))
        return DC_CALIB_E_ARG;
    size_t total = dc_calib_encoded_size(c);
    if (total > DC_CALIB_MAX_SIZE)
        return c->has_table ? DC_CALIB_E_TABLE : DC_CALIB_E_LENGTH;
    if (total > cap)
        return DC_CALIB_E_SPACE;
    size_t serial_len = 0; /* bounded: the struct's serial need not be terminated */
    while (serial_len <= DC_CALIB_SERIAL_MAX && c->serial[serial_len] != '\0')
        serial_len++;
    if (serial_len > DC_CALIB_SERIAL_MAX)
        return DC_CALIB_E_SERIAL;

    dc_writer w;
    dc_writer_init(&w, out, cap);
    dc_writer_u32(&w, DC_CALIB_MAGIC);
    dc_writer_u16(&w, DC_CALIB_VERSION);
    dc_writer_u16(&w, 0);
    dc_writer_u32(&w, (uint32_t)total);
    dc_writer_u32(&w, c->sequence);
    uint8_t *serial = dc_writer_take(&w, DC_CALIB_SERIAL_MAX);
    if (serial != NULL) {
        memset(serial, 0, DC_CALIB_SERIAL_MAX);
        memcpy(serial, c->serial, serial_len);
    }
    dc_writer_u16(&w, c->width);
    dc_writer_u16(&w, c->height);
    dc_writer_u8(&w, c->model);
    dc_writer_u8(&w, 0);
    dc_writer_u16(&w, 0);
    const int64_t intrinsics[5] = {c->fx, c->fy, c->cx, c->cy, c->skew};
    for (int i = 0; i < 5; i++)
        dc_writer_u64(&w, (uint64_t)intrinsics[i]);
    for (int i = 0; i < DC_CALIB_DIST_MAX; i++)
        dc_writer_u64(&w, (uint64_t)c->dist[i]);
    if (c->has_pose) {
        dc_writer_u16(&w, DC_CALIB_SECTION_POSE);
        dc_writer_u16(&w, 0);
        dc_writer_u32(&w, DC_CALIB_POSE_BODY);
        for (int i = 0; i < 9; i++)
            dc_writer_u32(&w, (uint32_t)c->rotation[i]);
        for (int i = 0; i < 3; i++)
            dc_writer_u64(&w, (uint64_t)c->translation_mm[i]);
    }
    if (c->has_table) {
        uint32_t data_len = (uint32_t)table_bytes(c->table_nodes_x, c->table_nodes_y);
        dc_writer_u16(&w, DC_CALIB_SECTION_TABLE);
        dc_writer_u16(&w, 0);
        dc_writer_u32(&w, DC_CALIB_TABLE_HEADER + data_len);
        dc_writer_u16(&w, c->table_step_px);
        dc_writer_u16(&w, c->table_nodes_x);
        dc_writer_u16(&w, c->table_nodes_y);
        dc_writer_u16(&w, 0);
        dc_writer_bytes(&w, c->table_data, data_len);
    }
    if (w.overflow || w.len + 4 != total)
        return DC_CALIB_E_SPACE;
    dc_writer_u32(&w, dc_crc32c(out, w.len));
    *written = w.len;
    /* The encoder never emits a record the camera would refuse. */
    return dc_calib_validate(out, w.len);
}

static dc_calib_status check_intrinsics(const uint8_t *rec, uint32_t width, uint32_t height)
{
    int64_t fx = get_i64(rec + OFF_INTRINSICS), fy = get_i64(rec + OFF_INTRINSICS + 8);
    int64_t cx = get_i64(rec + OFF_INTRINSICS + 16), cy = get_i64(rec + OFF_INTRINSICS + 24);
    int64_t skew = get_i64(rec + OFF_INTRINSICS + 32);
    const int64_t fmin = FOCAL_MIN_PX * Q32_ONE, fmax = FOCAL_MAX_PX * Q32_ONE;
    if (fx < fmin || fx > fmax || fy < fmin || fy > fmax)
        return DC_CALIB_E_FOCAL;
    if (fx / 4 > fy || fy / 4 > fx)
        return DC_CALIB_E_FOCAL;
    int64_t w = (int64_t)width * Q32_ONE, h = (int64_t)height * Q32_ONE;
    if (cx < -w / 4 || cx > w + w / 4 || cy < -h / 4 || cy > h + h / 4)
        return DC_CALIB_E_PRINCIPAL;
    if (skew > fx || skew < -fx)
        return DC_CALIB_E_SKEW;
    return DC_CALIB_OK;
}

static int64_t dot3_q60(const dc_q30 *a, const dc_q30 *b)
{
    return (int64_t)a[0] * b[0] + (int64_t)a[1] * b[1] + (int64_t)a[2] * b[2];
}

static int64_t abs64(int64_t v) { return v < 0 ? -v : v; }

/* A proper rotation: rows orthonormal and row0 x row1 = row2 (det +1). */
static dc_calib_status check_pose(const uint8_t *body)
{
    dc_q30 r[9];
    for (int i = 0; i < 9; i++) {
        r[i] = get_i32(body + 4 * i);
        if (r[i] > DC_Q30_ONE || r[i] < -DC_Q30_ONE)
            return DC_CALIB_E_POSE;
    }
    const int64_t one = (int64_t)1 << 60;
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++)
            if (abs64(dot3_q60(r + 3 * i, r + 3 * j) - (i == j ? one : 0)) > ROTATION_TOL_Q60)
                return DC_CALIB_E_POSE;
    for (int k = 0; k < 3; k++) {
        int a = (k + 1) % 3, b = (k + 2) % 3;
        int64_t cross = (int64_t)r[a] * r[3 + b] - (int64_t)r[b] * r[3 + a];
        if (abs64(cross - (int64_t)r[6 + k] * DC_Q30_ONE) > ROTATION_TOL_Q60)
            return DC_CALIB_E_POSE;
    }
    if (get_i64(body + 36 + 16) <= 0)
        return DC_CALIB_E_POSE; /* the work plane must be in front of the camera */
    return DC_CALIB_OK;
}

static dc_calib_status check_table(const uint8_t *body, uint32_t len, uint32_t width, uint32_t height)
{
    if (len < DC_CALIB_TABLE_HEADER)
        return DC_CALIB_E_TABLE;
    uint32_t step = dc_get_u16le(body), nx = dc_get_u16le(body + 2), ny = dc_get_u16le(body + 4);
    if (dc_get_u16le(body + 6) != 0)
        return DC_CALIB_E_RESERVED;
    if (step < DC_CALIB_TABLE_MIN_STEP || step > DC_CALIB_TABLE_MAX_STEP || (step & (step - 1)) != 0)
        return DC_CALIB_E_TABLE;
    if (nx < 2 || ny < 2 || nx > DC_CALIB_TABLE_MAX_SIDE || ny > DC_CALIB_TABLE_MAX_SIDE ||
        nx * ny > DC_CALIB_TABLE_MAX_NODES)
        return DC_CALIB_E_TABLE;
    if ((nx - 1) * step < width - 1 || (ny - 1) * step < height - 1)
        return DC_CALIB_E_TABLE; /* the table must cover the whole image */
    if (len != DC_CALIB_TABLE_HEADER + table_bytes(nx, ny))
        return DC_CALIB_E_TABLE;
    int64_t limit = (int64_t)(width > height ? width : height) * DC_Q16_ONE;
    const uint8_t *p = body + DC_CALIB_TABLE_HEADER;
    for (uint32_t i = 0; i < 2 * nx * ny; i++) {
        int64_t v = get_i32(p + 4 * i);
        if (v > limit || v < -limit)
            return DC_CALIB_E_TABLE;
    }
    return DC_CALIB_OK;
}

static dc_calib_status check_sections(const uint8_t *rec, uint32_t end, uint32_t width, uint32_t height)
{
    uint32_t at = DC_CALIB_FIXED_SIZE;
    uint32_t last_tag = 0;
    while (at < end) {
        if (end - at < DC_CALIB_SECTION_HEADER)
            return DC_CALIB_E_SECTION;
        uint32_t tag = dc_get_u16le(rec + at);
        uint32_t reserved = dc_get_u16le(rec + at + 2);
        uint32_t len = dc_get_u32le(rec + at + 4);
        at += DC_CALIB_SECTION_HEADER;
        if (tag <= last_tag || len > end - at)
            return DC_CALIB_E_SECTION;
        if (reserved != 0)
            return DC_CALIB_E_RESERVED;
        dc_calib_status s = DC_CALIB_OK;
        if (tag == DC_CALIB_SECTION_POSE)
            s = len == DC_CALIB_POSE_BODY ? check_pose(rec + at) : DC_CALIB_E_SECTION;
        else if (tag == DC_CALIB_SECTION_TABLE)
            s = check_table(rec + at, len, width, height);
        /* Other tags are later additions: an older camera skips them. */
        if (s != DC_CALIB_OK)
            return s;
        last_tag = tag;
        at += len;
    }
    return DC_CALIB_OK;
}

dc_calib_status dc_calib_validate(const uint8_t *rec, size_t len)
{
    if (rec == NULL)
        return DC_CALIB_E_ARG;
    if (len < DC_CALIB_FIXED_SIZE + 4)
        return DC_CALIB_E_SHORT;
    if (dc_get_u32le(rec + OFF_MAGIC) != DC_CALIB_MAGIC)
        return DC_CALIB_E_MAGIC;
    if (dc_get_u16le(rec + OFF_VERSION) != DC_CALIB_VERSION)
        return DC_CALIB_E_VERSION;
    uint32_t total = dc_get_u32le(rec + OFF_TOTAL);
    if (total != len || total > DC_CALIB_MAX_SIZE)
        return DC_CALIB_E_LENGTH;
    uint32_t body = total - 4;
    if (dc_crc32c(rec, body) != dc_get_u32le(rec + body))
        return DC_CALIB_E_CRC;
    if (dc_get_u16le(rec + OFF_RESERVED0) != 0 || rec[OFF_RESERVED1] != 0 || dc_get_u16le(rec + 54) != 0)
        return DC_CALIB_E_RESERVED;
    const uint8_t *serial = rec + OFF_SERIAL;
    size_t serial_len = 0;
    while (serial_len < DC_CALIB_SERIAL_MAX && serial[serial_len] != 0)
        serial_len++;
    if (serial_len == 0 || !dc_utf8_valid(serial, serial_len))
        return DC_CALIB_E_SERIAL;
    for (size_t i = serial_len; i < DC_CALIB_SERIAL_MAX; i++)
        if (serial[i] != 0)
            return DC_CALIB_E_SERIAL;
    uint32_t width = dc_get_u16le(rec + OFF_WIDTH), height = dc_get_u16le(rec + OFF_HEIGHT);
    if (width == 0 || height == 0 || width > DC_IMAGE_MAX_WIDTH || height > DC_IMAGE_MAX_HEIGHT)
        return DC_CALIB_E_IMAGE_SIZE;
    uint8_t model = rec[OFF_MODEL];
    if (model != DC_CALIB_MODEL_OPENCV5 && model != DC_CALIB_MODEL_RATIONAL8)
        return DC_CALIB_E_MODEL;
    dc_calib_status s = check_intrinsics(rec, width, height);
    if (s != DC_CALIB_OK)
        return s;
    int used = model == DC_CALIB_MODEL_OPENCV5 ? 5 : 8;
    for (int i = used; i < DC_CALIB_DIST_MAX; i++)
        if (get_i64(rec + OFF_DIST + 8 * i) != 0)
            return DC_CALIB_E_DIST;
    return check_sections(rec, body, width, height);
}

dc_calib_status dc_calib_decode(const uint8_t *rec, size_t len, dc_calib *out)
{
    if (out == NULL)
        return DC_CALIB_E_ARG;
    dc_calib_status s = dc_calib_validate(rec, len);
    if (s != DC_CALIB_OK)
        return s;
    memset(out, 0, sizeof *out);
    out->sequence = dc_get_u32le(rec + OFF_SEQUENCE);
    memcpy(out->serial, rec + OFF_SERIAL, DC_CALIB_SERIAL_MAX);
    out->serial[DC_CALIB_SERIAL_MAX] = '\0';
    out->width = dc_get_u16le(rec + OFF_WIDTH);
    out->height = dc_get_u16le(rec + OFF_HEIGHT);
    out->model = rec[OFF_MODEL];
    out->fx = get_i64(rec + OFF_INTRINSICS);
    out->fy = get_i64(rec + OFF_INTRINSICS + 8);
    out->cx = get_i64(rec + OFF_INTRINSICS + 16);
    out->cy = get_i64(rec + OFF_INTRINSICS + 24);
    out->skew = get_i64(rec + OFF_INTRINSICS + 32);
    for (int i = 0; i < DC_CALIB_DIST_MAX; i++)
        out->dist[i] = get_i64(rec + OFF_DIST + 8 * i);
    uint32_t at = DC_CALIB_FIXED_SIZE, end = (uint32_t)len - 4;
    while (at < end) { /* validated above: every header and body is in bounds */
        uint32_t tag = dc_get_u16le(rec + at), body_len = dc_get_u32le(rec + at + 4);
        const uint8_t *body = rec + at + DC_CALIB_SECTION_HEADER;
        if (tag == DC_CALIB_SECTION_POSE) {
            out->has_pose = 1;
            for (int i = 0; i < 9; i++)
                out->rotation[i] = get_i32(body + 4 * i);
            for (int i = 0; i < 3; i++)
                out->translation_mm[i] = get_i64(body + 36 + 8 * i);
        } else if (tag == DC_CALIB_SECTION_TABLE) {
            out->has_table = 1;
            out->table_step_px = dc_get_u16le(body);
            out->table_nodes_x = dc_get_u16le(body + 2);
            out->table_nodes_y = dc_get_u16le(body + 4);
            out->table_data = body + DC_CALIB_TABLE_HEADER;
        }
        at += DC_CALIB_SECTION_HEADER + body_len;
    }
    return DC_CALIB_OK;
}

uint32_t dc_calib_stored_crc(const uint8_t *rec, size_t len)
{
    return rec == NULL || len < 4 ? 0 : dc_get_u32le(rec + len - 4);
}

void dc_calib_table_node(const dc_calib *c, uint32_t ix, uint32_t iy, dc_q16 *du, dc_q16 *dv)
{
    const uint8_t *p = c->table_data + 8u * ((size_t)iy * c->table_nodes_x + ix);
    *du = get_i32(p);
    *dv = get_i32(p + 4);
}

static int log2_u32(uint32_t v)
{
    int n = 0;
    while (v > 1) {
        v >>= 1;
        n++;
    }
    return n;
}

/* Extrapolation reaches this many cells beyond the table's border; a point
 * further out is taken as this far out. Far enough for any pixel near the
 * image, and it bounds the bilinear weights so that the Q32 products in
 * dc_calib_undistort cannot overflow, whatever the point and the offsets
 * (found by tests/fuzz/fuzz_calib.c: a point at -32768 px, 4 px cells). */
#define EXTRAPOLATE_CELLS 64

/* Cell index along one axis and the Q16 position inside it; outside the
 * table the border cell is extrapolated. */
static void locate(dc_q16 p, int shift, uint32_t nodes, uint32_t *cell, int64_t *frac_q16)
{
    int64_t i = (int64_t)p >> (DC_Q16_SHIFT + shift);
    if (i < 0)
        i = 0;
    if (i > (int64_t)nodes - 2)
        i = (int64_t)nodes - 2;
    *cell = (uint32_t)i;
    int64_t frac = ((int64_t)p - (i << (DC_Q16_SHIFT + shift))) >> shift;
    const int64_t reach = (int64_t)EXTRAPOLATE_CELLS * DC_Q16_ONE;
    *frac_q16 = frac < -reach ? -reach : (frac > DC_Q16_ONE + reach ? DC_Q16_ONE + reach : frac);
}

int dc_calib_undistort(const dc_calib *c, dc_q16 u, dc_q16 v, dc_q16 *u_out, dc_q16 *v_out)
{
    if (c == NULL || !c->has_table || c->table_data == NULL || u_out == NULL || v_out == NULL)
        return -1;
    if (c->table_nodes_x < 2 || c->table_nodes_y < 2 || c->table_step_px == 0)
        return -1; /* only a hand-made struct can get here; decoded ones are validated */
    int shift = log2_u32(c->table_step_px);
    uint32_t ix, iy;
    int64_t tx, ty;
    locate(u, shift, c->table_nodes_x, &ix, &tx);
    locate(v, shift, c->table_nodes_y, &iy, &ty);
    dc_q16 d[4][2];
    dc_calib_table_node(c, ix, iy, &d[0][0], &d[0][1]);
    dc_calib_table_node(c, ix + 1, iy, &d[1][0], &d[1][1]);
    dc_calib_table_node(c, ix, iy + 1, &d[2][0], &d[2][1]);
    dc_calib_table_node(c, ix + 1, iy + 1, &d[3][0], &d[3][1]);
    int64_t out[2];
    for (int k = 0; k < 2; k++) {
        /* Q16 offsets times Q16 weights (|w| <= 2^22.1, see locate): Q32 sums
         * of at most 2^31 * 2^22.1 * 2, then 2^38.1 * 2^22.1 * 2 < 2^62. */
        int64_t top = (int64_t)d[0][k] * (DC_Q16_ONE - tx) + (int64_t)d[1][k] * tx;
        int64_t bottom = (int64_t)d[2][k] * (DC_Q16_ONE - tx) + (int64_t)d[3][k] * tx;
        int64_t mixed = dc_shr_round(top, DC_Q16_SHIFT) * (DC_Q16_ONE - ty) +
                        dc_shr_round(bottom, DC_Q16_SHIFT) * ty;
        out[k] = dc_shr_round(mixed, DC_Q16_SHIFT);
    }
    *u_out = dc_sat32((int64_t)u + out[0]);
    *v_out = dc_sat32((int64_t)v + out[1]);
    return 0;
}

const char *dc_calib_status_text(dc_calib_status s)
{
    switch (s) {
    case DC_CALIB_OK: return "ok";
    case DC_CALIB_E_ARG: return "missing argument";
    case DC_CALIB_E_SPACE: return "output buffer too small";
    case DC_CALIB_E_SHORT: return "record shorter than its fixed part";
    case DC_CALIB_E_MAGIC: return "not a calibration record (bad magic)";
    case DC_CALIB_E_VERSION: return "unsupported record version";
    case DC_CALIB_E_LENGTH: return "record length disagrees with its length field";
    case DC_CALIB_E_CRC: return "record CRC mismatch";
    case DC_CALIB_E_RESERVED: return "reserved field not zero";
    case DC_CALIB_E_SERIAL: return "bad camera serial";
    case DC_CALIB_E_IMAGE_SIZE: return "image size out of range";
    case DC_CALIB_E_MODEL: return "unknown camera model";
    case DC_CALIB_E_FOCAL: return "focal length out of range";
    case DC_CALIB_E_PRINCIPAL: return "principal point too far outside the image";
    case DC_CALIB_E_SKEW: return "skew out of range";
    case DC_CALIB_E_DIST: return "distortion coefficient unused by the model is not zero";
    case DC_CALIB_E_SECTION: return "bad section layout";
    case DC_CALIB_E_POSE: return "work-plane pose is not a rotation in front of the camera";
    case DC_CALIB_E_TABLE: return "bad undistortion table";
    }
    return "unknown calibration error";
}
