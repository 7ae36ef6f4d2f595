/* Dot candidates: canny edges -> hysteresis -> contours -> subpixel points
 * -> ellipse fit -> per-contour checks. The checks here look at one contour
 * alone (closed, elliptical, of one polarity with measurable contrast, within
 * the size limits); whether its contrast, residual and size agree with its
 * neighbours is left to the grid stage, which knows which blobs are
 * neighbours. */
#include "firmware/vision/blobs.h"

#include <string.h>

#include "firmware/vision/canny.h"
#include "firmware/vision/contour.h"
#include "firmware/vision/ellipse.h"
#include "firmware/vision/subpixel.h"

#define HYSTERESIS_STACK 65536u
#define CONTOUR_MIN_CAP 4096u
#define CONTOUR_MAX_CAP 32768u
#define DEFAULT_MIN_RADIUS 2 /* px: rct's 7-px dots measure 2.9 px */
#define MIN_AXIS_RATIO_Q16 (DC_Q16_ONE * 15 / 100) /* about 81 deg of tilt */
#define POLARITY_AGREEMENT_PERCENT 90
#define MIN_CONTRAST 4 /* grey levels */
#define ALL_SECTORS 0xFFFFu
#define SMALL_CONTOUR_POINTS 48
#define WIDE_KERNEL_MIN_PX 10 /* narrower contours use the 5-tap subpixel kernels */
/* Share of a contour's pixels that must be measured (their kernels inside
 * the frame) for a fit: a whole dot 0.5 px from the frame keeps about two
 * thirds (radius 8 px, 9-tap kernels), and an arc shorter than half the
 * outline leaves the centre loosely held. */
#define MIN_MEASURED_PERCENT 50
/* Mean bend per px^2 above which (flatter peaks: a magnitude profile wider
 * than sigma ~1.9 px, i.e. image blur over ~1.15 px) two-step samples
 * locate the edge better: the crossover measured on the benchmark renders (tests/bench/bench_detect.py)
 * with blur 0.5 to 3 px (mean bends -1.16 at 0.5 px, -0.99 at 0.8, -0.80
 * at 1.15, -0.44 at 2). */
#define BLURRED_BEND_Q16 (-4 * 65536 / 5)

static size_t round16(size_t n) { return (n + 15u) & ~(size_t)15u; }

static uint32_t contour_cap(int32_t w, int32_t h)
{
    /* A closed contour has at most 2 (bbox width + height) pixels; dots no
     * larger than the frame's short side fit easily. */
    uint32_t cap = 2u * (uint32_t)(w + h);
    return cap < CONTOUR_MIN_CAP ? CONTOUR_MIN_CAP : (cap > CONTOUR_MAX_CAP ? CONTOUR_MAX_CAP : cap);
}

static size_t contour_bytes(uint32_t cap)
{
    return round16((size_t)cap * sizeof(uint32_t)) + round16((size_t)cap * sizeof(dc_edge_point));
}

size_t dc_find_blobs_arena_bytes(int32_t width, int32_t height, uint32_t max_blobs)
{
    (void)max_blobs; /* candidates go to the caller's array, not the arena */
    if (width <= 0 || height <= 0 || width > DC_IMAGE_MAX_WIDTH || height > DC_IMAGE_MAX_HEIGHT)
        return 0;
    size_t map = round16((size_t)width * (size_t)height) + round16(dc_canny_active_bytes(width, height));
    size_t stage = dc_canny_scratch_bytes(width);
    size_t stack = round16(HYSTERESIS_STACK * sizeof(uint32_t));
    size_t contours = contour_bytes(contour_cap(width, height));
    if (stack > stage)
        stage = stack;
    if (contours > stage)
        stage = contours;
    return map + stage;
}

/* cos(k * 22.5 deg) in Q15, k = 0 .. 15. */
static const int32_t cos16_q15[16] = {32768,  30274,  23170,  12540,  0,     -12540, -23170, -30274,
                                      -32768, -30274, -23170, -12540, 0,     12540,  23170,  30274};
static int32_t sin16_q15(int k) { return cos16_q15[(k + 12) & 15]; }

