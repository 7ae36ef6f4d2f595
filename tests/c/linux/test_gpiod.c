/* The libgpiod back-end's behaviour, one list for both library generations:
 * firmware.mk builds this file twice, as test_gpiod_v1 (gpio_gpiod_v1.c over
 * fake_gpiod_v1.c, the 1.6 API) and test_gpiod_v2 (gpio_gpiod_v2.c over
 * fake_gpiod_v2.c, the 2.x API), both over the chips of fake_gpiod.h. */
#include "tests/c/test_util.h"

#include <errno.h>

#include "firmware/hal/linux/gpio_gpiod.h"
#include "tests/c/linux/fake_gpiod.h"

static const char *const rp1_names[FAKE_GPIOD_LINES] = {"ID_SDA", "ID_SCL", "GPIO17", "GPIO27",
                                                        "GPIO22", NULL,     "",       NULL};
static const char *const other_names[FAKE_GPIOD_LINES] = {"GPIO17", "GPIO27", "GPIO22"};
static const uint64_t ms = 1000000u;

static fake_gpiod_chip *rp1;

/* Two chips as on a Raspberry Pi 5 with a kernel before 6.6: the RP1 is
 * gpiochip4; gpiochip0 has lines of the same names. */
static void two_chips(void)
{
    fake_gpiod_reset();
    fake_gpiod_add_chip("gpiochip0", "gpio-brcmstb@107d508500", 3, other_names);
    rp1 = fake_gpiod_add_chip("gpiochip4", "pinctrl-rp1", FAKE_GPIOD_LINES, rp1_names);
}

static dc_gpiod_config board(void)
{
    dc_gpiod_config c = {"pinctrl-rp1", "GPIO17", "GPIO27", "GPIO22", 1, 2000, DC_GPIOD_BIAS_AS_IS, fake_gpiod_dir};
    return c;
}

static void open_ok(dc_gpiod *g, const dc_gpiod_config *c)
{
    char err[300] = "";
    int rc = dc_gpiod_open(g, c, err, sizeof err);
    if (rc != 0)
        fail_msg("dc_gpiod_open: %s", err);
}

/* g open on the two chips, just reset, with the board's lines. */
static dc_gpio open_board(dc_gpiod *g)
{
    two_chips();
    dc_gpiod_config c = board();
    open_ok(g, &c);
    return dc_gpiod_hal(g);
}

/* Closing gives back every line, chip handle and library object. */
static void close_and_check(dc_gpiod *g)
{
    dc_gpiod_close(g);
    for (int k = 0; k < FAKE_GPIOD_CHIPS; k++) {
        assert_int_equal(fake_chips[k].open, 0);
        for (int j = 0; j < FAKE_GPIOD_LINES; j++)
            assert_int_equal(fake_chips[k].lines[j].use, FAKE_FREE);
    }
    assert_int_equal(fake_gpiod_objects, 0);
}

static const char *open_fails(const dc_gpiod_config *c)
{
    static char err[300];
    dc_gpiod g;
    err[0] = '\0';
    assert_int_equal(dc_gpiod_open(&g, c, err, sizeof err), -1);
    assert_int_equal(fake_gpiod_objects, 0); /* nothing left open */
    for (int j = 0; j < FAKE_GPIOD_LINES; j++)
        assert_true(rp1->lines[j].use == FAKE_FREE);
    return err;
}

static void test_lines_found_by_name_and_requested(void **state)
{
    (void)state;
    dc_gpiod g;
    open_board(&g);
    assert_int_equal(rp1->lines[2].use, FAKE_EDGES);
    assert_true(rp1->lines[2].rising_only);
    assert_int_equal(rp1->lines[3].use, FAKE_OUTPUT);
    assert_int_equal(rp1->lines[4].use, FAKE_INPUT);
    assert_string_equal(rp1->lines[4].consumer, "dotcamd");
    assert_int_equal(fake_chips[0].lines[0].use, FAKE_FREE); /* the other chip's GPIO17 is not taken */
    assert_int_equal(rp1->lines[3].level, 0);                /* strobe starts dark */
    dc_gpiod_set_strobe(&g, 1);
    assert_int_equal(rp1->lines[3].level, 1);
    dc_gpiod_set_strobe(&g, 0);
    assert_int_equal(rp1->lines[3].level, 0);
    close_and_check(&g);
}

static void test_offset_instead_of_name(void **state)
{
    (void)state;
    two_chips();
    dc_gpiod g;
    dc_gpiod_config c = {"gpiochip4", "5", NULL, "", 0, 0, DC_GPIOD_BIAS_AS_IS, fake_gpiod_dir};
    open_ok(&g, &c);
    assert_int_equal(rp1->lines[5].use, FAKE_EDGES);
    close_and_check(&g);
    c.trigger = "8"; /* one past the last line */
    const char *err = open_fails(&c);
    assert_non_null(strstr(err, "trigger line '8' not found on chip gpiochip4"));
}

