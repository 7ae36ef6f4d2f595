/* Fixed-point arithmetic shared by the camera and the host.
 *
 * Formats used across dotcal (value = raw / 2^fraction_bits):
 *   dc_q16  Q16.16 in int32: pixel coordinates, axes, angles in degrees.
 *   dc_q30  Q2.30  in int32: unit-range quantities (rotation matrix entries,
 *                            normalised coordinates).
 * Right shifts of negative values rely on arithmetic shift, which every
 * compiler dotcal supports (gcc, clang) implements; dc_shr_round wraps it.
 */
#ifndef DC_COMMON_FIXED_H
#define DC_COMMON_FIXED_H

#include <stdint.h>

typedef int32_t dc_q16;
typedef int32_t dc_q30;

#define DC_Q16_SHIFT 16
#define DC_Q16_ONE ((dc_q16)1 << DC_Q16_SHIFT)
#define DC_Q16_HALF ((dc_q16)1 << (DC_Q16_SHIFT - 1))
#define DC_Q30_SHIFT 30
#define DC_Q30_ONE ((dc_q30)1 << DC_Q30_SHIFT)

/* Rounds half away from zero, so that +x and -x round symmetrically. */
static inline int64_t dc_shr_round(int64_t v, unsigned shift)
{
    if (shift == 0)
        return v;
    uint64_t half = (uint64_t)1 << (shift - 1);
    if (v >= 0)
        return (int64_t)(((uint64_t)v + half) >> shift);
    /* magnitude in unsigned arithmetic, so INT64_MIN is defined too */
    uint64_t magnitude = (uint64_t)0 - (uint64_t)v;
    return -(int64_t)((magnitude + half) >> shift);
}

static inline dc_q16 dc_q16_from_int(int32_t v) { return (dc_q16)((uint32_t)v << DC_Q16_SHIFT); }

/* Integer part, rounded towards minus infinity (floor). */
static inline int32_t dc_q16_floor(dc_q16 v) { return v >> DC_Q16_SHIFT; }

static inline int32_t dc_q16_round(dc_q16 v) { return (int32_t)dc_shr_round(v, DC_Q16_SHIFT); }

static inline dc_q16 dc_q16_mul(dc_q16 a, dc_q16 b)
{
    return (dc_q16)dc_shr_round((int64_t)a * b, DC_Q16_SHIFT);
}

/* a / b in Q16.16; b must be non-zero. Saturates on overflow. */
dc_q16 dc_q16_div(dc_q16 a, dc_q16 b);

/* Ratio of two integers as Q16.16, rounded; den must be non-zero. Saturates. */
dc_q16 dc_q16_ratio(int64_t num, int64_t den);

/* Saturate an int64 to int32. */
static inline int32_t dc_sat32(int64_t v)
{
    return v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : (int32_t)v);
}

/* floor(sqrt(v)). */
uint32_t dc_isqrt32(uint32_t v);
uint32_t dc_isqrt64(uint64_t v);

/* sqrt of a non-negative Q16.16 value, in Q16.16 (negative input gives 0). */
dc_q16 dc_q16_sqrt(dc_q16 v);

/* atan2(y, x) in Q16.16 degrees, range (-180, 180]; atan2(0, 0) = 0.
 * CORDIC, error below 0.001 degree for any int32 inputs. */
dc_q16 dc_atan2_deg_q16(int64_t y, int64_t x);

/* cos and sin of an angle given in Q16.16 degrees, as Q2.30. */
void dc_cos_sin_q30(dc_q16 angle_deg, dc_q30 *cos_out, dc_q30 *sin_out);

/* Number of leading zero bits of a non-zero 64-bit value (64 for zero). */
int dc_clz64(uint64_t v);

#endif
