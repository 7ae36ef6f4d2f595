/* The termios link on a pty: raw bytes both ways, a rate without a Bxxx
 * constant, writes that never block, and a missing device named. Every test
 * runs: a pty from posix_openpt works, or the test fails.
 *
 * Built for qemu-user (DC_TEST_UNDER_QEMU_USER, set by firmware.mk for the
 * cross-built arm64 tests) the line speed is left out: qemu-user does not
 * translate the termios speed ioctls, so neither the rate the link sets nor
 * the one the kernel holds can be seen there. The native run checks both. */
#define _GNU_SOURCE /* posix_openpt, ptsname_r */
#include "tests/c/test_util.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include "firmware/hal/linux/linux.h"
#include "tests/c/linux/tty_speed.h"

#ifdef DC_TEST_UNDER_QEMU_USER
#define LINE_SPEED_VISIBLE 0
#else
#define LINE_SPEED_VISIBLE 1
#endif

/* The slave is left as the kernel makes it (cooked, echoing): making it raw
 * is the link's job, and the round trip shows whether it did. */
static void open_pty(int *master, char *slave_path, size_t cap)
{
    *master = posix_openpt(O_RDWR | O_NOCTTY);
    assert_true(*master >= 0);
    assert_int_equal(grantpt(*master), 0);
    assert_int_equal(unlockpt(*master), 0);
    assert_int_equal(ptsname_r(*master, slave_path, cap), 0);
}

/* Waits of 20 ms for bytes that are already on their way: the count only
 * bounds a hang (10 s), a loaded machine never reaches it. */
#define WAITS 500

static int32_t read_some(dc_link *l, uint8_t *buf, size_t cap)
{
    int32_t got = 0;
    for (int k = 0; k < WAITS && got < (int32_t)cap; k++) {
        l->wait(l->ctx, 20000, 0);
        int32_t r = l->read(l->ctx, buf + got, cap - (size_t)got);
        assert_true(r >= 0);
        got += r;
    }
    return got;
}

/* bxxx: the rate's Bxxx constant, 0 for a rate that has none. */
static void round_trip(uint32_t baud, speed_t bxxx)
{
    int master;
    char path[128];
    open_pty(&master, path, sizeof path);
    dc_linux_serial s;
    char err[700];
    assert_int_equal(dc_linux_serial_open(&s, path, baud, dc_monotonic_clock(), err, sizeof err), 0);
    dc_link l = dc_linux_serial_hal(&s);
    /* Raw mode: CR, LF, ^C, ^S, ^D and 0xFF pass untouched. */
    const uint8_t msg[] = {0x00, '\r', '\n', 0x03, 0x13, 0x04, 0xFF, 0x7F, 'x'};
    assert_int_equal(write(master, msg, sizeof msg), (ssize_t)sizeof msg);
    uint8_t got[sizeof msg];
    assert_int_equal(read_some(&l, got, sizeof got), (int32_t)sizeof msg);
    assert_memory_equal(got, msg, sizeof msg);
    assert_int_equal(l.write(l.ctx, msg, sizeof msg), (int32_t)sizeof msg);
    uint8_t back[sizeof msg];
    size_t n = 0;
    for (int k = 0; k < WAITS && n < sizeof back; k++) {
        struct pollfd p = {master, POLLIN, 0};
        if (poll(&p, 1, 20) == 1) {
            ssize_t r = read(master, back + n, sizeof back - n);
            assert_true(r > 0);
            n += (size_t)r;
        }
    }
    assert_int_equal(n, sizeof msg);
    assert_memory_equal(back, msg, sizeof msg);
    struct termios t;
    assert_int_equal(tcgetattr(s.fd, &t), 0);
    assert_int_equal(t.c_lflag & (ICANON | ECHO | ISIG), 0);
    assert_int_equal(t.c_oflag & OPOST, 0);
    /* The rate the kernel holds is the one asked for: a Bxxx rate as glibc
     * reads it, any other through termios2. */
    if (!LINE_SPEED_VISIBLE) {
        (void)bxxx;
    } else if (bxxx != 0) {
        assert_int_equal(cfgetospeed(&t), bxxx);
        assert_int_equal(cfgetispeed(&t), bxxx);
    } else {
        dc_test_speed sp;
        if (dc_test_tty_speed(s.fd, &sp) != 0)
            fail_msg("TCGETS2 refused (%s): this kernel or emulator cannot set a rate without a Bxxx constant",
                     strerror(errno));
        assert_int_equal(sp.ospeed, baud);
        assert_int_equal(sp.ispeed, baud);
        assert_true(sp.any_rate);
    }
    close(s.fd);
    close(master);
}

static void test_round_trip_standard_rate(void **state)
{
    (void)state;
    round_trip(921600, B921600);
}

#if LINE_SPEED_VISIBLE
static void test_round_trip_any_rate(void **state)
{
    (void)state;
    round_trip(250000, 0); /* DMX-style rate: no B250000, goes through BOTHER */
}
#endif

static void test_writes_never_block(void **state)
{
    (void)state;
    int master;
    char path[128];
    open_pty(&master, path, sizeof path);
    dc_linux_serial s;
    char err[700];
    assert_int_equal(dc_linux_serial_open(&s, path, 115200, dc_monotonic_clock(), err, sizeof err), 0);
    dc_link l = dc_linux_serial_hal(&s);
    static uint8_t chunk[4096];
    size_t total = 0;
    int32_t r = 1;
    /* Nobody reads the master: the pty fills and write must say 0, not wait. */
    for (int k = 0; k < 4096 && r > 0; k++) {
        r = l.write(l.ctx, chunk, sizeof chunk);
        assert_true(r >= 0);
        total += (size_t)r;
    }
    assert_int_equal(r, 0);
    assert_true(total > 0 && total < (size_t)4096 * sizeof chunk);
    close(s.fd);
    close(master);
}

static void test_missing_device_and_bad_rate_named(void **state)
{
    (void)state;
    dc_linux_serial s;
    char err[700];
    assert_int_equal(dc_linux_serial_open(&s, "/dev/ttyNOPE9", 921600, dc_monotonic_clock(), err, sizeof err), -1);
    assert_non_null(strstr(err, "/dev/ttyNOPE9"));
    assert_non_null(strstr(err, "No such file"));
    assert_non_null(strstr(err, "usb-gadget.sh"));
    assert_int_equal(dc_linux_serial_open(&s, "/dev/ptmx", 13, dc_monotonic_clock(), err, sizeof err), -1);
    assert_non_null(strstr(err, "baud rate 13"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip_standard_rate),
#if LINE_SPEED_VISIBLE
        cmocka_unit_test(test_round_trip_any_rate),
#endif
        cmocka_unit_test(test_writes_never_block),
        cmocka_unit_test(test_missing_device_and_bad_rate_named),
    };
#if !LINE_SPEED_VISIBLE
    printf("test_link_termios: built for qemu-user: the line speed (and the rate without a Bxxx "
           "constant, which only the speed ioctls set) is checked by the native run\n");
#endif
    return cmocka_run_group_tests(tests, NULL, NULL);
}
