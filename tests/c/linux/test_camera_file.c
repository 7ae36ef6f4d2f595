/* The PGM parser and the file camera with good and bad files. */
#define _DEFAULT_SOURCE /* P_tmpdir */
#include "tests/c/test_util.h"

#include <unistd.h>

#include "firmware/hal/linux/linux.h"
#include "tests/c/test_tmpdir.h"

static const char *parse_why(const char *text, size_t len)
{
    int32_t w = 0, h = 0;
    size_t off = 0;
    const char *why = NULL;
    int r = dc_linux_pgm_parse((const uint8_t *)text, len, &w, &h, &off, &why);
    return r == 0 ? NULL : why;
}

static void test_pgm_headers(void **state)
{
    (void)state;
    int32_t w, h;
    size_t off;
    const char *why;
    const char ok[] = "P5\n# made by a test\n640 480\n255\n";
    assert_int_equal(dc_linux_pgm_parse((const uint8_t *)ok, sizeof ok - 1, &w, &h, &off, &why), 0);
    assert_int_equal(w, 640);
    assert_int_equal(h, 480);
    assert_int_equal(off, sizeof ok - 1);
    assert_non_null(strstr(parse_why("P2\n4 4\n255\n", 11), "ASCII"));
    assert_non_null(strstr(parse_why("P6\n4 4\n255\n", 11), "no P5"));
    assert_non_null(strstr(parse_why("P", 1), "no P5"));
    assert_non_null(strstr(parse_why("P5\n4\n", 5), "width and height"));
    assert_non_null(strstr(parse_why("P5\n0 4\n255\n", 11), "1..8192"));
    assert_non_null(strstr(parse_why("P5\n9000 4\n255\n", 14), "1..8192"));
    assert_non_null(strstr(parse_why("P5\n4 4\n65535\n", 13), "not 8-bit"));
    assert_non_null(strstr(parse_why("P5\n4 4\n", 7), "maximum grey value missing"));
    assert_non_null(strstr(parse_why("P5\n4 4\n255", 10), "whitespace"));
    assert_non_null(strstr(parse_why("P5\n4 4 99999999999\n", 19), "maximum"));
}

static void write_file(const char *dir, const char *name, const void *data, size_t len)
{
    char path[600];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, len, f), len);
    fclose(f);
}

static void test_file_camera_replays_and_rejects(void **state)
{
    const char *dir = *state;
    dc_linux_files_cam cam;
    char err[700];
    assert_int_equal(dc_linux_files_cam_open(&cam, dir, 10, dc_monotonic_clock(), err, sizeof err), -1);
    assert_non_null(strstr(err, "no .pgm images"));

    uint8_t img[12 + 4 * 3];
    memcpy(img, "P5\n4 3\n255\n", 11);
    for (int k = 0; k < 12; k++)
        img[11 + k] = (uint8_t)(10 * k);
    write_file(dir, "b.pgm", img, 23);
    img[11] = 200;
    write_file(dir, "a.pgm", img, 23);
    assert_int_equal(dc_linux_files_cam_open(&cam, dir, 10, dc_monotonic_clock(), err, sizeof err), 0);
    dc_camera hal = dc_linux_files_cam_hal(&cam);
    dc_camera_frame f;
    assert_int_equal(hal.capture(hal.ctx, &f), 0); /* name order: a first */
    assert_int_equal(f.image.width, 4);
    assert_int_equal(f.image.height, 3);
    assert_int_equal(f.image.data[0], 200);
    assert_int_equal(f.image.data[11], 110);
    assert_int_equal(hal.capture(hal.ctx, &f), 0);
    assert_int_equal(f.image.data[0], 0);
    write_file(dir, "a.pgm", img, 20); /* truncated while running: a failed frame, not a crash */
    assert_int_equal(hal.capture(hal.ctx, &f), -1);
    assert_string_equal(hal.last_error(hal.ctx), "image a.pgm: pixel data shorter than width x height");
    write_file(dir, "b.pgm", "P5\n5 3\n255\n123456789012345", 26); /* another size */
    assert_int_equal(hal.capture(hal.ctx, &f), -1);
    assert_string_equal(hal.last_error(hal.ctx), "image b.pgm: size differs from the first image");
    dc_linux_files_cam_close(&cam);

    write_file(dir, "a.pgm", img, 20);
    assert_int_equal(dc_linux_files_cam_open(&cam, dir, 10, dc_monotonic_clock(), err, sizeof err), -1);
    assert_non_null(strstr(err, "a.pgm: pixel data shorter"));
    write_file(dir, "a.pgm", "P5\n4 3\n1023\n", 12);
    assert_int_equal(dc_linux_files_cam_open(&cam, dir, 10, dc_monotonic_clock(), err, sizeof err), -1);
    assert_non_null(strstr(err, "a.pgm: not 8-bit"));
    assert_int_equal(dc_linux_files_cam_open(&cam, "/nonexistent/frames", 10, dc_monotonic_clock(), err, sizeof err),
                     -1);
    assert_non_null(strstr(err, "/nonexistent/frames"));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_pgm_headers),
    DC_TEST_WITH_TMPDIR(test_file_camera_replays_and_rejects))
