/* Previews of a sensor taller than previews may be (PROTOCOL.md 3.7): the
 * scale grows until the height fits 1024 px too, and the previews still
 * reassemble to exactly the downscaled frame. */
#include "tests/c/test_util.h"

#include "common/frame.h"
#include "common/wire.h"
#include "firmware/app/app.h"

#define CAM_W 300
#define CAM_H 2100
#define HOST_MAX_PREVIEWS 4

#include "tests/c/app/fake_hal.h"
#include "tests/c/app/preview_host.h"

/* Smooth bands with a per-frame offset and a fine ripple inside every box. */
static void paint(uint8_t *px, uint32_t sequence)
{
    for (int y = 0; y < CAM_H; y++)
        for (int x = 0; x < CAM_W; x++)
            px[(size_t)y * CAM_W + x] = (uint8_t)(x * 7 + y * 3 + (int)sequence * 11 + (x * y) % 13);
}

static int setup(void **state)
{
    (void)state;
    host_start_app("PREVIEW-TALL", paint);
    return 0;
}

static void test_height_limits_the_scale(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    /* width limit -> (scale, width, height): 1024 and 300 leave the width
     * alone but 2100 rows need a factor of 3; 64 needs 5 for the width. */
    const int cases[][4] = {{1024, 3, 100, 700}, {300, 3, 100, 700}, {100, 3, 100, 700}, {99, 4, 75, 525},
                            {64, 5, 60, 420}};
    static uint8_t frame[CAM_W * CAM_H], want[CAM_W * CAM_H];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const int *c = cases[i];
        dc_msg a = answer_to(request_preview((uint16_t)c[0], 4096, 10000));
        assert_int_equal(a.type, DC_MSG_ACK);
        assert_int_equal(a.u.ack.value, (uint32_t)c[2] | ((uint32_t)c[3] << 16));
        H.n_done = 0;
        for (int k = 0; k < 400 && H.n_done < 2; k++)
            run(1);
        assert_true(H.n_done >= 2);
        const host_preview *p = &H.done[1];
        assert_int_equal(p->scale, c[1]);
        assert_int_equal(p->width, c[2]);
        assert_int_equal(p->height, c[3]);
        paint(frame, p->frame_id);
        reference_downscale(frame, CAM_W, p->scale, p->width, p->height, want);
        assert_memory_equal(p->pixels, want, (size_t)p->width * p->height);
    }
    assert_true(APP.preview.pixels_cap >= 100u * 700u);
}

DC_TEST_MAIN(
    cmocka_unit_test_setup_teardown(test_height_limits_the_scale, setup, teardown))
