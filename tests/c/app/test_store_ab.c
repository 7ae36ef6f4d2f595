/* The A/B store: newest valid slot wins, corruption falls back, and a
 * power cut after any step of a save leaves the old or the new record. Each
 * test's store lives in its own scratch folder (tests/c/test_tmpdir.h). */
#define _DEFAULT_SOURCE /* P_tmpdir */
#include "tests/c/test_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "firmware/hal/store_ab.h"
#include "tests/c/test_tmpdir.h"

/* A record that differs in every byte from one with another tag. */
static void make_record(uint8_t *rec, size_t n, uint8_t tag)
{
    for (size_t k = 0; k < n; k++)
        rec[k] = (uint8_t)(tag * 31u + k * 7u + 1u);
}

static void test_empty_store(void **state)
{
    const char *dir = *state;
    dc_store_ab s;
    assert_int_equal(dc_store_ab_open(&s, dir), 0);
    uint8_t buf[64];
    size_t len = 0;
    uint8_t slot = 9;
    assert_int_equal(dc_store_ab_load(&s, buf, sizeof buf, &len, &slot), DC_STORE_EMPTY);
}

static void test_alternating_slots(void **state)
{
    const char *dir = *state;
    dc_store_ab s;
    assert_int_equal(dc_store_ab_open(&s, dir), 0);
    uint8_t rec[300], got[300];
    uint8_t prev_slot = 2;
    for (uint8_t k = 1; k <= 5; k++) {
        make_record(rec, sizeof rec - k, k);
        uint8_t slot = 9;
        assert_int_equal(dc_store_ab_save(&s, rec, sizeof rec - k, &slot), DC_STORE_OK);
        assert_int_not_equal(slot, prev_slot); /* never over the newest */
        prev_slot = slot;
        size_t len = 0;
        uint8_t lslot = 9;
        assert_int_equal(dc_store_ab_load(&s, got, sizeof got, &len, &lslot), DC_STORE_OK);
        assert_int_equal(len, sizeof rec - k);
        assert_memory_equal(got, rec, len);
        assert_int_equal(lslot, slot);
        assert_int_equal(dc_store_ab_generation(&s, slot), k);
    }
    /* A buffer too small is refused, not overrun. */
    size_t len = 0;
    uint8_t lslot = 0;
    assert_int_equal(dc_store_ab_load(&s, got, 10, &len, &lslot), DC_STORE_E_SPACE);
}

static void test_corrupt_newest_falls_back(void **state)
{
    const char *dir = *state;
    dc_store_ab s;
    assert_int_equal(dc_store_ab_open(&s, dir), 0);
    uint8_t a[100], b[120], got[200];
    make_record(a, sizeof a, 1);
    make_record(b, sizeof b, 2);
    uint8_t slot_a, slot_b;
    assert_int_equal(dc_store_ab_save(&s, a, sizeof a, &slot_a), DC_STORE_OK);
    assert_int_equal(dc_store_ab_save(&s, b, sizeof b, &slot_b), DC_STORE_OK);
    /* Flip one byte of the newest slot's record. */
    char path[600];
    snprintf(path, sizeof path, "%s/slot_%c.bin", dir, slot_b ? 'b' : 'a');
    int fd = open(path, O_RDWR);
    assert_true(fd >= 0);
    uint8_t byte;
    assert_int_equal(pread(fd, &byte, 1, 40), 1);
    byte ^= 0x10;
    assert_int_equal(pwrite(fd, &byte, 1, 40), 1);
    close(fd);
    size_t len = 0;
    uint8_t lslot = 9;
    assert_int_equal(dc_store_ab_load(&s, got, sizeof got, &len, &lslot), DC_STORE_OK);
    assert_int_equal(len, sizeof a);
    assert_memory_equal(got, a, sizeof a);
    assert_int_equal(lslot, slot_a);
    /* Truncating the older one too leaves nothing valid. */
    snprintf(path, sizeof path, "%s/slot_%c.bin", dir, slot_a ? 'b' : 'a');
    assert_int_equal(truncate(path, 50), 0);
    assert_int_equal(dc_store_ab_load(&s, got, sizeof got, &len, &lslot), DC_STORE_EMPTY);
    /* The next save goes to an invalid slot and is found again. */
    uint8_t slot_c;
    assert_int_equal(dc_store_ab_save(&s, b, sizeof b, &slot_c), DC_STORE_OK);
    assert_int_equal(dc_store_ab_load(&s, got, sizeof got, &len, &lslot), DC_STORE_OK);
    assert_memory_equal(got, b, sizeof b);
}