/* Which of 16 equal sectors around the centre the offset (dx, dy) falls in. */
static uint32_t sector16(int64_t dx, int64_t dy)
{
    int64_t ax = dx < 0 ? -dx : dx, ay = dy < 0 ? -dy : dy;
    uint32_t k;
    if (ay * 32768 < ax * 13573) /* tan(22.5 deg) */
        k = 0;
    else if (ay < ax)
        k = 1;
    else if (ax * 32768 >= ay * 13573)
        k = 2;
    else
        k = 3;
    if (dy >= 0)
        return dx >= 0 ? k : 7 - k;
    return dx < 0 ? 8 + k : 15 - k;
}

typedef struct {
    int64_t sum;
    uint32_t count;
} grey_mean;

/* Adds the pixel nearest to centre + scale (a cos(phi) e1 + b sin(phi) e2). */
static void sample_ellipse(const dc_image *img, const dc_ellipse *e, dc_q30 c, dc_q30 s, int k, dc_q16 scale,
                           grey_mean *acc)
{
    int64_t ua = ((int64_t)e->major / 2 * cos16_q15[k]) >> 15; /* along the major axis, Q16 px */
    int64_t vb = ((int64_t)e->minor / 2 * sin16_q15(k)) >> 15; /* along the minor axis */
    int64_t dx = (ua * c - vb * s) >> 30, dy = (ua * s + vb * c) >> 30;
    int64_t px = e->cx + ((dx * scale) >> 16), py = e->cy + ((dy * scale) >> 16);
    int32_t x = (int32_t)((px + DC_Q16_HALF) >> 16), y = (int32_t)((py + DC_Q16_HALF) >> 16);
    if (x < 0 || y < 0 || x >= img->width || y >= img->height)
        return;
    acc->sum += dc_image_at(img, x, y);
    acc->count++;
}

/* Mean grey in a ring just outside the edge's blur (*outside) minus the
 * mean grey inside (the centre and half-way out); > 0 for a dark dot. */
static int32_t ellipse_contrast(const dc_image *img, const dc_ellipse *e, int32_t *outside)
{
    *outside = 0;
    dc_q30 c, s;
    dc_cos_sin_q30(e->angle_deg, &c, &s);
    grey_mean in = {0, 0}, out = {0, 0};
    sample_ellipse(img, e, c, s, 0, 0, &in);
    for (int k = 0; k < 16; k += 2)
        sample_ellipse(img, e, c, s, k, DC_Q16_HALF, &in);
    /* Out past the edge's blur (~2.5 px) but short of a neighbour dot. */
    dc_q16 semi_minor = e->minor / 2 > DC_Q16_ONE ? e->minor / 2 : DC_Q16_ONE;
    dc_q16 scale = DC_Q16_ONE + dc_q16_div(dc_q16_ratio(5, 2), semi_minor);
    if (scale < DC_Q16_ONE + DC_Q16_ONE * 3 / 10)
        scale = DC_Q16_ONE + DC_Q16_ONE * 3 / 10;
    if (scale > DC_Q16_ONE * 16 / 10)
        scale = DC_Q16_ONE * 16 / 10;
    for (int k = 0; k < 16; k++)
        sample_ellipse(img, e, c, s, k, scale, &out);
    if (in.count == 0 || out.count == 0)
        return 0;
    int64_t mean_in = in.sum / in.count, mean_out = out.sum / out.count;
    *outside = (int32_t)mean_out;
    return (int32_t)(mean_out - mean_in);
}

typedef struct {
    const dc_image *img;
    uint8_t *edges;
    int32_t min_radius, max_radius;
    dc_polarity polarity;
    dc_blob_stats *stats;
} blob_context;

/* Whether a contour goes all round a centre, given the sectors (sector16)
 * its points fall in: 1 closed, 0 open. A small contour has too few points
 * for 16 sectors: pairs of them will do. */
static int closed(const dc_contour *ct, uint32_t sectors)
{
    int small = ct->count < SMALL_CONTOUR_POINTS;
    if (small)
        sectors = (sectors | (sectors >> 1)) & 0x5555u;
    return sectors == (small ? 0x5555u : ALL_SECTORS);
}

/* Lines from the frame's outermost pixels (line 0, which never holds an
 * edge) within which a contour is looked at for a cut: the gradient of the
 * first DC_SOBEL_MARGIN lines reads replicated pixels (sobel.h), so there an
 * outline that runs out of the frame may fade before line 1. */
#define CUT_LINES 3

