#include "common/fixed.h"

/* atan(2^-i) in degrees, Q32.32 (raw = degrees * 2^32). */
static const int64_t atan_table_deg_q32[32] = {
    193273528320LL, 114096026022LL, 60285206653LL, 30601712202LL, 15360239180LL, 7687607525LL,
    3844741810LL,   1922488225LL,   961258780LL,   480631223LL,   240315841LL,   120157949LL,
    60078978LL,     30039490LL,     15019745LL,    7509872LL,     3754936LL,     1877468LL,
    938734LL,       469367LL,       234684LL,      117342LL,      58671LL,       29335LL,
    14668LL,        7334LL,         3667LL,        1833LL,        917LL,         458LL,
    229LL,          115LL};

/* 1 / prod(sqrt(1 + 2^-2i)), the CORDIC gain's inverse, in Q2.30. */
#define CORDIC_INV_GAIN_Q30 652032874LL
#define DEG_Q32(d) ((int64_t)(d) << 32)

dc_q16 dc_q16_ratio(int64_t num, int64_t den)
{
    if (den == 0)
        return num >= 0 ? INT32_MAX : INT32_MIN;
    int negative = (num < 0) != (den < 0);
    uint64_t n = num < 0 ? (uint64_t)0 - (uint64_t)num : (uint64_t)num;
    uint64_t d = den < 0 ? (uint64_t)0 - (uint64_t)den : (uint64_t)den;
    if (n >= ((uint64_t)1 << 47)) { /* n << 16 would overflow: whole part and fraction apart */
        uint64_t whole = n / d, rem = n % d;
        if (whole > ((uint64_t)INT32_MAX >> DC_Q16_SHIFT))
            return negative ? INT32_MIN : INT32_MAX;
        int shift = 0; /* rem < d: drop low bits of both until rem << 16 fits */
        while ((d >> shift) >= ((uint64_t)1 << 47))
            shift++;
        uint64_t ds = d >> shift, rs = rem >> shift;
        uint64_t q = (whole << DC_Q16_SHIFT) + ((rs << DC_Q16_SHIFT) + ds / 2) / ds;
        if (q > (uint64_t)INT32_MAX)
            return negative ? INT32_MIN : INT32_MAX;
        return negative ? -(dc_q16)q : (dc_q16)q;
    }
    uint64_t q = ((n << DC_Q16_SHIFT) + d / 2) / d;
    if (q > (uint64_t)INT32_MAX)
        return negative ? INT32_MIN : INT32_MAX;
    return negative ? -(dc_q16)q : (dc_q16)q;
}

dc_q16 dc_q16_div(dc_q16 a, dc_q16 b) { return dc_q16_ratio(a, b); }

uint32_t dc_isqrt64(uint64_t v)
{
    uint64_t result = 0;
    uint64_t bit = (uint64_t)1 << 62;
    while (bit > v)
        bit >>= 2;
    while (bit != 0) {
        if (v >= result + bit) {
            v -= result + bit;
            result = (result >> 1) + bit;
        } else {
            result >>= 1;
        }
        bit >>= 2;
    }
    return (uint32_t)result;
}

uint32_t dc_isqrt32(uint32_t v) { return dc_isqrt64(v); }

dc_q16 dc_q16_sqrt(dc_q16 v)
{
    if (v <= 0)
        return 0;
    return (dc_q16)dc_isqrt64((uint64_t)v << DC_Q16_SHIFT);
}

int dc_clz64(uint64_t v)
{
    if (v == 0)
        return 64;
    int n = 0;
    while (!(v & ((uint64_t)1 << 63))) {
        v <<= 1;
        n++;
    }
    return n;
}

static uint64_t abs_u64(int64_t v) { return v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v; }

dc_q16 dc_atan2_deg_q16(int64_t y, int64_t x)
{
    if (x == 0 && y == 0)
        return 0;
    /* Scale both so the larger magnitude has its top bit at 2^30: enough
     * resolution for the iterations, and headroom for the 1.65x CORDIC gain. */
    uint64_t m = abs_u64(x) > abs_u64(y) ? abs_u64(x) : abs_u64(y);
    int top = 63 - dc_clz64(m);
    if (top > 30) {
        x = x >> (top - 30);
        y = y >> (top - 30);
    } else {
        x = x * ((int64_t)1 << (30 - top));
        y = y * ((int64_t)1 << (30 - top));
    }
    int64_t angle = 0;
    if (x < 0) { /* rotate into the right half-plane first */
        angle = y >= 0 ? DEG_Q32(180) : -DEG_Q32(180);
        x = -x;
        y = -y;
    }
    for (int i = 0; i < 32; i++) {
        int64_t nx, ny;
        if (y > 0) {
            nx = x + (y >> i);
            ny = y - (x >> i);
            angle += atan_table_deg_q32[i];
        } else {
            nx = x - (y >> i);
            ny = y + (x >> i);
            angle -= atan_table_deg_q32[i];
        }
        x = nx;
        y = ny;
    }
    dc_q16 deg = (dc_q16)dc_shr_round(angle, 16);
    if (deg <= -180 * DC_Q16_ONE)
        deg += 360 * DC_Q16_ONE;
    return deg;
}

void dc_cos_sin_q30(dc_q16 angle_deg, dc_q30 *cos_out, dc_q30 *sin_out)
{
    int64_t a = (int64_t)angle_deg * 65536; /* Q32 degrees */
    int64_t full = DEG_Q32(360);
    a %= full;
    if (a > DEG_Q32(180))
        a -= full;
    if (a <= -DEG_Q32(180))
        a += full;
    int flip = 0; /* CORDIC converges on [-99.9, 99.9] degrees: fold the rest */
    if (a > DEG_Q32(90)) {
        a -= DEG_Q32(180);
        flip = 1;
    } else if (a < -DEG_Q32(90)) {
        a += DEG_Q32(180);
        flip = 1;
    }
    int64_t x = CORDIC_INV_GAIN_Q30, y = 0;
    for (int i = 0; i < 32; i++) {
        int64_t nx, ny;
        if (a >= 0) {
            nx = x - (y >> i);
            ny = y + (x >> i);
            a -= atan_table_deg_q32[i];
        } else {
            nx = x + (y >> i);
            ny = y - (x >> i);
            a += atan_table_deg_q32[i];
        }
        x = nx;
        y = ny;
    }
    if (flip) {
        x = -x;
        y = -y;
    }
    *cos_out = dc_sat32(x);
    *sin_out = dc_sat32(y);
}
