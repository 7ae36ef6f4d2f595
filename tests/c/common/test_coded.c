/* Coded v1 boards: the window properties for every coded size the parser
 * accepts, golden bits, the look-up table, and the master recomputed from
 * its definition. */
#include "tests/c/test_util.h"

#include "common/coded.h"
#include "common/target.h"

static int distance(uint16_t a, uint16_t b)
{
    int n = 0;
    for (uint32_t v = (uint32_t)(a ^ b); v; v &= v - 1)
        n++;
    return n;
}

/* owner[w] = 1 + the window whose rotated word w is, 0 for none. */
static uint16_t owner[65536];

/* Checks one board: all window words under all rotations at pairwise
 * distance >= 2 (across windows), and every window at distance >= 2 from
 * its own three other rotations. Fails naming the size and the windows. */
static void check_board(int32_t cols, int32_t rows)
{
    memset(owner, 0, sizeof owner);
    int32_t wc = cols - 3;
    for (int32_t r = 0; r + 3 < rows; r++)
        for (int32_t c = 0; c + 3 < cols; c++) {
            uint16_t w = dc_coded_window(cols, rows, r, c);
            uint16_t id = (uint16_t)(1 + r * wc + c);
            uint16_t x = w;
            for (int k = 1; k < 4; k++) {
                x = dc_coded_rotate(x);
                if (distance(w, x) < 2)
                    fail_msg("%dx%d: window (%d, %d) is within 1 of its own rotation %d", cols, rows, r, c, k);
            }
            x = w;
            for (int k = 0; k < 4; k++) {
                for (int b = -1; b < 16; b++) {
                    uint16_t y = b < 0 ? x : (uint16_t)(x ^ (1u << b));
                    if (owner[y] != 0 && owner[y] != id)
                        fail_msg("%dx%d: window (%d, %d) rotated %d is within 1 of window %d", cols, rows, r, c, k,
                                 owner[y] - 1);
                }
                owner[x] = id;
                x = dc_coded_rotate(x);
            }
        }
}

static void test_every_accepted_size_has_the_properties(void **state)
{
    (void)state;
    int checked = 0;
    for (int32_t cols = 2; cols <= DC_TARGET_MAX_SIDE; cols++)
        for (int32_t rows = 2; rows <= DC_TARGET_MAX_SIDE; rows++) {
            char spec[48];
            snprintf(spec, sizeof spec, "dots:%dx%d:20:d9:coded", cols, rows);
            dc_target t;
            int accepted = dc_target_parse(spec, strlen(spec), &t, NULL, 0) == 0;
            assert_int_equal(accepted, dc_coded_size_ok(cols, rows));
            if (!accepted)
                continue;
            check_board(cols, rows);
            checked++;
        }
    /* 4..30 x 4..20 and the transposes, the square ones counted once */
    assert_int_equal(checked, 27 * 17 * 2 - 17 * 17);
}

static void test_rotation_is_a_quarter_turn(void **state)
{
    (void)state;
    /* bit (0, 0) (top-left) goes to (0, 3) (top-right) under a clockwise turn */
    assert_int_equal(dc_coded_rotate(0x0001), 0x0008);
    assert_int_equal(dc_coded_rotate(0x0008), 0x8000);
    assert_int_equal(dc_coded_rotate(0x8000), 0x1000);
    assert_int_equal(dc_coded_rotate(0x1000), 0x0001);
    for (uint32_t w = 0; w < 65536; w += 97) {
        uint16_t x = (uint16_t)w;
        for (int k = 0; k < 4; k++)
            x = dc_coded_rotate(x);
        assert_int_equal(x, w);
    }
}

static void check_golden(int32_t cols, int32_t rows, const char *const *expect)
{
    for (int32_t r = 0; r < rows; r++)
        for (int32_t c = 0; c < cols; c++)
            if (dc_coded_bit(cols, rows, r, c) != expect[r][c] - '0')
                fail_msg("%dx%d: dot (%d, %d) differs from coded v1", cols, rows, r, c);
}

