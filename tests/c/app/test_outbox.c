/* The outbox's order, byte by byte over a link that takes what a test
 * allows: a frame once started goes out whole; answers, then DOTS, then a
 * preview chunk; a chunk not yet started yields to both, and can be
 * cancelled, a chunk part way out cannot. */
#include "tests/c/test_util.h"

#include "firmware/app/outbox.h"

static struct {
    uint8_t out[4096];
    size_t len;
    size_t allow; /* bytes the link takes before it is full */
} L;

static int32_t take(void *ctx, const uint8_t *buf, size_t len)
{
    (void)ctx;
    size_t n = len < L.allow ? len : L.allow;
    memcpy(L.out + L.len, buf, n);
    L.len += n;
    L.allow -= n;
    return (int32_t)n;
}

static const dc_link LINK = {NULL, NULL, take, NULL};

static uint8_t reply[256], dots0[64], dots1[64], chunk[64];
static dc_outbox O;

static int setup(void **state)
{
    (void)state;
    memset(&L, 0, sizeof L);
    dc_outbox_init(&O, reply, sizeof reply, dots0, dots1, sizeof dots0);
    dc_outbox_set_chunk_buffer(&O, chunk, sizeof chunk);
    return 0;
}

/* Frames here are runs of one letter, so the order is readable. */
static void queue_reply(char c, size_t n)
{
    uint8_t *p = dc_outbox_reply_space(&O, n);
    assert_non_null(p);
    memset(p, c, n);
    dc_outbox_reply_commit(&O, n);
}

static void queue_dots(char c, size_t n)
{
    memset(dc_outbox_dots_space(&O), c, n);
    dc_outbox_dots_commit(&O, n);
}

static void queue_chunk(char c, size_t n)
{
    uint8_t *p = dc_outbox_chunk_space(&O);
    assert_non_null(p);
    memset(p, c, n);
    dc_outbox_chunk_commit(&O, n);
}

static void pump(size_t allow, int more)
{
    L.allow = allow;
    assert_int_equal(dc_outbox_pump(&O, &LINK), more);
}

static void expect_out(const char *want)
{
    assert_int_equal(L.len, strlen(want));
    assert_memory_equal(L.out, want, L.len);
}

static void test_order_answers_dots_chunk(void **state)
{
    (void)state;
    queue_chunk('c', 3);
    queue_dots('d', 2);
    queue_reply('r', 2);
    pump(100, 0);
    expect_out("rrddccc");
}

static void test_unstarted_chunk_yields(void **state)
{
    (void)state;
    queue_chunk('c', 3);
    pump(0, 1); /* the link is full: nothing of it went out */
    assert_null(dc_outbox_chunk_space(&O)); /* still queued */
    queue_reply('r', 2);
    queue_dots('d', 1);
    pump(100, 0);
    expect_out("rrdccc");
    assert_non_null(dc_outbox_chunk_space(&O));
}

static void test_started_chunk_finishes_first(void **state)
{
    (void)state;
    queue_chunk('c', 4);
    pump(1, 1);
    queue_reply('r', 2);
    queue_dots('d', 1);
    assert_int_equal(dc_outbox_chunk_cancel(&O), 0); /* part way out: it stays */
    pump(100, 0);
    expect_out("ccccrrd");
}

static void test_cancel_forgets_an_unstarted_chunk(void **state)
{
    (void)state;
    queue_chunk('c', 3);
    pump(0, 1);
    assert_int_equal(dc_outbox_chunk_cancel(&O), 1);
    assert_int_equal(dc_outbox_chunk_cancel(&O), 0);
    queue_reply('r', 1);
    pump(100, 0);
    expect_out("r");
    queue_chunk('e', 2); /* the buffer is free again */
    pump(100, 0);
    expect_out("ree");
}

static void test_dots_in_flight_before_chunk(void **state)
{
    (void)state;
    queue_dots('d', 4);
    pump(2, 1);
    queue_chunk('c', 2);
    queue_dots('e', 3); /* replaces nothing: the first is on the wire */
    pump(100, 0);
    expect_out("ddddeeecc");
}

DC_TEST_MAIN(
    cmocka_unit_test_setup_teardown(test_order_answers_dots_chunk, setup, NULL),
    cmocka_unit_test_setup_teardown(test_unstarted_chunk_yields, setup, NULL),
    cmocka_unit_test_setup_teardown(test_started_chunk_finishes_first, setup, NULL),
    cmocka_unit_test_setup_teardown(test_cancel_forgets_an_unstarted_chunk, setup, NULL),
    cmocka_unit_test_setup_teardown(test_dots_in_flight_before_chunk, setup, NULL))
