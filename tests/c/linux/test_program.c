/* The camera programs' shared start-up, loop and shutdown
 * (firmware/programs/program.c) over fake back-ends: the order of the hooks,
 * the exit statuses, each signal's effect, the stores wired into the app,
 * and the messages of each way it can fail to start. The signals are real:
 * the fake link raises them from inside the loop, where a host's SIGTERM
 * would land while the app sleeps in the link's wait. */
#include "tests/c/linux/capture_stderr.h"

#include <dirent.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/calib.h"
#include "common/frame.h"
#include "common/wire.h"
#include "firmware/programs/program.h"
#include "tests/c/calib_fixture.h"

#define CAM_W 64
#define CAM_H 48
#define MAX_SIGNALS 4

static char scratch_base[256]; /* the test program's own folder, in the build tree */

/* ---- fake back-ends ------------------------------------------------------------ */
typedef struct {
    /* script */
    int fail_open;             /* open prints nothing and returns -1 */
    int fail_open_late;        /* the same, once it has registered its closers */
    int no_stores;             /* open skips dc_program_open_stores */
    int32_t cam_w, cam_h;      /* the mode the camera reports */
    const char *store_dir;
    int raise_at[MAX_SIGNALS]; /* the wait (1, 2, ...) at which each signal is raised */
    int sig[MAX_SIGNALS];
    uint8_t in[256];
    size_t in_len, in_pos;
    /* record */
    int opens, announces, closes, waits;
    int waits_at_announce, waits_at_close;
    char close_order[8]; /* the closers' marks, in the order they ran */
    int sigterm_handled_at_announce; /* the stop handler was in place by then */
    size_t calib_len_at_announce;
    size_t mem_bytes;
    uint8_t out[4096];
    size_t out_len;
    uint64_t now;
} fake;

static fake FK;
static volatile sig_atomic_t trigger_signals;

static void on_trigger(int sig)
{
    (void)sig;
    trigger_signals++;
}

static void cam_info(void *ctx, dc_camera_info *info)
{
    (void)ctx;
    memset(info, 0, sizeof *info);
    info->width = FK.cam_w;
    info->height = FK.cam_h;
    info->max_rate_mfps = 10000;
    strcpy(info->sensor, "fake-sensor");
}

static int cam_capture(void *ctx, dc_camera_frame *frame)
{
    (void)ctx;
    static uint8_t pixels[CAM_W * CAM_H];
    dc_image_init(&frame->image, CAM_W, CAM_H, CAM_W, pixels);
    frame->timestamp_us = FK.now;
    frame->sequence = 0;
    return 0;
}

static int32_t link_read(void *ctx, uint8_t *buf, size_t cap)
{
    (void)ctx;
    return dc_test_link_take(FK.in, FK.in_len, &FK.in_pos, buf, cap);
}

static int32_t link_write(void *ctx, const uint8_t *buf, size_t len)
{
    (void)ctx;
    size_t n = len < sizeof FK.out - FK.out_len ? len : sizeof FK.out - FK.out_len;
    memcpy(FK.out + FK.out_len, buf, n);
    FK.out_len += n;
    return (int32_t)n;
}

static void link_wait(void *ctx, uint32_t timeout_us, int want_write)
{
    (void)ctx;
    (void)want_write;
    FK.now += timeout_us;
    FK.waits++;
    for (int k = 0; k < MAX_SIGNALS; k++)
        if (FK.raise_at[k] == FK.waits)
            raise(FK.sig[k]);
    /* A runaway loop is a failure, not a hang. */
    if (FK.waits > 1000)
        fail_msg("the loop went on after %d waits", FK.waits);
}

static uint32_t gpio_edges(void *ctx)
{
    (void)ctx;
    return 0;
}

static int gpio_wp(void *ctx)
{
    (void)ctx;
    return 0;
}

static uint64_t clock_now(void *ctx)
{
    (void)ctx;
    return FK.now;
}

static void fake_close(void *ctx)
{
    fake *f = ctx;
    f->closes++;
    f->waits_at_close = f->waits;
    f->close_order[strlen(f->close_order)] = 'F';
}

static void mark_closed(void *mark)
{
    FK.close_order[strlen(FK.close_order)] = *(const char *)mark;
}

