/* The grey image out of each pixel layout a libcamera camera may offer, on
 * buffers whose Y is known: chroma and row padding hold values that would
 * show if they leaked into the grey, and short buffers are refused at the
 * exact byte. */
#include "tests/c/test_util.h"

#include "firmware/hal/linux/grey_frame.h"

/* The Y the test frames carry: distinct along rows and columns. */
static uint8_t known_y(int32_t x, int32_t y) { return (uint8_t)(x * 7 + y * 31 + 3); }

#define PAD 0xEE
#define CHROMA_U 0x11
#define CHROMA_V 0xF0

static void assert_grey_is_known(const dc_image *img, int32_t w, int32_t h)
{
    assert_int_equal(img->width, w);
    assert_int_equal(img->height, h);
    for (int32_t y = 0; y < h; y++)
        for (int32_t x = 0; x < w; x++)
            assert_int_equal(dc_image_at(img, x, y), known_y(x, y));
}

/* A planar Y plane at `offset` in buf, then chroma after it. Returns the
 * plane's length (stride x height). */
static size_t fill_planar(uint8_t *buf, size_t cap, size_t offset, int32_t w, int32_t h, int32_t stride,
                          size_t chroma_bytes)
{
    memset(buf, PAD, cap);
    for (int32_t y = 0; y < h; y++)
        for (int32_t x = 0; x < w; x++)
            buf[offset + (size_t)y * (size_t)stride + (size_t)x] = known_y(x, y);
    size_t len = (size_t)stride * (size_t)h;
    for (size_t k = 0; k < chroma_bytes; k++) /* NV12: UVUV..., YUV420: U... then V... */
        buf[offset + len + k] = k % 2 ? CHROMA_V : CHROMA_U;
    assert_true(offset + len + chroma_bytes <= cap);
    return len;
}

static void test_nv12_y_plane_is_viewed_in_place(void **state)
{
    (void)state;
    /* 6x4 NV12 with its rows padded to 8, Y at offset 0, UV (6x2 bytes of 8) after. */
    static uint8_t buf[8 * 4 + 8 * 2];
    size_t len = fill_planar(buf, sizeof buf, 0, 6, 4, 8, 8 * 2);
    dc_grey_format f = {DC_GREY_PLANAR, 6, 4, 8};
    dc_grey_plane p = {buf, sizeof buf, 0, len};
    dc_image img;
    const char *why = NULL;
    assert_int_equal(dc_grey_extract(&f, &p, NULL, 0, &img, &why), 0);
    assert_ptr_equal(img.data, buf); /* no copy */
    assert_int_equal(img.stride, 8);
    assert_grey_is_known(&img, 6, 4);
    assert_int_equal(dc_grey_scratch_bytes(&f), 0);
}

static void test_yuv420_y_plane_at_an_offset(void **state)
{
    (void)state;
    /* Planes share one dma-buf: Y starts 64 bytes in, U and V follow; odd size 7x5, stride 12. */
    static uint8_t buf[64 + 12 * 5 + 6 * 3 * 2];
    size_t len = fill_planar(buf, sizeof buf, 64, 7, 5, 12, 6 * 3 * 2);
    dc_grey_format f = {DC_GREY_PLANAR, 7, 5, 12};
    dc_grey_plane p = {buf, sizeof buf, 64, len};
    dc_image img;
    const char *why = NULL;
    assert_int_equal(dc_grey_extract(&f, &p, NULL, 0, &img, &why), 0);
    assert_ptr_equal(img.data, buf + 64);
    assert_grey_is_known(&img, 7, 5);
}

static void test_r8_odd_size_with_padding(void **state)
{
    (void)state;
    static uint8_t buf[16 * 3];
    size_t len = fill_planar(buf, sizeof buf, 0, 5, 3, 16, 0);
    dc_grey_format f = {DC_GREY_PLANAR, 5, 3, 16};
    dc_grey_plane p = {buf, sizeof buf, 0, len};
    dc_image img;
    const char *why = NULL;
    assert_int_equal(dc_grey_extract(&f, &p, NULL, 0, &img, &why), 0);
    assert_grey_is_known(&img, 5, 3);
}

/* Packed 4:2:2 with its Y at byte y_at of each pair (0: YUYV/YVYU, 1: UYVY/VYUY);
 * u_first picks the chroma order within a macropixel. */
static size_t fill_packed(uint8_t *buf, size_t cap, int32_t w, int32_t h, int32_t stride, int y_at, int u_first)
{
    memset(buf, PAD, cap);
    for (int32_t y = 0; y < h; y++)
        for (int32_t x = 0; x < w; x++) {
            uint8_t *pair = buf + (size_t)y * (size_t)stride + 2 * (size_t)x;
            pair[y_at] = known_y(x, y);
            pair[1 - y_at] = (x % 2 == 0) == (u_first != 0) ? CHROMA_U : CHROMA_V;
        }
    /* The last row ends at its last pixel: a buffer may stop there. */
    return (size_t)stride * (size_t)(h - 1) + 2 * (size_t)w;
}

