#include "firmware/vision/canny.h"

#include <string.h>

#include "firmware/vision/sobel.h"

#define HIST_BINS 128
#define LOW_HIGH_RATIO2 9 /* (high / low)^2 at most */
#define SAMPLE_ROWS 64 /* rows sampled, at most one in SAMPLE_ROW_STEP_MAX */
#define SAMPLE_ROW_STEP_MAX 32
#define SAMPLE_COL_STEP 2
/* Squared gradient of a 6-grey-level step (the kernels' step gain is ~40):
 * below this nothing is an edge, however clean the image. */
#define MIN_LOW2 (240u * 240u)

#if defined(__GNUC__) || defined(__clang__)
static inline int top_bit32(uint32_t v) { return 31 - __builtin_clz(v); }
#else
static inline int top_bit32(uint32_t v)
{
    int b = 0;
    while (v >>= 1)
        b++;
    return b;
}
#endif

/* Log-spaced bins, four per octave: exact below 8, then 25% wide. */
static inline uint32_t hist_bin(uint32_t v)
{
    if (v < 8)
        return v;
    int e = top_bit32(v);
    return (uint32_t)(4 * e) + ((v >> (e - 2)) & 3u);
}

static uint32_t hist_bin_floor(uint32_t bin)
{
    if (bin < 8)
        return bin;
    uint32_t e = bin / 4, m = bin % 4;
    return (4u + m) << (e - 2);
}

static uint32_t hist_percentile(const uint32_t *hist, uint64_t total, uint32_t permille)
{
    uint64_t want = total * permille / 1000, seen = 0;
    for (uint32_t b = 0; b < HIST_BINS; b++) {
        seen += hist[b];
        if (seen > want)
            return hist_bin_floor(b);
    }
    return hist_bin_floor(HIST_BINS - 1);
}

static int alloc_rows(dc_arena *arena, int32_t w, dc_sobel_scratch *scratch, int16_t **gx, int16_t **gy,
                      uint32_t **mag2, int rows)
{
    scratch->smooth = dc_arena_alloc_array(arena, (size_t)w, sizeof(int16_t));
    scratch->deriv = dc_arena_alloc_array(arena, (size_t)w, sizeof(int16_t));
    if (scratch->smooth == NULL || scratch->deriv == NULL)
        return -1;
    for (int k = 0; k < rows; k++) {
        gx[k] = dc_arena_alloc_array(arena, (size_t)w, sizeof(int16_t));
        gy[k] = dc_arena_alloc_array(arena, (size_t)w, sizeof(int16_t));
        mag2[k] = dc_arena_alloc_array(arena, (size_t)w, sizeof(uint32_t));
        if (gx[k] == NULL || gy[k] == NULL || mag2[k] == NULL)
            return -1;
    }
    return 0;
}

static size_t round16(size_t n) { return (n + 15u) & ~(size_t)15u; }

size_t dc_canny_scratch_bytes(int32_t width)
{
    size_t w = width > 0 ? (size_t)width : 0;
    return 2 * round16(w * 2) + 3 * (2 * round16(w * 2) + round16(w * 4));
}

