/* The line speed the kernel holds for a tty, read through termios2: the
 * tests' own look at what the termios link set, which glibc's termios cannot
 * report for a rate without a Bxxx constant. A file of its own because the
 * kernel's termios2 header cannot share one with <termios.h>. */
#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <stdint.h>

#include "tests/c/linux/tty_speed.h"

int ioctl(int fd, unsigned long request, ...);

int dc_test_tty_speed(int fd, dc_test_speed *out)
{
    struct termios2 t;
    if (ioctl(fd, TCGETS2, &t) != 0)
        return -1;
    out->ispeed = t.c_ispeed;
    out->ospeed = t.c_ospeed;
    out->any_rate = (t.c_cflag & CBAUD) == BOTHER;
    return 0;
}