static int fake_open(void *ctx, dc_program *p, dc_app_config *cfg)
{
    fake *f = ctx;
    f->opens++;
    if (f->fail_open)
        return -1;
    if (!f->no_stores && dc_program_open_stores(p, cfg, f->store_dir, " (hint for the store)", NULL) != 0)
        return -1;
    static char marks[] = "12";
    dc_program_on_close(p, mark_closed, &marks[0]);
    dc_program_on_close(p, fake_close, f);
    dc_program_on_close(p, mark_closed, &marks[1]);
    if (f->fail_open_late)
        return -1;
    cfg->camera = (dc_camera){NULL, cam_info, cam_capture, NULL};
    cfg->link = (dc_link){NULL, link_read, link_write, link_wait};
    cfg->gpio = (dc_gpio){NULL, gpio_edges, gpio_wp};
    cfg->clock = (dc_clock){NULL, clock_now};
    cfg->serial = "PROG-1";
    cfg->board = "fake-board";
    return 0;
}

static void fake_announce(void *ctx, const dc_program *p)
{
    fake *f = ctx;
    f->announces++;
    f->waits_at_announce = f->waits;
    f->calib_len_at_announce = p->app.calib_len;
    f->mem_bytes = p->mem_bytes;
    struct sigaction sa;
    sigaction(SIGTERM, NULL, &sa);
    f->sigterm_handled_at_announce = sa.sa_handler != SIG_DFL && sa.sa_handler != SIG_IGN;
}

static const dc_program_def DEF = {"test-prog", "app: ", on_trigger, &FK, fake_open, fake_announce};
static dc_program PROG;

/* ---- helpers ------------------------------------------------------------------- */
static char store_dir[300];

static void remove_tree(const char *path)
{
    DIR *d = opendir(path);
    if (d != NULL) {
        struct dirent *e;
        while ((e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
                continue;
            char sub[600];
            snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
            remove_tree(sub);
        }
        closedir(d);
        rmdir(path);
    } else {
        unlink(path);
    }
}

static int setup(void **state)
{
    (void)state;
    memset(&FK, 0, sizeof FK);
    FK.cam_w = CAM_W;
    FK.cam_h = CAM_H;
    trigger_signals = 0;
    snprintf(store_dir, sizeof store_dir, "%s/program_test_XXXXXX", scratch_base);
    assert_non_null(mkdtemp(store_dir));
    FK.store_dir = store_dir;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    remove_tree(store_dir);
    return 0;
}

static void raise_at(int k, int wait, int sig)
{
    FK.raise_at[k] = wait;
    FK.sig[k] = sig;
}

static void host_sends_hello(void)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_HELLO;
    assert_int_equal(dc_wire_name_set(&m.u.hello.host_version, "test"), DC_WIRE_OK);
    uint8_t payload[64];
    size_t n = 0, w = 0;
    assert_int_equal(dc_wire_encode(&m, payload, sizeof payload, &n), DC_WIRE_OK);
    assert_int_equal(dc_frame_encode(m.type, 1, payload, n, FK.in, sizeof FK.in, &w), DC_FRAME_OK);
    FK.in_len = w;
}

/* The INFO the app wrote to the fake link (fails when there is none). */
static dc_msg_info host_reads_info(void)
{
    static uint8_t buf[DC_FRAME_DECODED_SIZE(1024)];
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, sizeof buf);
    size_t off = 0;
    while (off < FK.out_len) {
        dc_frame f;
        int got = 0;
        off += dc_frame_decoder_feed(&d, FK.out + off, FK.out_len - off, &f, &got);
        if (got && f.type == DC_MSG_INFO) {
            dc_msg m;
            memset(&m, 0, sizeof m);
            assert_int_equal(dc_wire_decode(f.type, f.payload, f.payload_len, &m), DC_WIRE_OK);
            return m.u.info;
        }
    }
    fail_msg("no INFO among %zu bytes written", FK.out_len);
    dc_msg_info none;
    memset(&none, 0, sizeof none);
    return none;
}