/* 1.6's gpiod_chip_open_lookup rules: a label, a name in /dev, a number (as
 * a number: 04 is 4), a path; a label first, so a chip labelled like
 * another's name wins. */
static void test_chip_by_label_name_number_or_path(void **state)
{
    (void)state;
    char path[128];
    two_chips(); /* makes fake_gpiod_dir */
    snprintf(path, sizeof path, "%s/gpiochip4", fake_gpiod_dir);
    const char *descr[5] = {"pinctrl-rp1", "gpiochip4", "4", "04", path};
    for (int k = 0; k < 5; k++) {
        two_chips();
        dc_gpiod g;
        dc_gpiod_config c = board();
        c.chip = descr[k];
        open_ok(&g, &c);
        assert_int_equal(rp1->open, 1);
        assert_int_equal(fake_chips[0].open, 0);
        assert_int_equal(rp1->lines[2].use, FAKE_EDGES);
        close_and_check(&g);
    }
    two_chips();
    fake_chips[0].label = "gpiochip4";
    dc_gpiod g;
    dc_gpiod_config c = {"gpiochip4", "GPIO17", NULL, NULL, 0, 0, DC_GPIOD_BIAS_AS_IS, fake_gpiod_dir};
    open_ok(&g, &c);
    assert_int_equal(fake_chips[0].open, 1);
    assert_int_equal(fake_chips[0].lines[0].use, FAKE_EDGES);
    close_and_check(&g);
}

static void test_missing_chip_line_and_busy_line_are_named(void **state)
{
    (void)state;
    two_chips();
    dc_gpiod_config c = board();
    c.chip = "pinctrl-bcm2711";
    const char *err = open_fails(&c);
    assert_non_null(strstr(err, "GPIO chip 'pinctrl-bcm2711' not found: No such file or directory"));
    assert_non_null(strstr(err, "gpiodetect"));
    c.chip = "7";
    assert_non_null(strstr(open_fails(&c), "GPIO chip '7' not found"));

    c = board();
    c.strobe = "GPIO99";
    err = open_fails(&c); /* and the trigger taken before is given back */
    assert_non_null(strstr(err, "strobe line 'GPIO99' not found on chip pinctrl-rp1"));
    assert_non_null(strstr(err, "gpioinfo pinctrl-rp1"));

    rp1->lines[4].busy = 1;
    c = board();
    err = open_fails(&c);
    assert_non_null(strstr(err, "write-protect line 'GPIO22' cannot be requested: Device or resource busy"));
    assert_non_null(strstr(err, "`gpioinfo` shows who uses it"));

    rp1->lines[4].busy = 0;
    c.write_protect = "GPIO17"; /* the trigger's line a second time */
    err = open_fails(&c);
    assert_non_null(strstr(err, "write-protect line 'GPIO17' cannot be requested"));
}

static void test_chip_that_cannot_be_opened_says_why(void **state)
{
    (void)state;
    two_chips();
    rp1->open_errno = EACCES;
    dc_gpiod_config c = board();
    c.chip = "gpiochip4";
    const char *err = open_fails(&c);
    assert_non_null(strstr(err, "GPIO chip 'gpiochip4' not found: Permission denied"));
    assert_non_null(strstr(err, "'gpio' group"));

    /* By its label: libgpiod 1.6 then says "No such file" (its last try, a
     * node called pinctrl-rp1); the 2.x back-end keeps the reason it met. */
    c.chip = "pinctrl-rp1";
    err = open_fails(&c);
    assert_non_null(strstr(err, "GPIO chip 'pinctrl-rp1' not found: "));
    assert_non_null(strstr(err, dc_gpiod_api == 2 ? "Permission denied" : "No such file or directory"));

    /* Another chip that cannot be opened: 1.6's scan of the labels gives up
     * on every chip then; the 2.x back-end passes over it. */
    rp1->open_errno = 0;
    fake_chips[0].open_errno = EACCES;
    dc_gpiod g;
    c = board();
    if (dc_gpiod_api == 2) {
        open_ok(&g, &c);
        assert_int_equal(rp1->lines[2].use, FAKE_EDGES);
        close_and_check(&g);
    } else {
        assert_non_null(strstr(open_fails(&c), "GPIO chip 'pinctrl-rp1' not found: No such file or directory"));
    }
}