int dc_canny_thresholds_estimate(const dc_image *img, dc_arena *arena, dc_canny_thresholds *out)
{
    int32_t w = img->width, h = img->height;
    out->low2 = MIN_LOW2;
    out->high2 = 4 * MIN_LOW2;
    out->noise2 = 0;
    if (w < 5 || h < 5) /* dc_sobel_row's least width */
        return 0;
    size_t mark = dc_arena_mark(arena);
    dc_sobel_scratch scratch;
    int16_t *gx, *gy;
    uint32_t *mag2;
    if (alloc_rows(arena, w, &scratch, &gx, &gy, &mag2, 1) != 0) {
        dc_arena_release(arena, mark);
        return -1;
    }
    uint32_t hist[HIST_BINS] = {0};
    uint64_t total = 0;
    int32_t step = h / SAMPLE_ROWS;
    step = step < 1 ? 1 : (step > SAMPLE_ROW_STEP_MAX ? SAMPLE_ROW_STEP_MAX : step);
    for (int32_t y = DC_SOBEL_MARGIN + step / 2; y < h - DC_SOBEL_MARGIN; y += step) {
        dc_sobel_row(img, y, &scratch, gx, gy, mag2);
        for (int32_t x = DC_SOBEL_MARGIN; x < w - DC_SOBEL_MARGIN; x += SAMPLE_COL_STEP) {
            hist[hist_bin(mag2[x])]++;
            total++;
        }
    }
    dc_arena_release(arena, mark);
    if (total == 0)
        return 0;
    uint32_t median = hist_percentile(hist, total, 500);
    uint32_t p99 = hist_percentile(hist, total, 990);
    /* The magnitude of 2-D Gaussian noise is Rayleigh: its square is
     * exponential, with mean = median / ln 2. 4 sigma per component is
     * 8x that mean. */
    uint64_t noise2 = (uint64_t)median * 14427 / 10000;
    uint64_t low2 = noise2 * 8;
    if (low2 < MIN_LOW2)
        low2 = MIN_LOW2;
    if (low2 > (uint64_t)DC_SOBEL_MAX * DC_SOBEL_MAX / 4)
        low2 = (uint64_t)DC_SOBEL_MAX * DC_SOBEL_MAX / 4;
    uint64_t high2 = low2 * 4;
    uint64_t strong2 = p99 / 9;
    if (strong2 > low2 * 36)
        strong2 = low2 * 36;
    if (strong2 > high2)
        high2 = strong2;
    /* Keep low within 3x of high, as Canny advised: below that, texture and
     * JPEG ringing only add weak chains for hysteresis to walk. */
    if (low2 < high2 / LOW_HIGH_RATIO2)
        low2 = high2 / LOW_HIGH_RATIO2;
    out->noise2 = (uint32_t)noise2;
    out->low2 = (uint32_t)low2;
    out->high2 = (uint32_t)high2;
    return 0;
}

#define NMS_BLOCK 32

/* NMS of pixels [x0, x1) of one row; returns the OR of the classes written.
 * (A branch-free version that gcc vectorises is slower: edge candidates are
 * few even in the blocks that hold some.) */
static uint32_t nms_span(const int32_t *up, const int32_t *mid, const int32_t *dn, const int16_t *gxr,
                         const int16_t *gyr, int32_t x0, int32_t x1, int32_t low2, int32_t high2, uint8_t *out)
{
    uint32_t seen = 0;
    for (int32_t x = x0; x < x1; x++) {
        int32_t v = mid[x];
        if (v <= low2)
            continue;
        int32_t gx = gxr[x], gy = gyr[x];
        uint32_t dir = dc_canny_direction(gx, gy);
        int32_t before, after; /* neighbours at -step and +step */
        switch (dir) {
        case DC_DIR_X:
            before = mid[x - 1];
            after = mid[x + 1];
            break;
        case DC_DIR_DIAG:
            before = up[x - 1];
            after = dn[x + 1];
            break;
        case DC_DIR_Y:
            before = up[x];
            after = dn[x];
            break;
        default:
            before = up[x + 1];
            after = dn[x - 1];
            break;
        }
        /* Strict on one side only, so a two-pixel plateau keeps one pixel. */
        if (v > before && v >= after) {
            uint32_t cls = v > high2 ? DC_EDGE_STRONG : DC_EDGE_WEAK;
            out[x] = (uint8_t)(cls | (dir << DC_EDGE_DIR_SHIFT));
            seen |= cls;
        }
    }
    return seen;
}

/* NMS of one row: m holds three mag2 rows (above, this, below). Most of a
 * frame is flat, so blocks of NMS_BLOCK pixels are first tested for any
 * magnitude above low2 by a (vectorised) maximum. */
