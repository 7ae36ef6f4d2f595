/* Contour linking on hand-made edge maps: components, bounding boxes, marks,
 * truncation, and the activity map. */
#include "tests/c/test_util.h"

#include "firmware/vision/canny.h"
#include "firmware/vision/contour.h"

enum { W = 80, H = 60 };
static uint8_t map[W * H], active[((W + 31) / 32) * H];

static void put(int x, int y, uint8_t cls)
{
    map[y * W + x] = cls;
    active[y * dc_canny_active_stride(W) + (x >> DC_CANNY_BLOCK_SHIFT)] |= cls;
}

/* Square ring of side 2r+1 around (cx, cy), 8-connected. */
static int ring(int cx, int cy, int r, uint8_t cls)
{
    int n = 0;
    for (int k = -r; k <= r; k++) {
        put(cx + k, cy - r, cls);
        put(cx + k, cy + r, cls);
        n += 2;
    }
    for (int k = -r + 1; k <= r - 1; k++) {
        put(cx - r, cy + k, cls);
        put(cx + r, cy + k, cls);
        n += 2;
    }
    return n;
}

static void reset(void)
{
    memset(map, 0, sizeof map);
    memset(active, 0, sizeof active);
}

static void components_come_back_whole_and_in_raster_order(void **state)
{
    (void)state;
    reset();
    int n1 = ring(20, 20, 6, DC_EDGE_STRONG);
    int n2 = ring(50, 22, 4, DC_EDGE_STRONG);
    for (int x = 10; x < 60; x++) /* a line, touching nothing */
        put(x, 45, DC_EDGE_STRONG);
    for (int k = 0; k < 10; k++) /* a diagonal chain: 8-connected only */
        put(65 + k, 30 + k, DC_EDGE_STRONG);
    put(70, 10, DC_EDGE_WEAK); /* weak pixels are not contours */
    dc_contour_scan scan;
    dc_contour_scan_init(&scan, map, active, W, H);
    uint32_t px[512];
    dc_contour c;
    assert_int_equal(dc_contour_next(&scan, px, 512, &c), 1);
    assert_int_equal(c.count, (uint32_t)n1);
    assert_true(c.min_x == 14 && c.max_x == 26 && c.min_y == 14 && c.max_y == 26);
    assert_false(c.truncated);
    for (uint32_t i = 0; i < c.count; i++) {
        int x = dc_contour_x(px[i]), y = dc_contour_y(px[i]);
        assert_true(map[y * W + x] & DC_EDGE_MARK);
    }
    assert_int_equal(dc_contour_next(&scan, px, 512, &c), 1);
    assert_int_equal(c.count, (uint32_t)n2);
    assert_true(c.min_x == 46 && c.min_y == 18);
    assert_int_equal(dc_contour_next(&scan, px, 512, &c), 1);
    assert_int_equal(c.count, 10u);
    assert_true(c.min_x == 65 && c.max_y == 39);
    assert_int_equal(dc_contour_next(&scan, px, 512, &c), 1);
    assert_int_equal(c.count, 50u);
    assert_int_equal(dc_contour_next(&scan, px, 512, &c), 0);
    assert_int_equal(c.count, 0u);
    /* A new scan of the same map finds nothing: everything is marked. */
    dc_contour_scan_init(&scan, map, active, W, H);
    assert_int_equal(dc_contour_next(&scan, px, 512, &c), 0);
}

static void long_components_are_truncated_and_the_rest_returned_later(void **state)
{
    (void)state;
    reset();
    int n = ring(30, 30, 10, DC_EDGE_STRONG);
    dc_contour_scan scan;
    dc_contour_scan_init(&scan, map, active, W, H);
    uint32_t px[16];
    dc_contour c;
    uint32_t total = 0, pieces = 0, truncated = 0;
    while (dc_contour_next(&scan, px, 16, &c)) {
        assert_true(c.count <= 16);
        total += c.count;
        pieces++;
        truncated += c.truncated;
    }
    assert_int_equal(total, (uint32_t)n);
    assert_true(pieces >= (uint32_t)n / 16);
    assert_true(truncated >= 1);
    dc_contour_scan_init(&scan, map, active, W, H);
    assert_int_equal(dc_contour_next(&scan, px, 0, &c), 0); /* no room at all */
}

static void inactive_blocks_are_skipped(void **state)
{
    (void)state;
    reset();
    ring(40, 30, 5, DC_EDGE_STRONG);
    memset(active, 0, sizeof active); /* the map says: nothing here */
    dc_contour_scan scan;
    dc_contour_scan_init(&scan, map, active, W, H);
    uint32_t px[64];
    dc_contour c;
    assert_int_equal(dc_contour_next(&scan, px, 64, &c), 0);
    assert_int_equal(dc_contour_pack(4095, 8191), 4095u | (8191u << 16));
    assert_int_equal(dc_contour_x(dc_contour_pack(4095, 8191)), 4095);
    assert_int_equal(dc_contour_y(dc_contour_pack(4095, 8191)), 8191);
}

DC_TEST_MAIN(
    cmocka_unit_test(components_come_back_whole_and_in_raster_order),
    cmocka_unit_test(long_components_are_truncated_and_the_rest_returned_later),
    cmocka_unit_test(inactive_blocks_are_skipped))
