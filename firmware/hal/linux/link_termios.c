#define _DEFAULT_SOURCE /* B921600 and friends, cfsetspeed */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "firmware/hal/linux/linux.h"

/* ---- serial link --------------------------------------------------------------- */
static speed_t baud_constant(uint32_t baud)
{
    switch (baud) {
    case 1200: return B1200;
    case 2400: return B2400;
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 576000: return B576000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 3000000: return B3000000;
    case 4000000: return B4000000;
    default: return 0;
    }
}

/* Raw 8N1, no flow control, reads that never wait; a rate without a Bxxx
 * constant goes through termios2/BOTHER (link_baud.c). */
static int serial_configure(int fd, uint32_t baud)
{
    struct termios t;
    if (tcgetattr(fd, &t) != 0)
        return -1;
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF | IXANY);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB | CRTSCTS);
    t.c_cflag |= CS8 | CLOCAL | CREAD;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    speed_t sp = baud_constant(baud);
    if (sp != 0 && cfsetspeed(&t, sp) != 0)
        return -1;
    if (tcsetattr(fd, TCSANOW, &t) != 0)
        return -1;
    return sp != 0 ? 0 : dc_linux_serial_set_any_baud(fd, baud);
}

static int serial_reopen(dc_linux_serial *s)
{
    if (s->fd >= 0)
        close(s->fd);
    s->fd = open(s->path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (s->fd < 0)
        return -1;
    /* A USB gadget port or a pty may refuse line settings; a UART must not. */
    if (isatty(s->fd) && serial_configure(s->fd, s->baud) != 0 && errno != EINVAL && errno != ENOTTY) {
        int e = errno;
        close(s->fd);
        s->fd = -1;
        errno = e;
        return -1;
    }
    return 0;
}

int dc_linux_serial_open(dc_linux_serial *s, const char *path, uint32_t baud, dc_clock clock, char *err,
                         size_t err_cap)
{
    memset(s, 0, sizeof *s);
    s->fd = -1;
    s->clock = clock;
    s->baud = baud;
    if (strlen(path) >= sizeof s->path) {
        snprintf(err, err_cap, "serial device path too long");
        return -1;
    }
    if (baud < 50 || baud > 12000000) {
        snprintf(err, err_cap, "baud rate %u out of range 50..12000000", (unsigned)baud);
        return -1;
    }
    strcpy(s->path, path);
    if (serial_reopen(s) != 0) {
        const char *hint = errno == ENOENT   ? "check that the device exists (USB gadget: usb-gadget.sh ran and the "
                                               "cable is in the device port; UART: enable_uart=1)"
                           : errno == EACCES ? "check that the user is in the 'dialout' group"
                           : errno == EBUSY  ? "another program holds it (`fuser -v DEVICE`; serial-getty?)"
                                             : "check the device";
        snprintf(err, err_cap, "serial device %s cannot be opened: %s; %s", path, strerror(errno), hint);
        return -1;
    }
    return 0;
}

/* After a hang-up, try the device again at most every 200 ms. */
static void serial_lost(dc_linux_serial *s)
{
    if (s->fd >= 0)
        close(s->fd);
    s->fd = -1;
    s->retry_at_us = s->clock.now_us(s->clock.ctx) + 200000u;
}

static int serial_ready(dc_linux_serial *s)
{
    if (s->fd >= 0)
        return 1;
    if (s->clock.now_us(s->clock.ctx) < s->retry_at_us)
        return 0;
    if (serial_reopen(s) != 0) {
        serial_lost(s);
        return 0;
    }
    return 1;
}

static int32_t serial_read(void *ctx, uint8_t *buf, size_t cap)
{
    dc_linux_serial *s = ctx;
    if (!serial_ready(s))
        return 0;
    ssize_t r = read(s->fd, buf, cap);
    if (r > 0)
        return (int32_t)r;
    if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR))
        return 0;
    if (r == 0)
        return 0;
    serial_lost(s);
    return -1;
}

static int32_t serial_write(void *ctx, const uint8_t *buf, size_t len)
{
    dc_linux_serial *s = ctx;
    if (!serial_ready(s))
        return 0;
    ssize_t r = write(s->fd, buf, len);
    if (r >= 0)
        return (int32_t)r;
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
        return 0;
    serial_lost(s);
    return -1;
}

static void serial_wait(void *ctx, uint32_t timeout_us, int want_write)
{
    dc_linux_serial *s = ctx;
    int ms = (int)((timeout_us + 999u) / 1000u);
    if (s->fd < 0) {
        struct timespec ts = {0, (long)ms * 1000000L};
        nanosleep(&ts, NULL);
        return;
    }
    struct pollfd p = {s->fd, (short)(POLLIN | (want_write ? POLLOUT : 0)), 0};
    int n = poll(&p, 1, ms);
    if (n > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
        /* Hung up: reading would spin on it, so back off and reopen. */
        serial_lost(s);
        struct timespec ts = {0, 20000000L};
        nanosleep(&ts, NULL);
    }
}

dc_link dc_linux_serial_hal(dc_linux_serial *s)
{
    dc_link l = {s, serial_read, serial_write, serial_wait};
    return l;
}