static void test_debounce_counts_rising_edges_once(void **state)
{
    (void)state;
    dc_gpiod g;
    dc_gpio hal = open_board(&g);
    fake_gpiod_line *t = &rp1->lines[2];
    assert_int_equal(hal.trigger_edges(hal.ctx), 0);
    fake_gpiod_push_event(t, 100 * ms, 1);
    fake_gpiod_push_event(t, 100 * ms + 300000, 0); /* contact bounce within 2 ms */
    fake_gpiod_push_event(t, 101 * ms, 1);
    fake_gpiod_push_event(t, 101 * ms + 999999, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 1);
    fake_gpiod_push_event(t, 102 * ms + 1, 1); /* 2 ms after the first: a new edge */
    fake_gpiod_push_event(t, 110 * ms, 0);
    fake_gpiod_push_event(t, 150 * ms, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 3);
    assert_int_equal(hal.trigger_edges(hal.ctx), 3); /* polling again adds nothing */
    assert_int_equal(g.bounces, 2);
    close_and_check(&g);
}

/* The kernel's timestamps are compared whole: a bounce across a second
 * boundary is still a bounce, an edge 2 ms on still an edge. */
static void test_debounce_across_a_second_boundary(void **state)
{
    (void)state;
    dc_gpiod g;
    dc_gpio hal = open_board(&g);
    fake_gpiod_line *t = &rp1->lines[2];
    const uint64_t s = 1000 * ms;
    fake_gpiod_push_event(t, 7 * s - ms / 2, 1);
    fake_gpiod_push_event(t, 7 * s + ms, 1);         /* 1.5 ms later */
    fake_gpiod_push_event(t, 7 * s + 3 * ms / 2, 1); /* 2.0 ms after the first */
    fake_gpiod_push_event(t, 8 * s + ms / 2, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 3);
    assert_int_equal(g.bounces, 1);
    close_and_check(&g);
}

/* A burst longer than one poll takes (64 events) is counted over the next
 * polls, none lost; a poll does bounded work. */
static void test_burst_beyond_one_poll_is_counted_across_polls(void **state)
{
    (void)state;
    dc_gpiod g;
    dc_gpio hal = open_board(&g);
    fake_gpiod_line *t = &rp1->lines[2];
    for (int k = 0; k < 150; k++)
        fake_gpiod_push_event(t, (uint64_t)(k + 1) * 3 * ms, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 64);
    assert_int_equal(hal.trigger_edges(hal.ctx), 128);
    assert_int_equal(hal.trigger_edges(hal.ctx), 150);
    assert_int_equal(hal.trigger_edges(hal.ctx), 150);
    assert_int_equal(g.bounces, 0);
    close_and_check(&g);
}

static void test_unreadable_event_queue_keeps_the_count(void **state)
{
    (void)state;
    dc_gpiod g;
    dc_gpio hal = open_board(&g);
    fake_gpiod_line *t = &rp1->lines[2];
    fake_gpiod_push_event(t, 10 * ms, 1);
    assert_int_equal(hal.trigger_edges(hal.ctx), 1);
    fake_gpiod_push_event(t, 20 * ms, 1);
    t->events_fail = 1;
    assert_int_equal(hal.trigger_edges(hal.ctx), 1);
    t->events_fail = 0; /* the queue is read again: the edge waited there */
    assert_int_equal(hal.trigger_edges(hal.ctx), 2);
    close_and_check(&g);
}

/* libgpiod 2 asks the kernel to debounce the trigger (1.6's uAPI cannot:
 * there the software rule alone debounces). */
static void test_trigger_debounce_asked_of_the_kernel(void **state)
{
    (void)state;
    dc_gpiod g;
    open_board(&g);
    uint32_t want = dc_gpiod_api == 2 ? 2000 : 0;
    assert_int_equal(rp1->lines[2].debounce_us, want);
    assert_int_equal(g.kernel_debounce_us, want);
    assert_int_equal(rp1->lines[4].debounce_us, 0);
    close_and_check(&g);

    two_chips();
    dc_gpiod_config c = board();
    c.debounce_us = 0; /* no debounce asked for: none requested */
    open_ok(&g, &c);
    assert_int_equal(rp1->lines[2].debounce_us, 0);
    assert_int_equal(g.kernel_debounce_us, 0);
    close_and_check(&g);
}

/* A chip that refuses the debounce, or takes it and debounces nothing:
 * the trigger still opens and the software rule drops the bounces. */
static void test_chip_that_cannot_debounce_still_debounces(void **state)
{
    (void)state;
    const fake_gpiod_debounce kinds[2] = {FAKE_DEBOUNCE_REFUSED, FAKE_DEBOUNCE_IGNORED};
    for (int k = 0; k < 2; k++) {
        two_chips();
        rp1->debounce = kinds[k];
        dc_gpiod g;
        dc_gpiod_config c = board();
        open_ok(&g, &c);
        assert_int_equal(rp1->lines[2].use, FAKE_EDGES);
        assert_int_equal(rp1->lines[2].debounce_us, 0);
        assert_int_equal(g.kernel_debounce_us, 0);
        dc_gpio hal = dc_gpiod_hal(&g);
        fake_gpiod_push_event(&rp1->lines[2], 50 * ms, 1);
        fake_gpiod_push_event(&rp1->lines[2], 51 * ms, 1);
        assert_int_equal(hal.trigger_edges(hal.ctx), 1);
        assert_int_equal(g.bounces, 1);
        close_and_check(&g);
    }
}

