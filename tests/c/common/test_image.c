/* The image view: every rejected size, and addressing with a stride. */
#include "tests/c/test_util.h"

#include "common/image.h"

static void test_init_rejects_bad_views(void **state)
{
    (void)state;
    static uint8_t px[64];
    dc_image img;
    assert_int_equal(dc_image_init(&img, 8, 8, 8, px), 0);
    assert_int_equal(dc_image_init(NULL, 8, 8, 8, px), -1);
    assert_int_equal(dc_image_init(&img, 8, 8, 8, NULL), -1);
    assert_int_equal(dc_image_init(&img, 0, 8, 8, px), -1);
    assert_int_equal(dc_image_init(&img, 8, -1, 8, px), -1);
    assert_int_equal(dc_image_init(&img, 8, 8, 7, px), -1);
    assert_int_equal(dc_image_init(&img, DC_IMAGE_MAX_WIDTH + 1, 1, DC_IMAGE_MAX_WIDTH + 1, px), -1);
    assert_int_equal(dc_image_init(&img, 1, DC_IMAGE_MAX_HEIGHT + 1, 1, px), -1);
    assert_int_equal(dc_image_init(&img, DC_IMAGE_MAX_WIDTH, DC_IMAGE_MAX_HEIGHT, DC_IMAGE_MAX_WIDTH, px), 0);
}

static void test_valid_checks_hand_made_views(void **state)
{
    (void)state;
    static uint8_t px[64];
    dc_image good = {8, 8, 8, px};
    assert_int_equal(dc_image_valid(&good), 1);
    assert_int_equal(dc_image_valid(NULL), 0);
    const dc_image bad[] = {
        {8, 8, 8, NULL}, {0, 8, 8, px}, {8, 0, 8, px}, {8, 8, 7, px}, {-8, 8, 8, px},
        {DC_IMAGE_MAX_WIDTH + 1, 1, DC_IMAGE_MAX_WIDTH + 1, px}, {1, DC_IMAGE_MAX_HEIGHT + 1, 1, px},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_int_equal(dc_image_valid(&bad[i]), 0);
}

static void test_stride_addressing(void **state)
{
    (void)state;
    uint8_t px[5 * 3];
    for (int i = 0; i < 15; i++)
        px[i] = (uint8_t)i;
    dc_image img;
    assert_int_equal(dc_image_init(&img, 4, 3, 5, px), 0); /* one padding byte per row */
    assert_int_equal(dc_image_at(&img, 0, 0), 0);
    assert_int_equal(dc_image_at(&img, 3, 0), 3);
    assert_int_equal(dc_image_at(&img, 0, 1), 5);
    assert_int_equal(dc_image_at(&img, 3, 2), 13);
    assert_ptr_equal(dc_image_row(&img, 2), px + 10);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_init_rejects_bad_views),
    cmocka_unit_test(test_valid_checks_hand_made_views),
    cmocka_unit_test(test_stride_addressing))
