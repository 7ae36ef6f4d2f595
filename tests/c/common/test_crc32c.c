/* CRC-32C against published check values (RFC 3720 B.4 and the common
 * "123456789" check), not against this code's own output. */
#include "tests/c/test_util.h"

#include "common/crc32c.h"

static void test_check_value(void **state)
{
    (void)state;
    assert_int_equal(dc_crc32c("123456789", 9), 0xE3069283u);
    assert_int_equal(dc_crc32c("", 0), 0x00000000u);
}

static void test_rfc3720_vectors(void **state)
{
    (void)state;
    uint8_t buf[32];
    memset(buf, 0x00, sizeof buf);
    assert_int_equal(dc_crc32c(buf, sizeof buf), 0x8A9136AAu);
    memset(buf, 0xFF, sizeof buf);
    assert_int_equal(dc_crc32c(buf, sizeof buf), 0x62A8AB43u);
    for (int i = 0; i < 32; i++)
        buf[i] = (uint8_t)i;
    assert_int_equal(dc_crc32c(buf, sizeof buf), 0x46DD794Eu);
    for (int i = 0; i < 32; i++)
        buf[i] = (uint8_t)(31 - i);
    assert_int_equal(dc_crc32c(buf, sizeof buf), 0x113FDB5Cu);
}

static void test_incremental_equals_one_shot(void **state)
{
    (void)state;
    const char *text = "The quick brown fox jumps over the lazy dog";
    size_t n = strlen(text);
    for (size_t cut = 0; cut <= n; cut++) {
        uint32_t crc = dc_crc32c_update(DC_CRC32C_INIT, text, cut);
        crc = dc_crc32c_final(dc_crc32c_update(crc, text + cut, n - cut));
        assert_int_equal(crc, dc_crc32c(text, n));
    }
}

static void test_every_single_bit_flip_changes_it(void **state)
{
    (void)state;
    uint8_t buf[64];
    for (int i = 0; i < 64; i++)
        buf[i] = (uint8_t)(i * 37 + 11);
    uint32_t good = dc_crc32c(buf, sizeof buf);
    for (int bit = 0; bit < 64 * 8; bit++) {
        buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        assert_int_not_equal(dc_crc32c(buf, sizeof buf), good);
        buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    }
}

DC_TEST_MAIN(
    cmocka_unit_test(test_check_value),
    cmocka_unit_test(test_rfc3720_vectors),
    cmocka_unit_test(test_incremental_equals_one_shot),
    cmocka_unit_test(test_every_single_bit_flip_changes_it))
