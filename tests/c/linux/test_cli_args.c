/* The camera programs' option reader (firmware/programs/cli_args.c). */
#include "tests/c/linux/capture_stderr.h"

#include "firmware/programs/cli_args.h"

static int usage_calls;
static FILE *usage_stream;
static void count_usage(FILE *out)
{
    usage_calls++;
    usage_stream = out;
}

static void test_options_come_in_name_value_pairs(void **state)
{
    (void)state;
    char *argv[] = {"prog", "--store", "store-dir", "--link", "port-link", NULL};
    dc_cli_args c;
    dc_cli_args_init(&c, "prog", count_usage, 5, argv);
    const char *name = NULL, *value = NULL;
    assert_int_equal(dc_cli_next(&c, &name, &value), DC_CLI_OPTION);
    assert_string_equal(name, "--store");
    assert_string_equal(value, "store-dir");
    assert_int_equal(dc_cli_next(&c, &name, &value), DC_CLI_OPTION);
    assert_string_equal(name, "--link");
    assert_string_equal(value, "port-link");
    assert_int_equal(dc_cli_next(&c, &name, &value), DC_CLI_END);
}

static void test_help_and_a_missing_value(void **state)
{
    (void)state;
    char *help[] = {"prog", "--store", "x", "-h", NULL};
    dc_cli_args c;
    const char *name, *value;
    usage_calls = 0;
    dc_cli_args_init(&c, "prog", count_usage, 4, help);
    assert_int_equal(dc_cli_next(&c, &name, &value), DC_CLI_OPTION);
    assert_int_equal(dc_cli_next(&c, &name, &value), DC_CLI_HELP);
    assert_int_equal(usage_calls, 1);
    assert_ptr_equal(usage_stream, stdout);
    char *missing[] = {"prog", "--store", NULL};
    dc_cli_args_init(&c, "prog", count_usage, 2, missing);
    assert_int_equal(dc_cli_next(&c, &name, &value), DC_CLI_ERROR);
    assert_int_equal(usage_calls, 2);
    assert_ptr_equal(usage_stream, stderr);
    assert_int_equal(dc_cli_unknown(&c, "--bogus"), DC_CLI_ERROR);
    assert_int_equal(usage_calls, 3);
}

static void test_whole_numbers_in_range(void **state)
{
    (void)state;
    long v = -7;
    assert_int_equal(dc_cli_long("115200", 50, 20000000, &v), 0);
    assert_int_equal(v, 115200);
    assert_int_equal(dc_cli_long("50", 50, 100, &v), 0);
    assert_int_equal(v, 50);
    const char *bad[] = {"", "49", "101", "12x", "1.5", " ", "-"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        v = -7;
        assert_int_equal(dc_cli_long(bad[i], 50, 100, &v), -1);
        assert_int_equal(v, -7); /* untouched on error */
    }
}

static void test_decimal_numbers_in_range(void **state)
{
    (void)state;
    double v = -7;
    assert_int_equal(dc_cli_double("0.1", 0.1, 1000, &v), 0);
    assert_true(v == 0.1);
    assert_int_equal(dc_cli_double("1e3", 0.1, 1000, &v), 0);
    assert_true(v == 1000);
    const char *bad[] = {"", "0.09", "1000.5", "12x", "nan", " ", "-"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        v = -7;
        assert_int_equal(dc_cli_double(bad[i], 0.1, 1000, &v), -1);
        assert_true(v == -7); /* untouched on error */
    }
}

static const char *text_a, *text_b;
static long whole;
static double real;
static const dc_cli_option OPTIONS[] = {
    DC_CLI_TEXT("--a", &text_a),
    DC_CLI_TEXT("--b", &text_b),
    DC_CLI_WHOLE("--n", &whole, 1, 10, "--n wants 1..10, not '%s'"),
    DC_CLI_REAL("--x", &real, 0.5, 2, "--x '%s' is not in 0.5..2"),
};

/* Reads argv (NULL-terminated) against OPTIONS, with stderr captured into *err. */
static dc_cli_step read_options(char **argv, const char **err)
{
    int argc = 0;
    while (argv[argc] != NULL)
        argc++;
    text_a = text_b = NULL;
    whole = -1;
    real = -1;
    usage_calls = 0;
    dc_cli_args c;
    dc_cli_args_init(&c, "prog", count_usage, argc, argv);
    capture_stderr();
    dc_cli_step step = dc_cli_read(&c, OPTIONS, sizeof OPTIONS / sizeof OPTIONS[0]);
    *err = captured_stderr();
    return step;
}

static void test_a_table_of_options_is_read_into_place(void **state)
{
    (void)state;
    const char *err;
    char *all[] = {"prog", "--x", "1.25", "--b", "bee", "--n", "10", "--a", "ay", "--b", "last", NULL};
    assert_int_equal(read_options(all, &err), DC_CLI_END);
    assert_string_equal(text_a, "ay");
    assert_string_equal(text_b, "last"); /* a repeated option: the last one counts */
    assert_int_equal(whole, 10);
    assert_true(real == 1.25);
    assert_string_equal(err, "");
    char *none[] = {"prog", NULL};
    assert_int_equal(read_options(none, &err), DC_CLI_END);
    assert_null(text_a);
    assert_int_equal(whole, -1);
    char *help[] = {"prog", "--a", "ay", "--help", "--bogus", NULL};
    assert_int_equal(read_options(help, &err), DC_CLI_HELP);
    assert_int_equal(usage_calls, 1);
    assert_ptr_equal(usage_stream, stdout);
}

static void test_a_bad_option_stops_the_reading_with_its_message(void **state)
{
    (void)state;
    const char *err;
    char *unknown[] = {"prog", "--a", "ay", "--c", "sea", "--b", "bee", NULL};
    assert_int_equal(read_options(unknown, &err), DC_CLI_ERROR);
    assert_string_equal(err, "prog: unknown option '--c'\n");
    assert_int_equal(usage_calls, 1);
    assert_ptr_equal(usage_stream, stderr);
    assert_null(text_b); /* nothing after it was read */
    char *whole_out[] = {"prog", "--n", "11", NULL};
    assert_int_equal(read_options(whole_out, &err), DC_CLI_ERROR);
    assert_string_equal(err, "prog: --n wants 1..10, not '11'\n");
    assert_int_equal(usage_calls, 0);
    assert_int_equal(whole, -1);
    char *real_out[] = {"prog", "--x", "2.5x", NULL};
    assert_int_equal(read_options(real_out, &err), DC_CLI_ERROR);
    assert_string_equal(err, "prog: --x '2.5x' is not in 0.5..2\n");
    assert_int_equal(usage_calls, 0);
    char *missing[] = {"prog", "--a", NULL};
    assert_int_equal(read_options(missing, &err), DC_CLI_ERROR);
    assert_string_equal(err, "prog: --a needs a value\n");
    assert_int_equal(usage_calls, 1);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_options_come_in_name_value_pairs),
    cmocka_unit_test(test_help_and_a_missing_value),
    cmocka_unit_test(test_whole_numbers_in_range),
    cmocka_unit_test(test_decimal_numbers_in_range),
    cmocka_unit_test(test_a_table_of_options_is_read_into_place),
    cmocka_unit_test(test_a_bad_option_stops_the_reading_with_its_message))
