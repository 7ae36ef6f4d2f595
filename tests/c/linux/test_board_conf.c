/* board.conf parser: the shipped boards load, bad input is named by line and key. */
#include "tests/c/test_util.h"

#include "firmware/hal/linux/board_conf.h"

static int parse(dc_board_conf *c, const char *text, char *err, size_t cap)
{
    return dc_board_conf_parse(c, text, strlen(text), "b.conf", err, cap);
}

static void test_values_and_comments(void **state)
{
    (void)state;
    dc_board_conf c;
    char err[300];
    const char *text = "# a board\n"
                       "name = rpi5-imx708   # reported as the board\r\n"
                       "\n"
                       "  width=2304\n"
                       "height = 1296\n"
                       "fps = 56.03\n"
                       "gain = 2.5\n"
                       "exposure_us = 8000\n"
                       "baud = 250000\n"
                       "gpio_chip = pinctrl-rp1\n"
                       "trigger_line = GPIO17\n"
                       "write_protect_active_low = 1\n"
                       "write_protect_bias = pull-up\n"
                       "pixel_um = 1.4\n"
                       "serial = CAM-7\n";
    assert_int_equal(parse(&c, text, err, sizeof err), 0);
    assert_string_equal(c.name, "rpi5-imx708");
    assert_int_equal(c.width, 2304);
    assert_int_equal(c.height, 1296);
    assert_int_equal(c.fps_milli, 56030);
    assert_int_equal(c.gain_milli, 2500);
    assert_int_equal(c.exposure_us, 8000);
    assert_int_equal(c.baud, 250000);
    assert_int_equal(c.pixel_nm, 1400);
    assert_int_equal(c.write_protect_active_low, 1);
    assert_int_equal(c.write_protect_bias, DC_BOARD_BIAS_PULL_UP);
    assert_string_equal(c.trigger_line, "GPIO17");
    assert_string_equal(c.serial, "CAM-7");
    assert_string_equal(c.serial_device, "/dev/ttyGS0"); /* default kept */
    assert_int_equal(c.camera, DC_BOARD_CAMERA_LIBCAMERA);
}

static void expect_error(const char *text, const char *needle)
{
    dc_board_conf c;
    char err[300] = "";
    assert_int_equal(parse(&c, text, err, sizeof err), -1);
    if (strstr(err, needle) == NULL)
        fail_msg("error '%s' does not contain '%s'", err, needle);
}

static void test_bad_inputs_are_named(void **state)
{
    (void)state;
    expect_error("width = 640\nheigth = 480\n", "b.conf:2: unknown key 'heigth'");
    expect_error("width = 640\n\nheight = -480\n", "b.conf:3: key 'height'");
    expect_error("width = 64O\n", "b.conf:1: key 'width'");
    expect_error("width = 20000\n", "16..8192");
    expect_error("fps = 0\n", "key 'fps'");
    expect_error("fps = 30.0001\n", "key 'fps'");
    expect_error("gain = 2.\n", "key 'gain'");
    expect_error("baud = 99999999999\n", "key 'baud'");
    expect_error("baud = 115200.5\n", "key 'baud'");
    expect_error("camera = v4l2\n", "'libcamera' or 'files'");
    expect_error("camera = files\n", "needs an 'images' folder");
    expect_error("just some words\n", "b.conf:1: expected 'key = value'");
    expect_error("name = a-name-that-is-much-longer-than-32-chars\n", "at most 32 characters");
    expect_error("trigger_line = GPIO17\n", "'gpio_chip' is not set");
    expect_error("store =\n", "must not be empty");
    expect_error("write_protect_active_low = yes\n", "0 or 1");
    expect_error("write_protect_bias = pullup\n", "b.conf:1: key 'write_protect_bias': must be as-is, pull-up");
    static const char nul[] = "width = 640\nheight\0 = 480\n";
    dc_board_conf c;
    char err[300];
    assert_int_equal(dc_board_conf_parse(&c, nul, sizeof nul - 1, "b.conf", err, sizeof err), -1);
    assert_non_null(strstr(err, "b.conf:2: NUL byte"));
    char longline[700];
    memset(longline, 'x', sizeof longline - 1);
    longline[sizeof longline - 1] = '\0';
    expect_error(longline, "line longer than");
}

static void test_shipped_boards_load(void **state)
{
    (void)state;
    const char *boards[2] = {"boards/rpi5-imx708/board.conf", "boards/rpi4-imx477/board.conf"};
    const int32_t widths[2] = {2304, 2028};
    for (int k = 0; k < 2; k++) {
        dc_board_conf c;
        char err[300];
        if (dc_board_conf_load(&c, boards[k], err, sizeof err) != 0)
            fail_msg("%s", err);
        assert_int_equal(c.width, widths[k]);
        assert_int_equal(c.camera, DC_BOARD_CAMERA_LIBCAMERA);
        assert_true(c.gpio_chip[0] != '\0' && c.trigger_line[0] != '\0' && c.write_protect_line[0] != '\0');
        assert_int_equal(c.write_protect_bias, DC_BOARD_BIAS_PULL_UP); /* the switch pulls to ground */
    }
    dc_board_conf c;
    char err[300];
    assert_int_equal(dc_board_conf_load(&c, "boards/no-such-board/board.conf", err, sizeof err), -1);
    assert_non_null(strstr(err, "cannot open board file boards/no-such-board/board.conf"));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_values_and_comments),
    cmocka_unit_test(test_bad_inputs_are_named),
    cmocka_unit_test(test_shipped_boards_load))
