#define _XOPEN_SOURCE 600
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "firmware/hal/emu/emu.h"

static void make_raw(int fd)
{
    struct termios t;
    if (tcgetattr(fd, &t) != 0)
        return;
    /* No echo, no line editing, no CR/LF translation: a byte pipe. */
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB);
    t.c_cflag |= CS8;
    t.c_cc[VMIN] = 1;
    t.c_cc[VTIME] = 0;
    tcsetattr(fd, TCSANOW, &t);
}

int dc_emu_pty_open(dc_emu_pty *p, const char *link_path, char *err, size_t err_cap)
{
    memset(p, 0, sizeof *p);
    p->master = posix_openpt(O_RDWR | O_NOCTTY);
    if (p->master < 0 || grantpt(p->master) != 0 || unlockpt(p->master) != 0) {
        snprintf(err, err_cap, "cannot open a pty: %s", strerror(errno));
        return -1;
    }
    const char *name = ptsname(p->master);
    if (name == NULL || strlen(name) >= sizeof p->slave_name) {
        snprintf(err, err_cap, "no slave name for the pty");
        return -1;
    }
    strcpy(p->slave_name, name);
    p->slave_keepalive = open(p->slave_name, O_RDWR | O_NOCTTY);
    if (p->slave_keepalive < 0) {
        snprintf(err, err_cap, "cannot open %s: %s", p->slave_name, strerror(errno));
        return -1;
    }
    make_raw(p->slave_keepalive);
    fcntl(p->master, F_SETFL, fcntl(p->master, F_GETFL) | O_NONBLOCK);
    if (link_path != NULL) {
        unlink(link_path);
        if (symlink(p->slave_name, link_path) != 0) {
            snprintf(err, err_cap, "cannot make %s a link to %s: %s", link_path, p->slave_name, strerror(errno));
            return -1;
        }
    }
    return 0;
}

/* A read's or write's result as the link reports it: the count, 0 when the
 * pty would block or a signal came first, -1 on an error. */
static int32_t link_result(ssize_t r)
{
    if (r >= 0)
        return (int32_t)r;
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
        return 0;
    return -1;
}

static int32_t pty_read(void *ctx, uint8_t *buf, size_t cap)
{
    const dc_emu_pty *p = ctx;
    return link_result(read(p->master, buf, cap));
}

static int32_t pty_write(void *ctx, const uint8_t *buf, size_t len)
{
    const dc_emu_pty *p = ctx;
    return link_result(write(p->master, buf, len));
}

static void pty_wait(void *ctx, uint32_t timeout_us, int want_write)
{
    dc_emu_pty *p = ctx;
    struct pollfd fd = {p->master, (short)(POLLIN | (want_write ? POLLOUT : 0)), 0};
    int ms = (int)((timeout_us + 999u) / 1000u);
    if (poll(&fd, 1, ms) < 0 && errno != EINTR) {
        struct timespec ts = {0, 1000000};
        nanosleep(&ts, NULL);
    }
}

dc_link dc_emu_pty_hal(dc_emu_pty *p)
{
    dc_link l = {p, pty_read, pty_write, pty_wait};
    return l;
}
