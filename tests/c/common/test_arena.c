/* The stack arena: alignment, exhaustion, mark/release and peak. */
#include "tests/c/test_util.h"

#include "common/arena.h"

static _Alignas(16) uint8_t backing[1024 + 16];

static void test_alignment_and_bounds(void **state)
{
    (void)state;
    dc_arena a;
    dc_arena_init(&a, backing + 3, 1000); /* deliberately misaligned buffer */
    assert_true(a.capacity <= 1000 && a.capacity >= 1000 - 15);
    uint8_t *prev = NULL;
    size_t total = 0;
    for (;;) {
        uint8_t *p = dc_arena_alloc(&a, 7);
        if (p == NULL)
            break;
        assert_int_equal((uintptr_t)p % 16, 0);
        assert_true(p >= backing + 3 && p + 7 <= backing + 3 + 1000);
        if (prev != NULL)
            assert_true(p >= prev + 7);
        prev = p;
        total += 16;
    }
    assert_true(total <= a.capacity && total + 16 > a.capacity);
    size_t used = a.used;
    assert_null(dc_arena_alloc(&a, 1));
    assert_int_equal(a.used, used); /* a failed allocation changes nothing */
}

static void test_mark_release_and_peak(void **state)
{
    (void)state;
    dc_arena a;
    dc_arena_init(&a, backing, 1024);
    assert_int_equal(a.capacity, 1024);
    assert_non_null(dc_arena_alloc(&a, 100));
    size_t mark = dc_arena_mark(&a);
    assert_int_equal(mark, 112);
    assert_non_null(dc_arena_alloc(&a, 500));
    assert_int_equal(a.peak, 112 + 512);
    dc_arena_release(&a, mark);
    assert_int_equal(a.used, 112);
    assert_int_equal(a.peak, 112 + 512); /* the peak remembers */
    dc_arena_release(&a, 5000);          /* a mark beyond 'used' is ignored */
    assert_int_equal(a.used, 112);
    dc_arena_reset_peak(&a);
    assert_int_equal(a.peak, 112);
    assert_null(dc_arena_alloc(&a, 1024 - 112 + 1));
    assert_non_null(dc_arena_alloc(&a, 1024 - 112));
    assert_int_equal(a.used, 1024);
}

static void test_overflowing_requests(void **state)
{
    (void)state;
    dc_arena a;
    dc_arena_init(&a, backing, 1024);
    assert_null(dc_arena_alloc(&a, SIZE_MAX));
    assert_null(dc_arena_alloc(&a, SIZE_MAX - 3));
    assert_null(dc_arena_alloc_array(&a, SIZE_MAX / 4 + 1, 4));
    assert_null(dc_arena_alloc_array(&a, 65, 16));
    assert_non_null(dc_arena_alloc_array(&a, 64, 16));
    assert_int_equal(a.used, 1024);
    dc_arena_init(&a, NULL, 1024);
    assert_int_equal(a.capacity, 0);
    assert_null(dc_arena_alloc(&a, 1));
    dc_arena_init(&a, backing + 1, 4); /* smaller than the alignment skip */
    assert_null(dc_arena_alloc(&a, 1));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_alignment_and_bounds),
    cmocka_unit_test(test_mark_release_and_peak),
    cmocka_unit_test(test_overflowing_requests))