/* Distance of pixel (x, y) from the nearest outermost line of the frame. */
static int32_t border_distance(const blob_context *ctx, int32_t x, int32_t y)
{
    int32_t dx = x < ctx->img->width - 1 - x ? x : ctx->img->width - 1 - x;
    int32_t dy = y < ctx->img->height - 1 - y ? y : ctx->img->height - 1 - y;
    return dx < dy ? dx : dy;
}

/* Whether a contour's pixels on line `at` (x = at when vertical, else
 * y = at), between lo and hi along it, form one run but for holes of at
 * most RUN_HOLE px: where a whole outline's tangent point falls half-way
 * between two pixel lines, noise makes its ridge step between them. The
 * chord a cut leaves is longer. */
#define RUN_HOLE 2
#define RUN_SPAN_MAX 256
static int one_run(const dc_contour *ct, const uint32_t *pixels, int vertical, int32_t at, int32_t lo, int32_t hi)
{
    if (hi - lo >= RUN_SPAN_MAX)
        return 0;
    uint32_t on[RUN_SPAN_MAX / 32] = {0};
    for (uint32_t i = 0; i < ct->count; i++) {
        int32_t x = dc_contour_x(pixels[i]), y = dc_contour_y(pixels[i]);
        if ((vertical ? x : y) == at) {
            int32_t k = (vertical ? y : x) - lo;
            on[k >> 5] |= 1u << (k & 31);
        }
    }
    int32_t hole = 0;
    for (int32_t k = 0; k <= hi - lo; k++) {
        hole = on[k >> 5] & (1u << (k & 31)) ? 0 : hole + 1;
        if (hole > RUN_HOLE)
            return 0;
    }
    return 1;
}

/* Dots cut by the frame's edge are dropped: their centre cannot be
 * measured. A whole outline near the frame leaves a closed edge ring (canny
 * finds edges to line 1, canny.h). One that runs out of the frame leaves an
 * arc: at each place where it meets the frame the ridge either ends (an end
 * pixel, with one neighbour or none in the 8-connected ring) or runs on to
 * the frame's first usable line and crosses it, leaving that line's pixels
 * in two runs with the missing arc's chord between them. So a contour near
 * the frame is cut when it has an end pixel within CUT_LINES of the frame,
 * or when its pixels on its extreme line on a side that close do not form
 * one run (one_run). A whole outline only touches its extreme line, in one
 * run around its tangent point. A cut shallower than about half a pixel
 * can look whole, and moves the centre by far less. (The fitted ellipse is
 * no guide: on a distorted dot it can overshoot the outline by a pixel or
 * two.) */
static int cut_by_border(const blob_context *ctx, const dc_contour *ct, const uint32_t *pixels)
{
    const int32_t w = ctx->img->width, h = ctx->img->height;
    /* each side's extreme line and its distance from the outermost line */
    const int32_t at[4] = {ct->min_x, ct->max_x, ct->min_y, ct->max_y};
    const int32_t dist[4] = {ct->min_x, w - 1 - ct->max_x, ct->min_y, h - 1 - ct->max_y};
    if (dist[0] > CUT_LINES && dist[1] > CUT_LINES && dist[2] > CUT_LINES && dist[3] > CUT_LINES)
        return 0;
    for (int side = 0; side < 4; side++) {
        if (dist[side] > CUT_LINES)
            continue;
        int32_t lo = INT32_MAX, hi = INT32_MIN, n = 0;
        for (uint32_t i = 0; i < ct->count; i++) {
            int32_t x = dc_contour_x(pixels[i]), y = dc_contour_y(pixels[i]);
            int32_t on = side < 2 ? x : y, along = side < 2 ? y : x;
            if (on != at[side])
                continue;
            lo = along < lo ? along : lo;
            hi = along > hi ? along : hi;
            n++;
        }
        if (n > 0 && hi - lo + 1 != n && !one_run(ct, pixels, side < 2, at[side], lo, hi))
            return 1;
    }
    /* End pixels: the map's strong neighbours of a pixel are all in its
     * own (8-connected) contour. */
    for (uint32_t i = 0; i < ct->count; i++) {
        int32_t x = dc_contour_x(pixels[i]), y = dc_contour_y(pixels[i]);
        if (border_distance(ctx, x, y) > CUT_LINES)
            continue;
        const uint8_t *e = ctx->edges + (size_t)y * (size_t)w + (size_t)x;
        int neighbours = 0;
        for (int32_t dy = -1; dy <= 1; dy++)
            for (int32_t dx = -1; dx <= 1; dx++)
                neighbours += (dx || dy) && (e[dy * w + dx] & DC_EDGE_CLASS_MASK) == DC_EDGE_STRONG;
        if (neighbours < 2)
            return 1;
    }
    return 0;
}

