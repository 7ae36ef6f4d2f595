/* The camera programs' option reader (firmware/programs/cli_args.c). */
#include "tests/c/test_util.h"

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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_options_come_in_name_value_pairs),
        cmocka_unit_test(test_help_and_a_missing_value),
        cmocka_unit_test(test_whole_numbers_in_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