static void check_packed(dc_grey_layout layout, int y_at, int u_first)
{
    enum { W = 5, H = 3, STRIDE = 14 };
    static uint8_t buf[STRIDE * H];
    static uint8_t grey[W * H];
    size_t len = fill_packed(buf, sizeof buf, W, H, STRIDE, y_at, u_first);
    dc_grey_format f = {layout, W, H, STRIDE};
    dc_grey_plane p = {buf, len, 0, len};
    assert_int_equal(dc_grey_scratch_bytes(&f), W * H);
    dc_image img;
    const char *why = NULL;
    memset(grey, 0, sizeof grey);
    assert_int_equal(dc_grey_extract(&f, &p, grey, sizeof grey, &img, &why), 0);
    assert_ptr_equal(img.data, grey);
    assert_int_equal(img.stride, W);
    assert_grey_is_known(&img, W, H);
    /* One byte of scratch short: refused, nothing written past it. */
    assert_int_equal(dc_grey_extract(&f, &p, grey, sizeof grey - 1, &img, &why), -1);
    assert_non_null(strstr(why, "grey buffer"));
}

static void test_yuyv_and_its_byte_orders(void **state)
{
    (void)state;
    check_packed(DC_GREY_Y_EVEN, 0, 1); /* YUYV */
    check_packed(DC_GREY_Y_EVEN, 0, 0); /* YVYU */
    check_packed(DC_GREY_Y_ODD, 1, 1);  /* UYVY */
    check_packed(DC_GREY_Y_ODD, 1, 0);  /* VYUY */
}

static void test_short_buffers_are_refused_at_the_exact_byte(void **state)
{
    (void)state;
    static uint8_t buf[256];
    const char *why = NULL;
    dc_image img;
    uint8_t grey[64];
    /* Planar 6x4 stride 8: the last byte read is 3 * 8 + 5. */
    dc_grey_format f = {DC_GREY_PLANAR, 6, 4, 8};
    dc_grey_plane p = {buf, sizeof buf, 10, 3 * 8 + 6};
    assert_int_equal(dc_grey_check(&f, &p, &why), 0);
    p.length--;
    assert_int_equal(dc_grey_check(&f, &p, &why), -1);
    assert_non_null(strstr(why, "too short"));
    assert_int_equal(dc_grey_extract(&f, &p, grey, sizeof grey, &img, &why), -1);
    /* Packed 5x3 stride 12: 2 * 12 + 10 bytes. */
    dc_grey_format g = {DC_GREY_Y_ODD, 5, 3, 12};
    dc_grey_plane q = {buf, sizeof buf, 0, 2 * 12 + 10};
    assert_int_equal(dc_grey_check(&g, &q, &why), 0);
    q.length--;
    assert_int_equal(dc_grey_extract(&g, &q, grey, sizeof grey, &img, &why), -1);
    assert_non_null(strstr(why, "too short"));
    /* A plane that claims more than its mapping holds. */
    dc_grey_plane r = {buf, 40, 10, 31};
    assert_int_equal(dc_grey_check(&f, &r, &why), -1);
    assert_non_null(strstr(why, "outside its mapping"));
    dc_grey_plane s = {buf, 40, 41, 0};
    assert_int_equal(dc_grey_check(&f, &s, &why), -1);
    dc_grey_plane huge = {buf, 40, 10, SIZE_MAX};
    assert_int_equal(dc_grey_check(&f, &huge, &why), -1);
}

static void test_bad_formats_are_refused(void **state)
{
    (void)state;
    static uint8_t buf[4096];
    dc_grey_plane p = {buf, sizeof buf, 0, sizeof buf};
    const char *why = NULL;
    dc_grey_format stride_short = {DC_GREY_PLANAR, 8, 4, 7};
    assert_int_equal(dc_grey_check(&stride_short, &p, &why), -1);
    assert_non_null(strstr(why, "stride"));
    dc_grey_format packed_stride_short = {DC_GREY_Y_EVEN, 8, 4, 15}; /* 8 px of YUYV are 16 bytes */
    assert_int_equal(dc_grey_check(&packed_stride_short, &p, &why), -1);
    assert_non_null(strstr(why, "stride"));
    dc_grey_format empty = {DC_GREY_PLANAR, 0, 4, 8};
    assert_int_equal(dc_grey_check(&empty, &p, &why), -1);
    dc_grey_format big = {DC_GREY_PLANAR, 9000, 1, 9000};
    assert_int_equal(dc_grey_check(&big, &p, &why), -1);
    dc_grey_format unknown = {(dc_grey_layout)7, 8, 4, 8};
    assert_int_equal(dc_grey_check(&unknown, &p, &why), -1);
    assert_non_null(strstr(why, "layout"));
    dc_grey_format ok = {DC_GREY_PLANAR, 8, 4, 8};
    dc_grey_plane none = {NULL, 0, 0, 0};
    assert_int_equal(dc_grey_check(&ok, &none, &why), -1);
}

DC_TEST_MAIN(cmocka_unit_test(test_nv12_y_plane_is_viewed_in_place), cmocka_unit_test(test_yuv420_y_plane_at_an_offset),
             cmocka_unit_test(test_r8_odd_size_with_padding), cmocka_unit_test(test_yuyv_and_its_byte_orders),
             cmocka_unit_test(test_short_buffers_are_refused_at_the_exact_byte),
             cmocka_unit_test(test_bad_formats_are_refused))