/* Whether a contour on the frame's first usable line (line 1) has an
 * outline that passes the centre of the outermost pixel beside it: that
 * pixel's grey is more than REACH_SIXTEENTHS / 16 of the way from the grey
 * outside the dot to the grey inside (outside - contrast, ellipse_contrast).
 * A whole outline half a pixel from the frame's edge runs through that
 * centre and, curving away, covers a little less than half of the pixel;
 * one the frame cuts covers more. The ring then still closes along line 1
 * (canny.h), so this is the only sign of such a cut. */
#define REACH_SIXTEENTHS 9
static int reaches_outermost_pixel(const blob_context *ctx, const dc_contour *ct, const uint32_t *pixels,
                                   int32_t outside, int32_t contrast)
{
    const int32_t w = ctx->img->width, h = ctx->img->height;
    if (ct->min_x > 1 && ct->min_y > 1 && ct->max_x < w - 2 && ct->max_y < h - 2)
        return 0;
    const int32_t sign = contrast < 0 ? -1 : 1, c = sign * contrast;
    for (uint32_t i = 0; i < ct->count; i++) {
        int32_t x = dc_contour_x(pixels[i]), y = dc_contour_y(pixels[i]);
        int32_t outer[4][2] = {{0, y}, {w - 1, y}, {x, 0}, {x, h - 1}};
        int on[4] = {x == 1, x == w - 2, y == 1, y == h - 2};
        for (int side = 0; side < 4; side++) {
            if (!on[side])
                continue;
            int32_t towards = sign * (outside - dc_image_at(ctx->img, outer[side][0], outer[side][1]));
            if (16 * towards > REACH_SIXTEENTHS * c)
                return 1;
        }
    }
    return 0;
}

static int reject_clipped(blob_context *ctx)
{
    ctx->stats->rejected_clipped++;
    return 0;
}

static int reject_shape(blob_context *ctx)
{
    ctx->stats->rejected_shape++;
    return 0;
}

static int reject_polarity(blob_context *ctx)
{
    ctx->stats->rejected_polarity++;
    return 0;
}

/* The subpixel points of a contour's pixels whose kernels at this scale
 * fit in the frame (dc_subpixel_fits), packed into pts[0 .. *n); the rest,
 * next to the frame's edge, would be measured from pixels it does not hold.
 * Returns the mean bend of the magnitude peaks per px^2 (Q16,
 * dc_edge_point.bend), which measures the edge's blur. */
static int32_t subpixel_points(const blob_context *ctx, const dc_contour *ct, const uint32_t *pixels,
                               dc_subpixel_scale scale, dc_edge_point *pts, uint32_t *n)
{
    const int32_t w = ctx->img->width, h = ctx->img->height;
    int64_t bend = 0;
    uint32_t bent = 0, kept = 0;
    for (uint32_t i = 0; i < ct->count; i++) {
        int32_t x = dc_contour_x(pixels[i]), y = dc_contour_y(pixels[i]);
        if (!dc_subpixel_fits(w, h, x, y, scale))
            continue;
        uint32_t dir = (ctx->edges[(size_t)y * (size_t)w + (size_t)x] & DC_EDGE_DIR_MASK) >> DC_EDGE_DIR_SHIFT;
        dc_edge_point *p = &pts[kept++];
        dc_subpixel_edge(ctx->img, x, y, dir, scale, p);
        if (p->bend < 0) {
            /* diagonal steps are sqrt(2) px: twice the bend of an axis step */
            bend += dir == DC_DIR_DIAG || dir == DC_DIR_ANTI ? p->bend / 2 : p->bend;
            bent++;
        }
    }
    *n = kept;
    return bent ? (int32_t)(bend / bent) : 0;
}