static void test_write_protect_active_low_and_unreadable(void **state)
{
    (void)state;
    dc_gpiod g;
    dc_gpio hal = open_board(&g);
    fake_gpiod_line *wp = &rp1->lines[4];
    assert_true(wp->active_low);
    wp->level = 1; /* switch open, pull-up high: not protected */
    assert_int_equal(hal.write_protected(hal.ctx), 0);
    wp->level = 0; /* switch closed to ground: protected */
    assert_int_equal(hal.write_protected(hal.ctx), 1);
    wp->level = 1;
    wp->value_fails = 1; /* a line that cannot be read protects the store */
    assert_int_equal(hal.write_protected(hal.ctx), 1);
    close_and_check(&g);

    two_chips();
    dc_gpiod_config c = board();
    c.write_protect_active_low = 0;
    open_ok(&g, &c);
    hal = dc_gpiod_hal(&g);
    assert_false(rp1->lines[4].active_low);
    rp1->lines[4].level = 1;
    assert_int_equal(hal.write_protected(hal.ctx), 1);
    rp1->lines[4].level = 0;
    assert_int_equal(hal.write_protected(hal.ctx), 0);
    close_and_check(&g);
}

static void test_write_protect_bias_from_board_conf(void **state)
{
    (void)state;
    const dc_gpiod_bias asked[4] = {DC_GPIOD_BIAS_AS_IS, DC_GPIOD_BIAS_PULL_UP, DC_GPIOD_BIAS_PULL_DOWN,
                                    DC_GPIOD_BIAS_DISABLED};
    const fake_gpiod_bias got[4] = {FAKE_BIAS_AS_IS, FAKE_BIAS_PULL_UP, FAKE_BIAS_PULL_DOWN, FAKE_BIAS_DISABLED};
    for (int k = 0; k < 4; k++) {
        two_chips();
        dc_gpiod g;
        dc_gpiod_config c = board();
        c.write_protect_bias = asked[k];
        open_ok(&g, &c);
        assert_int_equal(rp1->lines[4].bias, got[k]);
        assert_int_equal(rp1->lines[2].bias, FAKE_BIAS_AS_IS); /* the trigger and strobe keep the board's */
        assert_int_equal(rp1->lines[3].bias, FAKE_BIAS_AS_IS);
        close_and_check(&g);
    }
}

/* A chip with no lines named: nothing requested, never protected, no edges. */
static void test_chip_without_lines(void **state)
{
    (void)state;
    two_chips();
    dc_gpiod g;
    dc_gpiod_config c = {"pinctrl-rp1", NULL, "", NULL, 0, 2000, DC_GPIOD_BIAS_PULL_UP, fake_gpiod_dir};
    open_ok(&g, &c);
    dc_gpio hal = dc_gpiod_hal(&g);
    assert_int_equal(hal.trigger_edges(hal.ctx), 0);
    assert_int_equal(hal.write_protected(hal.ctx), 0);
    dc_gpiod_set_strobe(&g, 1);
    for (int j = 0; j < FAKE_GPIOD_LINES; j++)
        assert_int_equal(rp1->lines[j].use, FAKE_FREE);
    close_and_check(&g);
    c.chip = "";
    assert_non_null(strstr(open_fails(&c), "no GPIO chip given"));
}

DC_TEST_MAIN(cmocka_unit_test(test_lines_found_by_name_and_requested), cmocka_unit_test(test_offset_instead_of_name),
             cmocka_unit_test(test_chip_by_label_name_number_or_path),
             cmocka_unit_test(test_missing_chip_line_and_busy_line_are_named),
             cmocka_unit_test(test_chip_that_cannot_be_opened_says_why),
             cmocka_unit_test(test_debounce_counts_rising_edges_once),
             cmocka_unit_test(test_debounce_across_a_second_boundary),
             cmocka_unit_test(test_burst_beyond_one_poll_is_counted_across_polls),
             cmocka_unit_test(test_unreadable_event_queue_keeps_the_count),
             cmocka_unit_test(test_trigger_debounce_asked_of_the_kernel),
             cmocka_unit_test(test_chip_that_cannot_debounce_still_debounces),
             cmocka_unit_test(test_write_protect_active_low_and_unreadable),
             cmocka_unit_test(test_write_protect_bias_from_board_conf), cmocka_unit_test(test_chip_without_lines))