static void test_power_cut_every_step(void **state)
{
    uint8_t old_rec[2000], new_rec[1500], got[4000];
    make_record(old_rec, sizeof old_rec, 3);
    make_record(new_rec, sizeof new_rec, 4);
    for (uint32_t step = 1; step <= DC_STORE_AB_STEPS_PER_SAVE; step++) {
        for (int prior = 1; prior <= 2; prior++) { /* one or both slots in use before the cut */
            char dir[DC_TEST_PATH_MAX];
            snprintf(dir, sizeof dir, "%s/cut%u-prior%d", (const char *)*state, (unsigned)step, prior);
            assert_int_equal(mkdir(dir, 0700), 0);
            dc_store_ab s;
            assert_int_equal(dc_store_ab_open(&s, dir), 0);
            uint8_t slot;
            for (int k = 0; k < prior; k++)
                assert_int_equal(dc_store_ab_save(&s, old_rec, sizeof old_rec, &slot), DC_STORE_OK);
            dc_store_ab_cut_power_after(&s, s.steps + step);
            assert_int_equal(dc_store_ab_save(&s, new_rec, sizeof new_rec, &slot), DC_STORE_E_POWER_CUT);
            /* Dead until "rebooted". */
            size_t len = 0;
            assert_int_equal(dc_store_ab_load(&s, got, sizeof got, &len, &slot), DC_STORE_E_POWER_CUT);

            dc_store_ab boot;
            assert_int_equal(dc_store_ab_open(&boot, dir), 0);
            assert_int_equal(dc_store_ab_load(&boot, got, sizeof got, &len, &slot), DC_STORE_OK);
            if (step < DC_STORE_STEP_RENAME) {
                assert_int_equal(len, sizeof old_rec);
                assert_memory_equal(got, old_rec, len);
            } else {
                assert_int_equal(len, sizeof new_rec);
                assert_memory_equal(got, new_rec, len);
            }
            /* A save after the reboot works and wins. */
            assert_int_equal(dc_store_ab_save(&boot, new_rec, 1000, &slot), DC_STORE_OK);
            assert_int_equal(dc_store_ab_load(&boot, got, sizeof got, &len, &slot), DC_STORE_OK);
            assert_int_equal(len, 1000);
        }
    }
}

static void test_bad_arguments(void **state)
{
    const char *dir = *state;
    dc_store_ab s;
    assert_int_equal(dc_store_ab_open(&s, ""), -1);
    assert_int_equal(dc_store_ab_open(&s, "/dev/null"), -1); /* not a directory */
    assert_int_equal(dc_store_ab_open(&s, dir), 0);
    uint8_t slot;
    assert_int_equal(dc_store_ab_save(&s, (const uint8_t *)"x", 0, &slot), DC_STORE_E_ARG);
    assert_int_equal(dc_store_ab_save(&s, NULL, 4, &slot), DC_STORE_E_ARG);
}

DC_TEST_MAIN(
    DC_TEST_WITH_TMPDIR(test_empty_store),
    DC_TEST_WITH_TMPDIR(test_alternating_slots),
    DC_TEST_WITH_TMPDIR(test_corrupt_newest_falls_back),
    DC_TEST_WITH_TMPDIR(test_power_cut_every_step),
    DC_TEST_WITH_TMPDIR(test_bad_arguments))