/* Turns one contour into a candidate. Returns 1 and fills *out if it is one. */
static int examine_contour(blob_context *ctx, const dc_contour *ct, const uint32_t *pixels, dc_edge_point *pts,
                           dc_blob *out)
{
    if (ct->truncated)
        return reject_shape(ctx);
    if (cut_by_border(ctx, ct, pixels))
        return reject_clipped(ctx);
    int32_t bw = ct->max_x - ct->min_x + 1, bh = ct->max_y - ct->min_y + 1;
    int32_t span = bw > bh ? bw : bh, narrow = bw > bh ? bh : bw;
    /* Cheap tests first: a closed ring of this bounding box has between
     * ~1.4 and 2 (bw + bh) pixels (a little slack for small gaps). */
    if (span < 2 * ctx->min_radius || span > 2 * ctx->max_radius + 4)
        return reject_shape(ctx);
    if (narrow * 100 < span * 10 || ct->count * 10 < (uint32_t)span * 12 || ct->count > 2u * (uint32_t)(bw + bh) + 8u)
        return reject_shape(ctx);

    /* Closure on whole pixels around the box's centre, before the costly
     * subpixel work; the fitted centre checks it again below. */
    uint32_t box_sectors = 0;
    for (uint32_t i = 0; i < ct->count; i++) {
        int64_t dx = 2 * dc_contour_x(pixels[i]) - (ct->min_x + ct->max_x);
        int64_t dy = 2 * dc_contour_y(pixels[i]) - (ct->min_y + ct->max_y);
        box_sectors |= 1u << sector16(dx, dy);
    }
    if (!closed(ct, box_sectors))
        return reject_shape(ctx);

    dc_subpixel_scale scale = narrow >= WIDE_KERNEL_MIN_PX ? DC_SUBPIXEL_WIDE : DC_SUBPIXEL_NARROW;
    uint32_t n;
    if (subpixel_points(ctx, ct, pixels, scale, pts, &n) > BLURRED_BEND_Q16 && scale == DC_SUBPIXEL_WIDE)
        subpixel_points(ctx, ct, pixels, DC_SUBPIXEL_FAR, pts, &n); /* the same pixels fit */
    /* Next to the frame's edge the fit has the rest of the outline: most of it. */
    if (n * 100 < ct->count * MIN_MEASURED_PERCENT)
        return reject_shape(ctx);
    dc_ellipse e;
    if (dc_ellipse_fit(pts, n, &e) != 0)
        return reject_shape(ctx);
    dc_q16 semi_major = e.major / 2;
    if (semi_major < dc_q16_from_int(ctx->min_radius) || semi_major > dc_q16_from_int(ctx->max_radius))
        return reject_shape(ctx);
    if (dc_q16_div(e.minor, e.major) < MIN_AXIS_RATIO_Q16)
        return reject_shape(ctx);
    /* Elliptical: RMS distance within 0.15 px plus 2% of the semi-major axis
     * (lens distortion bends big dots away from a true ellipse). */
    if (e.residual > DC_Q16_ONE * 15 / 100 + semi_major / 50)
        return reject_shape(ctx);

    /* Closed: edge points all round the centre, and the gradient pointing
     * the same way (out of a dark dot, into a light one) nearly everywhere. */
    uint32_t sectors = 0, outward = 0;
    for (uint32_t i = 0; i < n; i++) {
        int64_t dx = (int64_t)pts[i].x - e.cx, dy = (int64_t)pts[i].y - e.cy;
        sectors |= 1u << sector16(dx, dy);
        outward += dx * pts[i].gx + dy * pts[i].gy > 0;
    }
    if (n < ct->count) /* the pixels left unmeasured next to the frame's edge close it too */
        for (uint32_t i = 0; i < ct->count; i++) {
            int64_t dx = dc_q16_from_int(dc_contour_x(pixels[i])) - e.cx;
            int64_t dy = dc_q16_from_int(dc_contour_y(pixels[i])) - e.cy;
            sectors |= 1u << sector16(dx, dy);
        }
    if (!closed(ct, sectors))
        return reject_shape(ctx);
    uint32_t inward = n - outward;
    uint8_t polarity;
    if (outward * 100 >= n * POLARITY_AGREEMENT_PERCENT)
        polarity = DC_POLARITY_DARK;
    else if (inward * 100 >= n * POLARITY_AGREEMENT_PERCENT)
        polarity = DC_POLARITY_LIGHT;
    else
        return reject_polarity(ctx);
    if (ctx->polarity != DC_POLARITY_ANY && (uint8_t)ctx->polarity != polarity)
        return reject_polarity(ctx);
    int32_t outside, signed_contrast = ellipse_contrast(ctx->img, &e, &outside);
    int32_t contrast = polarity == DC_POLARITY_LIGHT ? -signed_contrast : signed_contrast;
    if (contrast < MIN_CONTRAST)
        return reject_polarity(ctx);
    if (reaches_outermost_pixel(ctx, ct, pixels, outside, signed_contrast))
        return reject_clipped(ctx);

    out->u = e.cx;
    out->v = e.cy;
    out->major = e.major;
    out->minor = e.minor;
    out->angle_deg = e.angle_deg;
    out->residual = e.residual;
    out->contrast = (uint16_t)(contrast > 65535 ? 65535 : contrast);
    out->edge_points = (uint16_t)(e.used > 65535 ? 65535 : e.used);
    out->polarity = polarity;
    out->clipped = 0;
    return 1;
}