static void nms_row(const uint32_t *const m[3], const int16_t *gx, const int16_t *gy, int32_t w,
                    const dc_canny_thresholds *th, uint8_t *out, uint8_t *active)
{
    /* Squared magnitudes are below 2^31, so they compare as int32. */
    const int32_t *up = (const int32_t *)m[0], *mid = (const int32_t *)m[1], *dn = (const int32_t *)m[2];
    const int32_t low2 = (int32_t)th->low2, high2 = (int32_t)th->high2;
    memset(out, 0, (size_t)w);
    memset(active, 0, (size_t)dc_canny_active_stride(w));
    int32_t x0 = DC_CANNY_MARGIN, end = w - DC_CANNY_MARGIN;
    for (; x0 + NMS_BLOCK <= end; x0 += NMS_BLOCK) {
        int32_t peak = 0; /* a max reduction: gcc vectorises it */
        for (int32_t i = 0; i < NMS_BLOCK; i++) {
            int32_t v = mid[x0 + i];
            peak = v > peak ? v : peak;
        }
        if (peak <= low2)
            continue;
        uint32_t seen = nms_span(up, mid, dn, gx, gy, x0, x0 + NMS_BLOCK, low2, high2, out);
        /* A block may straddle two activity blocks (DC_CANNY_BLOCK >= NMS_BLOCK). */
        active[x0 >> DC_CANNY_BLOCK_SHIFT] |= (uint8_t)seen;
        active[(x0 + NMS_BLOCK - 1) >> DC_CANNY_BLOCK_SHIFT] |= (uint8_t)seen;
    }
    if (x0 < end) {
        uint32_t seen = nms_span(up, mid, dn, gx, gy, x0, end, low2, high2, out);
        active[x0 >> DC_CANNY_BLOCK_SHIFT] |= (uint8_t)seen;
        active[(end - 1) >> DC_CANNY_BLOCK_SHIFT] |= (uint8_t)seen;
    }
}

int dc_canny_edges(const dc_image *img, const dc_canny_thresholds *th, dc_arena *arena, uint8_t *edges,
                   uint8_t *active)
{
    int32_t w = img->width, h = img->height;
    int32_t astride = dc_canny_active_stride(w);
    memset(active, 0, dc_canny_active_bytes(w, h));
    size_t mark = dc_arena_mark(arena);
    dc_sobel_scratch scratch;
    int16_t *gx[3], *gy[3];
    uint32_t *mag2[3];
    if (alloc_rows(arena, w, &scratch, gx, gy, mag2, 3) != 0) {
        dc_arena_release(arena, mark);
        return -1;
    }
    int32_t first = DC_CANNY_MARGIN, last = h - 1 - DC_CANNY_MARGIN; /* rows that may hold edges */
    for (int32_t y = 0; y < h; y++)
        if (y < first || y > last)
            memset(edges + (size_t)y * (size_t)w, 0, (size_t)w);
    if (w < 5 || h < 5) { /* dc_sobel_row's least width */
        memset(edges, 0, (size_t)w * (size_t)h);
        dc_arena_release(arena, mark);
        return 0;
    }
    for (int32_t y = first - 1; y <= last + 1; y++) {
        int slot = y % 3;
        /* The outermost rows (like the columns, sobel.h) have no neighbour
         * beyond them to be a maximum against: 0 there makes the first
         * usable line a maximum against the line inside it alone. */
        if (y == 0 || y == h - 1)
            memset(mag2[slot], 0, (size_t)w * sizeof(uint32_t));
        else
            dc_sobel_row(img, y, &scratch, gx[slot], gy[slot], mag2[slot]);
        int32_t ny = y - 1; /* the row whose three rows are now ready */
        if (ny < first)
            continue;
        const uint32_t *m[3] = {mag2[(ny - 1) % 3], mag2[ny % 3], mag2[(ny + 1) % 3]};
        nms_row(m, gx[ny % 3], gy[ny % 3], w, th, edges + (size_t)ny * (size_t)w, active + (size_t)ny * (size_t)astride);
    }
    dc_arena_release(arena, mark);
    return 0;
}