/* ---- tests --------------------------------------------------------------------- */
static void test_runs_the_app_over_the_back_ends_until_sigterm(void **state)
{
    (void)state;
    host_sends_hello();
    raise_at(0, 3, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    assert_int_equal(FK.opens, 1);
    assert_int_equal(FK.announces, 1);
    assert_int_equal(FK.closes, 1);
    /* announced before the loop, signals in place; no step after the stop */
    assert_int_equal(FK.waits_at_announce, 0);
    assert_true(FK.sigterm_handled_at_announce);
    assert_int_equal(FK.waits, 3);
    assert_int_equal(FK.waits_at_close, 3);
    assert_true(FK.mem_bytes >= dc_app_memory_bytes(CAM_W, CAM_H));
    assert_null(PROG.mem); /* the block is freed on the way out */
    /* the loop ran the app: HELLO was answered with this program's names */
    dc_msg_info info = host_reads_info();
    assert_string_equal(info.serial.text, "PROG-1");
    assert_string_equal(info.board.text, "fake-board");
    assert_int_equal(info.width, CAM_W);
    assert_int_equal(info.calib_present, 0);
    assert_int_equal(info.capabilities & DC_INFO_CAP_STATION_KEY, 0u);
    /* the station key's store is its own folder inside the store */
    char key_dir[400];
    snprintf(key_dir, sizeof key_dir, "%s/key", store_dir);
    struct stat st;
    assert_int_equal(stat(key_dir, &st), 0);
    assert_true(S_ISDIR(st.st_mode));
}

static void test_sigint_stops_it_too(void **state)
{
    (void)state;
    raise_at(0, 1, SIGINT);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    assert_int_equal(FK.waits, 1);
    assert_int_equal(FK.closes, 1);
}

static void test_a_stop_of_an_earlier_run_does_not_carry_over(void **state)
{
    (void)state;
    raise_at(0, 1, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    memset(FK.raise_at, 0, sizeof FK.raise_at);
    FK.waits = 0;
    raise_at(0, 4, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    assert_int_equal(FK.waits, 4);
}

static void test_sigusr1_is_a_trigger_edge_and_sigpipe_is_ignored(void **state)
{
    (void)state;
    raise_at(0, 1, SIGUSR1);
    raise_at(1, 2, SIGPIPE); /* the default action would end the test program here */
    raise_at(2, 3, SIGUSR1);
    raise_at(3, 5, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    assert_int_equal(trigger_signals, 2);
    assert_int_equal(FK.waits, 5); /* neither signal ended the loop */
}

static void test_the_stores_are_the_apps(void **state)
{
    (void)state;
    /* A calibration and a station key stored by an earlier run. */
    dc_calib c = dc_test_calib(9, "PROG-1", CAM_W, CAM_H, 100, 100, 32, 24);
    static uint8_t rec[DC_CALIB_MAX_SIZE];
    size_t rec_len = 0;
    assert_int_equal(dc_calib_encode(&c, rec, sizeof rec, &rec_len), DC_CALIB_OK);
    dc_store_ab s;
    uint8_t slot = 0;
    assert_int_equal(dc_store_ab_open(&s, store_dir), 0);
    assert_int_equal(dc_store_ab_save(&s, rec, rec_len, &slot), DC_STORE_OK);
    uint8_t key_blob[5 + DC_WIRE_KEY_MIN] = {'D', 'C', 'K', 'Y', DC_WIRE_KEY_MIN};
    memset(key_blob + 5, 0x5a, DC_WIRE_KEY_MIN);
    assert_int_equal(dc_store_ab_open_in(&s, store_dir, "key"), 0);
    assert_int_equal(dc_store_ab_save(&s, key_blob, sizeof key_blob, &slot), DC_STORE_OK);

    host_sends_hello();
    raise_at(0, 2, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    assert_int_equal(FK.calib_len_at_announce, rec_len);
    dc_msg_info info = host_reads_info();
    assert_int_equal(info.calib_present, 1);
    assert_int_equal(info.calib_sequence, 9);
    assert_int_equal(info.capabilities & DC_INFO_CAP_STATION_KEY, DC_INFO_CAP_STATION_KEY);
}

static void test_a_failed_open_exits_2_and_starts_nothing(void **state)
{
    (void)state;
    FK.fail_open = 1;
    raise_at(0, 1, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_START);
    assert_int_equal(FK.opens, 1);
    assert_int_equal(FK.announces, 0);
    assert_int_equal(FK.closes, 0); /* it had registered nothing */
    assert_int_equal(FK.waits, 0);
}

static void test_the_back_ends_close_last_opened_first(void **state)
{
    (void)state;
    raise_at(0, 2, SIGTERM);
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_OK);
    assert_string_equal(FK.close_order, "2F1");
    assert_int_equal(PROG.closer_count, 0);
}

static void test_what_a_failed_open_had_opened_is_closed(void **state)
{
    (void)state;
    FK.fail_open_late = 1;
    assert_int_equal(dc_program_main(&PROG, &DEF), DC_PROGRAM_EXIT_START);
    assert_int_equal(FK.announces, 0);
    assert_int_equal(FK.waits, 0);
    assert_string_equal(FK.close_order, "2F1");
}

/* Runs the program, which must exit before it starts; what it said on
 * stderr. */
static const char *stderr_of_a_failed_start(void)
{
    capture_stderr();
    int rc = dc_program_main(&PROG, &DEF);
    const char *err = captured_stderr();
    assert_int_equal(rc, DC_PROGRAM_EXIT_START);
    return err;
}

/* An empty file store_dir/name, where the program will want a folder. */
static void empty_file(char *path, size_t cap, const char *name)
{
    snprintf(path, cap, "%s/%s", store_dir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fclose(f);
}

static void test_an_unusable_store_is_named_with_the_programs_hint(void **state)
{
    (void)state;
    char file[400];
    empty_file(file, sizeof file, "not-a-folder");
    char inside[500];
    snprintf(inside, sizeof inside, "%s/store", file);
    FK.store_dir = inside;
    const char *err = stderr_of_a_failed_start();
    assert_non_null(strstr(err, "test-prog: store: "));
    assert_non_null(strstr(err, "not-a-folder"));
    assert_non_null(strstr(err, " (hint for the store)\n"));
    assert_int_equal(FK.announces, 0);
    assert_int_equal(FK.closes, 0);
}

static void test_an_unusable_key_store_is_named(void **state)
{
    (void)state;
    /* A file where the key's folder would be. */
    char key[400];
    empty_file(key, sizeof key, "key");
    const char *err = stderr_of_a_failed_start();
    assert_non_null(strstr(err, "test-prog: key store: "));
    assert_null(strstr(err, "hint")); /* this program gave none for the key store */
    assert_int_equal(FK.closes, 0);
}

static void test_an_app_that_cannot_start_is_reported_and_the_back_ends_closed(void **state)
{
    (void)state;
    FK.cam_w = 0;
    FK.cam_h = 0;
    const char *err = stderr_of_a_failed_start();
    assert_string_equal(err, "test-prog: app: camera reports an unusable mode 0x0\n");
    assert_int_equal(FK.announces, 0);
    assert_int_equal(FK.closes, 1);
    assert_int_equal(FK.waits, 0);
    assert_null(PROG.mem);
}

static void test_an_open_without_stores_is_an_incomplete_hal(void **state)
{
    (void)state;
    FK.no_stores = 1;
    const char *err = stderr_of_a_failed_start();
    assert_string_equal(err, "test-prog: app: incomplete HAL\n");
    assert_int_equal(FK.closes, 1);
}

int main(int argc, char **argv)
{
    (void)argc;
    /* Scratch folders go beside this program, inside the build tree. */
    snprintf(scratch_base, sizeof scratch_base, "%s", argv[0]);
    char *slash = strrchr(scratch_base, '/');
    if (slash != NULL)
        *slash = '\0';
    else
        strcpy(scratch_base, ".");
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_runs_the_app_over_the_back_ends_until_sigterm, setup, teardown),
        cmocka_unit_test_setup_teardown(test_sigint_stops_it_too, setup, teardown),
        cmocka_unit_test_setup_teardown(test_a_stop_of_an_earlier_run_does_not_carry_over, setup, teardown),
        cmocka_unit_test_setup_teardown(test_sigusr1_is_a_trigger_edge_and_sigpipe_is_ignored, setup, teardown),
        cmocka_unit_test_setup_teardown(test_the_stores_are_the_apps, setup, teardown),
        cmocka_unit_test_setup_teardown(test_a_failed_open_exits_2_and_starts_nothing, setup, teardown),
        cmocka_unit_test_setup_teardown(test_the_back_ends_close_last_opened_first, setup, teardown),
        cmocka_unit_test_setup_teardown(test_what_a_failed_open_had_opened_is_closed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_an_unusable_store_is_named_with_the_programs_hint, setup, teardown),
        cmocka_unit_test_setup_teardown(test_an_unusable_key_store_is_named, setup, teardown),
        cmocka_unit_test_setup_teardown(test_an_app_that_cannot_start_is_reported_and_the_back_ends_closed, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_an_open_without_stores_is_an_incomplete_hal, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
