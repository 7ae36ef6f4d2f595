/* gpio_gpiod.c against a fake chip behind the libgpiod 1.6 calls. */
#include "tests/c/test_util.h"

#include "firmware/hal/linux/gpio_gpiod.h"
#include "tests/c/linux/fake_gpiod.h"

static const char *const names[FAKE_GPIOD_LINES] = {"ID_SDA", "ID_SCL", "GPIO17", "GPIO27", "GPIO22", NULL, "", NULL};

static dc_gpiod_config board(void)
{
    dc_gpiod_config c = {"pinctrl-rp1", "GPIO17", "GPIO27", "GPIO22", 1, 2000};
    return c;
}

/* g open on a fake chip that has just been reset to the board's lines. */
static void open_board(dc_gpiod *g)
{
    fake_gpiod_reset("pinctrl-rp1", names);
    char err[300];
    dc_gpiod_config c = board();
    assert_int_equal(dc_gpiod_open(g, &c, err, sizeof err), 0);
}

static void test_lines_found_by_name_and_requested(void **state)
{
    (void)state;
    dc_gpiod g;
    open_board(&g);
    assert_int_equal(fake_chip.lines[2].use, FAKE_EDGES);
    assert_int_equal(fake_chip.lines[3].use, FAKE_OUTPUT);
    assert_int_equal(fake_chip.lines[4].use, FAKE_INPUT);
    assert_int_equal(fake_chip.lines[3].value, 0); /* strobe starts dark */
    dc_gpiod_set_strobe(&g, 1);
    assert_int_equal(fake_chip.lines[3].value, 1);
    dc_gpiod_set_strobe(&g, 0);
    assert_int_equal(fake_chip.lines[3].value, 0);
    dc_gpiod_close(&g);
    assert_int_equal(fake_chip.open, 0);
    assert_int_equal(fake_chip.lines[2].use, FAKE_FREE);
    assert_int_equal(fake_chip.lines[4].use, FAKE_FREE);
}

static void test_offset_instead_of_name(void **state)
{
    (void)state;
    fake_gpiod_reset("gpiochip0", names);
    dc_gpiod g;
    char err[300];
    dc_gpiod_config c = {"gpiochip0", "5", NULL, "", 0, 0};
    assert_int_equal(dc_gpiod_open(&g, &c, err, sizeof err), 0);
    assert_int_equal(fake_chip.lines[5].use, FAKE_EDGES);
    dc_gpiod_close(&g);
}

static void test_debounce_counts_rising_edges_once(void **state)
{
    (void)state;
    dc_gpiod g;
    open_board(&g);
    dc_gpio hal = dc_gpiod_hal(&g);
    assert_int_equal(hal.trigger_edges(hal.ctx), 0);
    const uint64_t ms = 1000000u;
    fake_gpiod_push_event(2, 100 * ms, 1);
    fake_gpiod_push_event(2, 100 * ms + 300000, 0); /* contact bounce within 2 ms */
    fake_gpiod_push_event(2, 101 * ms, 1);
    fake_gpiod_push_event(2, 101 * ms + 999999, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 1);
    fake_gpiod_push_event(2, 102 * ms + 1, 1); /* 2 ms after the first: a new edge */
    fake_gpiod_push_event(2, 110 * ms, 0);
    fake_gpiod_push_event(2, 150 * ms, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 3);
    assert_int_equal(hal.trigger_edges(hal.ctx), 3); /* polling again adds nothing */
    assert_int_equal(g.bounces, 2);
    dc_gpiod_close(&g);
}

static void test_write_protect_active_low_and_unreadable(void **state)
{
    (void)state;
    dc_gpiod g;
    open_board(&g);
    dc_gpio hal = dc_gpiod_hal(&g);
    fake_chip.lines[4].value = 1; /* switch open, pull-up high: not protected */
    assert_int_equal(hal.write_protected(hal.ctx), 0);
    fake_chip.lines[4].value = 0; /* switch closed to ground: protected */
    assert_int_equal(hal.write_protected(hal.ctx), 1);
    fake_chip.lines[4].value = 1;
    fake_chip.lines[4].value_fails = 1; /* a line that cannot be read protects the store */
    assert_int_equal(hal.write_protected(hal.ctx), 1);
    dc_gpiod_close(&g);
}

static void test_missing_chip_line_and_busy_line_are_named(void **state)
{
    (void)state;
    fake_gpiod_reset("pinctrl-rp1", names);
    dc_gpiod g;
    char err[300];
    dc_gpiod_config c = board();
    c.chip = "pinctrl-bcm2711";
    assert_int_equal(dc_gpiod_open(&g, &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "GPIO chip 'pinctrl-bcm2711' not found"));
    assert_non_null(strstr(err, "gpiodetect"));

    c = board();
    c.strobe = "GPIO99";
    assert_int_equal(dc_gpiod_open(&g, &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "strobe line 'GPIO99' not found on chip pinctrl-rp1"));
    assert_int_equal(fake_chip.open, 0);             /* nothing left open */
    assert_int_equal(fake_chip.lines[2].use, FAKE_FREE); /* the trigger taken before was given back */

    fake_chip.lines[4].busy = 1;
    c = board();
    assert_int_equal(dc_gpiod_open(&g, &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "write-protect line 'GPIO22' cannot be requested"));
    assert_int_equal(fake_chip.open, 0);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_lines_found_by_name_and_requested),
    cmocka_unit_test(test_offset_instead_of_name),
    cmocka_unit_test(test_debounce_counts_rising_edges_once),
    cmocka_unit_test(test_write_protect_active_low_and_unreadable),
    cmocka_unit_test(test_missing_chip_line_and_busy_line_are_named))