static inline void promote(uint8_t *edges, uint8_t *active, int32_t w, int32_t astride, uint32_t index)
{
    edges[index] = (uint8_t)((edges[index] & ~DC_EDGE_CLASS_MASK) | DC_EDGE_STRONG);
    uint32_t y = index / (uint32_t)w, x = index - y * (uint32_t)w;
    active[y * (uint32_t)astride + (x >> DC_CANNY_BLOCK_SHIFT)] |= DC_EDGE_STRONG;
}

static int has_strong_neighbour(const uint8_t *edges, uint32_t i, const int32_t nb[8])
{
    for (int k = 0; k < 8; k++)
        if ((edges[i + (uint32_t)nb[k]] & DC_EDGE_CLASS_MASK) == DC_EDGE_STRONG)
            return 1;
    return 0;
}

uint32_t dc_canny_hysteresis(uint8_t *edges, uint8_t *active, int32_t width, int32_t height, uint32_t *stack,
                             uint32_t stack_cap)
{
    const int32_t w = width, astride = dc_canny_active_stride(width);
    const int32_t nb[8] = {-w - 1, -w, -w + 1, -1, 1, w - 1, w, w + 1};
    uint32_t promoted = 0;
    int overflow = 0;
    /* Seeds are the weak pixels touching a strong one; a depth-first walk
     * from each promotes the weak pixels connected to it. Only blocks that
     * held weak pixels need a look, and board images have few of them. */
    for (int32_t y = DC_CANNY_MARGIN; y < height - DC_CANNY_MARGIN; y++) {
        const uint8_t *arow = active + (size_t)y * (size_t)astride;
        for (int32_t b = 0; b < astride; b++) {
            if (!(arow[b] & DC_EDGE_WEAK))
                continue;
            int32_t x = b << DC_CANNY_BLOCK_SHIFT, end = x + DC_CANNY_BLOCK < w ? x + DC_CANNY_BLOCK : w;
            for (; x < end; x++) {
                uint32_t i = (uint32_t)((size_t)y * (size_t)w + (size_t)x);
                if ((edges[i] & DC_EDGE_CLASS_MASK) != DC_EDGE_WEAK || !has_strong_neighbour(edges, i, nb))
                    continue;
                promote(edges, active, w, astride, i);
                promoted++;
                if (stack_cap == 0) {
                    overflow = 1;
                    continue;
                }
                uint32_t sp = 0;
                stack[sp++] = i;
                while (sp > 0) {
                    uint32_t q = stack[--sp];
                    for (int k = 0; k < 8; k++) {
                        uint32_t n = q + (uint32_t)nb[k];
                        if ((edges[n] & DC_EDGE_CLASS_MASK) != DC_EDGE_WEAK)
                            continue;
                        promote(edges, active, w, astride, n);
                        promoted++;
                        if (sp < stack_cap)
                            stack[sp++] = n;
                        else
                            overflow = 1;
                    }
                }
            }
        }
    }
    /* Rare: a chain longer than the stack. Sweep until nothing changes. */
    while (overflow) {
        overflow = 0;
        for (int32_t y = DC_CANNY_MARGIN; y < height - DC_CANNY_MARGIN; y++) {
            for (int32_t x = DC_CANNY_MARGIN; x < w - DC_CANNY_MARGIN; x++) {
                uint32_t i = (uint32_t)((size_t)y * (size_t)w + (size_t)x);
                if ((edges[i] & DC_EDGE_CLASS_MASK) == DC_EDGE_WEAK && has_strong_neighbour(edges, i, nb)) {
                    promote(edges, active, w, astride, i);
                    promoted++;
                    overflow = 1;
                }
            }
        }
    }
    return promoted;
}