int32_t dc_find_blobs(const dc_image *img, const dc_blob_params *params, dc_arena *arena, dc_blob *blobs,
                      uint32_t blobs_cap)
{
    return dc_find_blobs_ex(img, params, arena, blobs, blobs_cap, NULL);
}

int32_t dc_find_blobs_ex(const dc_image *img, const dc_blob_params *params, dc_arena *arena, dc_blob *blobs,
                         uint32_t blobs_cap, dc_blob_stats *stats)
{
    dc_blob_stats local;
    if (stats == NULL)
        stats = &local;
    memset(stats, 0, sizeof *stats);
    if (!dc_image_valid(img) || (blobs == NULL && blobs_cap > 0))
        return DC_BLOBS_E_IMAGE;
    if (arena == NULL)
        return DC_BLOBS_E_ARENA;
    int32_t w = img->width, h = img->height;
    blob_context ctx;
    ctx.img = img;
    ctx.stats = stats;
    ctx.polarity = params != NULL ? params->polarity : DC_POLARITY_ANY;
    ctx.min_radius = params != NULL && params->min_radius_px > 0 ? params->min_radius_px : DEFAULT_MIN_RADIUS;
    ctx.max_radius = params != NULL && params->max_radius_px > 0 ? params->max_radius_px : (w > h ? w : h) / 2;

    size_t mark = dc_arena_mark(arena), peak_before = arena->peak;
    arena->peak = arena->used;
    int32_t result = 0;
    uint8_t *edges = dc_arena_alloc(arena, (size_t)w * (size_t)h);
    uint8_t *active = dc_arena_alloc(arena, dc_canny_active_bytes(w, h));
    dc_canny_thresholds th;
    if (edges == NULL || active == NULL || dc_canny_thresholds_estimate(img, arena, &th) != 0 ||
        dc_canny_edges(img, &th, arena, edges, active) != 0) {
        result = DC_BLOBS_E_ARENA;
        goto done;
    }
    stats->low2 = th.low2;
    stats->high2 = th.high2;
    stats->noise2 = th.noise2;
    ctx.edges = edges;

    size_t stage = dc_arena_mark(arena);
    uint32_t *stack = dc_arena_alloc_array(arena, HYSTERESIS_STACK, sizeof(uint32_t));
    if (stack == NULL) {
        result = DC_BLOBS_E_ARENA;
        goto done;
    }
    dc_canny_hysteresis(edges, active, w, h, stack, HYSTERESIS_STACK);
    dc_arena_release(arena, stage);

    uint32_t cap = contour_cap(w, h);
    uint32_t *pixels = dc_arena_alloc_array(arena, cap, sizeof(uint32_t));
    dc_edge_point *pts = dc_arena_alloc_array(arena, cap, sizeof(dc_edge_point));
    if (pixels == NULL || pts == NULL) {
        result = DC_BLOBS_E_ARENA;
        goto done;
    }
    dc_contour_scan scan;
    dc_contour_scan_init(&scan, edges, active, w, h);
    dc_contour ct;
    uint32_t found = 0;
    while (dc_contour_next(&scan, pixels, cap, &ct)) {
        stats->contours++;
        stats->edge_pixels += ct.count;
        dc_blob b;
        if (!examine_contour(&ctx, &ct, pixels, pts, &b))
            continue;
        if (found < blobs_cap)
            blobs[found++] = b;
        else
            stats->dropped_cap++;
    }
    result = (int32_t)found;
done:
    stats->arena_peak = arena->peak - mark;
    if (peak_before > arena->peak)
        arena->peak = peak_before;
    dc_arena_release(arena, mark);
    return result;
}
