/* Any baud rate through termios2 and BOTHER: glibc's termios has only the
 * Bxxx constants, and the kernel's own termios2 cannot share a file with it. */
#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <errno.h>
#include <stdint.h>

int ioctl(int fd, unsigned long request, ...);
int dc_linux_serial_set_any_baud(int fd, uint32_t baud);

int dc_linux_serial_set_any_baud(int fd, uint32_t baud)
{
    struct termios2 t;
    if (ioctl(fd, TCGETS2, &t) != 0)
        return -1;
    t.c_cflag &= ~(tcflag_t)CBAUD;
    t.c_cflag |= BOTHER;
    t.c_cflag &= ~(tcflag_t)(CBAUD << IBSHIFT);
    t.c_cflag |= BOTHER << IBSHIFT;
    t.c_ispeed = baud;
    t.c_ospeed = baud;
    return ioctl(fd, TCSETS2, &t);
}
