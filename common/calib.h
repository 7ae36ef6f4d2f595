/* The calibration record: what the host flashes into the camera and the
 * camera stores, validates at boot and uses in measure mode. Byte layout,
 * Q formats and limits: common/PROTOCOL.md, "Calibration record".
 *
 * Fixed formats (value = raw / 2^fraction_bits):
 *   intrinsics fx fy cx cy skew   int64 Q32.32 px  (step 2.3e-10 px)
 *   distortion k1 k2 p1 p2 k3 k4 k5 k6  int64 Q16.48 (step 3.6e-15, |k| < 32768)
 *   pose rotation                 int32 Q2.30     (step 9.3e-10)
 *   pose translation              int64 Q32.32 mm
 *   undistortion offsets          int32 Q16.16 px
 */
#ifndef DC_COMMON_CALIB_H
#define DC_COMMON_CALIB_H

#include <stddef.h>
#include <stdint.h>

#include "common/fixed.h"

#define DC_CALIB_MAGIC 0x4C414344u /* "DCAL" in file order */
#define DC_CALIB_VERSION 1
#define DC_CALIB_SERIAL_MAX 32 /* bytes of UTF-8, NUL-padded field */
#define DC_CALIB_FIXED_SIZE 160 /* bytes before the first section */
#define DC_CALIB_SECTION_HEADER 8
#define DC_CALIB_POSE_BODY 60
#define DC_CALIB_TABLE_HEADER 8
#define DC_CALIB_TABLE_MAX_SIDE 257
#define DC_CALIB_TABLE_MAX_NODES 16384
#define DC_CALIB_TABLE_MIN_STEP 4
#define DC_CALIB_TABLE_MAX_STEP 256
#define DC_CALIB_MAX_SIZE                                                                                    \
    (DC_CALIB_FIXED_SIZE + DC_CALIB_SECTION_HEADER + DC_CALIB_POSE_BODY + DC_CALIB_SECTION_HEADER +          \
     DC_CALIB_TABLE_HEADER + 8 * DC_CALIB_TABLE_MAX_NODES + 4)
#define DC_CALIB_DIST_MAX 8

#define DC_CALIB_SECTION_POSE 1
#define DC_CALIB_SECTION_TABLE 2

typedef enum {
    DC_CALIB_MODEL_OPENCV5 = 1,   /* k1 k2 p1 p2 k3 */
    DC_CALIB_MODEL_RATIONAL8 = 2, /* k1 k2 p1 p2 k3 k4 k5 k6 */
} dc_calib_model;

typedef enum {
    DC_CALIB_OK = 0,
    DC_CALIB_E_ARG = -1,         /* NULL pointer */
    DC_CALIB_E_SPACE = -2,       /* encode: output buffer too small */
    DC_CALIB_E_SHORT = -3,       /* fewer bytes than the fixed part */
    DC_CALIB_E_MAGIC = -4,       /* not a calibration record */
    DC_CALIB_E_VERSION = -5,     /* record version not supported */
    DC_CALIB_E_LENGTH = -6,      /* total length disagrees with the bytes given, or over the maximum */
    DC_CALIB_E_CRC = -7,         /* CRC-32C does not match */
    DC_CALIB_E_RESERVED = -8,    /* a reserved field is not zero */
    DC_CALIB_E_SERIAL = -9,      /* serial empty, not UTF-8, or not NUL-padded */
    DC_CALIB_E_IMAGE_SIZE = -10, /* width or height 0 or over DC_IMAGE_MAX_* */
    DC_CALIB_E_MODEL = -11,      /* unknown model id */
    DC_CALIB_E_FOCAL = -12,      /* fx or fy out of range, or aspect over 4:1 */
    DC_CALIB_E_PRINCIPAL = -13,  /* cx, cy more than a quarter of the image outside it */
    DC_CALIB_E_SKEW = -14,       /* |skew| over fx */
    DC_CALIB_E_DIST = -15,       /* a coefficient the model does not use is not zero */
    DC_CALIB_E_SECTION = -16,    /* section overruns the record, repeats or is out of order */
    DC_CALIB_E_POSE = -17,       /* pose rotation not orthonormal, or plane behind the camera */
    DC_CALIB_E_TABLE = -18,      /* table geometry or offsets out of range */
} dc_calib_status;

typedef struct {
    uint32_t sequence; /* increases with every calibration written to this camera */
    char serial[DC_CALIB_SERIAL_MAX + 1];
    uint16_t width, height;
    uint8_t model; /* dc_calib_model */
    int64_t fx, fy, cx, cy, skew;     /* Q32.32 px */
    int64_t dist[DC_CALIB_DIST_MAX];  /* Q16.48, OpenCV order; unused ones 0 */

    uint8_t has_pose;
    dc_q30 rotation[9];        /* row-major R: work plane -> camera, Q2.30 */
    int64_t translation_mm[3]; /* t in camera coordinates, Q32.32 mm */

    uint8_t has_table;
    uint16_t table_step_px; /* power of two, node (i, j) at pixel (i*step, j*step) */
    uint16_t table_nodes_x, table_nodes_y;
    /* nodes_x * nodes_y * (du, dv) as LE int32 Q16.16 px, row-major; borrowed,
     * not owned (on decode it points into the record). */
    const uint8_t *table_data;
} dc_calib;

/* Bytes dc_calib_encode will write for c. */
size_t dc_calib_encoded_size(const dc_calib *c);

/* Serialises c, then validates the result; returns DC_CALIB_OK or an error. */
dc_calib_status dc_calib_encode(const dc_calib *c, uint8_t *out, size_t cap, size_t *written);

/* Checks a stored or received record completely: magic, version, length,
 * CRC, field ranges and every section. */
dc_calib_status dc_calib_validate(const uint8_t *rec, size_t len);

/* Validates, then fills *out (table_data borrowed from rec). */
dc_calib_status dc_calib_decode(const uint8_t *rec, size_t len, dc_calib *out);

/* The CRC-32C stored in a validated record (its last four bytes). */
uint32_t dc_calib_stored_crc(const uint8_t *rec, size_t len);

/* Offset (du, dv) of table node (ix, iy); the caller keeps indices in range. */
void dc_calib_table_node(const dc_calib *c, uint32_t ix, uint32_t iy, dc_q16 *du, dc_q16 *dv);

/* Undistorts a pixel (Q16.16) by bilinear interpolation in the table, as
 * the camera does in measure mode; points outside the table are clamped to
 * its border cells, whose bilinear form is extrapolated up to 64 cells out
 * (a point further out is taken as 64 cells out, so nothing can overflow).
 * Returns -1 when c has no table. */
int dc_calib_undistort(const dc_calib *c, dc_q16 u, dc_q16 v, dc_q16 *u_out, dc_q16 *v_out);

const char *dc_calib_status_text(dc_calib_status s);

#endif