static void test_golden_bits(void **state)
{
    (void)state;
    static const char *const wide[6] = {"10111000", "11101000", "00110100", "00110010", "11111000", "10011001"};
    static const char *const tall[7] = {"11001", "01001", "11111", "10111", "11001", "00100", "00010"};
    check_golden(8, 6, wide);
    check_golden(5, 7, tall);
    /* outside the board and for sizes without a coded board: small */
    assert_int_equal(dc_coded_bit(8, 6, 6, 0), 0);
    assert_int_equal(dc_coded_bit(8, 6, 0, -1), 0);
    assert_int_equal(dc_coded_bit(31, 6, 0, 0), 0);
    assert_int_equal(dc_coded_bit(3, 6, 0, 0), 0);
}

static void test_table_finds_every_window_and_rotation(void **state)
{
    (void)state;
    static dc_coded_table table;
    assert_int_equal(dc_coded_table_build(&table, 3, 10), -1);
    assert_int_equal(dc_coded_table_build(&table, 21, 21), -1);
    assert_int_equal(dc_coded_table_build(&table, 12, 9), 0);
    assert_int_equal(table.count, 4u * 9u * 6u);
    for (int32_t r = 0; r + 3 < 9; r++)
        for (int32_t c = 0; c + 3 < 12; c++) {
            uint16_t w = dc_coded_window(12, 9, r, c);
            for (int32_t k = 0; k < 4; k++) {
                int32_t fr = -1, fc = -1, fk = -1;
                assert_int_equal(dc_coded_table_find(&table, w, &fr, &fc, &fk), 1);
                assert_int_equal(fr, r);
                assert_int_equal(fc, c);
                assert_int_equal(fk, k);
                /* one flipped bit reads as no window at all */
                for (int b = 0; b < 16; b++)
                    assert_int_equal(dc_coded_table_find(&table, (uint16_t)(w ^ (1u << b)), &fr, &fc, &fk), 0);
                w = dc_coded_rotate(w);
            }
        }
}

static void test_master_follows_its_definition(void **state)
{
    (void)state;
    static uint16_t work[65536];
    static uint8_t bits[DC_CODED_MASTER_ROWS * DC_CODED_MASTER_COLS];
    assert_int_equal(dc_coded_generate(bits, work, sizeof work - 2), -1);
    int32_t steps = dc_coded_generate(bits, work, sizeof work);
    assert_int_equal(steps, 2182); /* PROTOCOL.md section 7 */
    for (int32_t y = 0; y < DC_CODED_MASTER_ROWS; y++)
        for (int32_t x = 0; x < DC_CODED_MASTER_COLS; x++)
            if (bits[y * DC_CODED_MASTER_COLS + x] != dc_coded_bit(DC_CODED_MASTER_COLS, DC_CODED_MASTER_ROWS, y, x))
                fail_msg("master (%d, %d) differs from the generator's", y, x);
}

static void test_dot_diameters(void **state)
{
    (void)state;
    dc_target t;
    const char *spec = "dots:8x6:20:d9.001:coded";
    assert_int_equal(dc_target_parse(spec, strlen(spec), &t, NULL, 0), 0);
    assert_int_equal(dc_target_dot_diameter_um(&t, 0, 0), 13502); /* big: 1.5 x 9001 rounded */
    assert_int_equal(dc_target_dot_diameter_um(&t, 0, 1), 9001);  /* small */
    assert_true(dc_target_dot_is_big(&t, 0, 0) && !dc_target_dot_is_big(&t, 0, 1));
    spec = "dots:8x6:20:d9";
    assert_int_equal(dc_target_parse(spec, strlen(spec), &t, NULL, 0), 0);
    assert_int_equal(dc_target_dot_diameter_um(&t, 0, 0), 9000);
    assert_false(dc_target_dot_is_big(&t, 0, 0));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_every_accepted_size_has_the_properties),
    cmocka_unit_test(test_rotation_is_a_quarter_turn),
    cmocka_unit_test(test_golden_bits),
    cmocka_unit_test(test_table_finds_every_window_and_rotation),
    cmocka_unit_test(test_master_follows_its_definition),
    cmocka_unit_test(test_dot_diameters))
