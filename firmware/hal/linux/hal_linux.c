/* GPIO levels from value files and trigger edges from SIGUSR1, for boards
 * without a GPIO chip and for tests (linux.h). */
#include <signal.h>
#include <stdio.h>

#include "firmware/hal/linux/linux.h"

static volatile sig_atomic_t trigger_count;

void dc_linux_gpio_on_sigusr1(int sig)
{
    (void)sig;
    trigger_count++;
}

static uint32_t gpio_edges(void *ctx)
{
    (void)ctx;
    return (uint32_t)trigger_count;
}

static int gpio_write_protected(void *ctx)
{
    dc_linux_gpio *g = ctx;
    if (g->write_protect_path == NULL)
        return 0;
    FILE *f = fopen(g->write_protect_path, "r");
    if (f == NULL)
        return 1; /* a line we cannot read protects the store */
    int c = fgetc(f);
    fclose(f);
    return c == '1';
}

dc_gpio dc_linux_gpio_hal(dc_linux_gpio *g)
{
    dc_gpio h = {g, gpio_edges, gpio_write_protected};
    return h;
}
