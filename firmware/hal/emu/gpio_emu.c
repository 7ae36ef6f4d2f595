#include <stdio.h>
#include <string.h>

#include "firmware/hal/emu/emu.h"

static volatile sig_atomic_t sigusr1_edges;

void dc_emu_gpio_on_sigusr1(int sig)
{
    (void)sig;
    sigusr1_edges++;
}

void dc_emu_gpio_init(dc_emu_gpio *g, const dc_emu_scenario *s, const char *control_path, dc_clock clock)
{
    memset(g, 0, sizeof *g);
    g->trigger_hz = s->trigger_hz;
    g->write_protect = s->write_protect;
    g->control_path = control_path;
    g->clock = clock;
    g->start_us = clock.now_us(clock.ctx);
}

static uint32_t trigger_edges(void *ctx)
{
    dc_emu_gpio *g = ctx;
    uint32_t n = (uint32_t)sigusr1_edges;
    if (g->trigger_hz > 0) {
        double t = (double)(g->clock.now_us(g->clock.ctx) - g->start_us) * 1e-6;
        n += (uint32_t)(t * g->trigger_hz);
    }
    return n;
}

static int write_protected(void *ctx)
{
    dc_emu_gpio *g = ctx;
    if (g->control_path != NULL) {
        /* Read at the moment of use, so a test can flip it at any time. */
        FILE *f = fopen(g->control_path, "r");
        if (f != NULL) {
            char line[64];
            while (fgets(line, sizeof line, f) != NULL) {
                int v;
                if (sscanf(line, " write_protect = %d", &v) == 1)
                    g->write_protect = v != 0;
            }
            fclose(f);
        }
    }
    return g->write_protect;
}

dc_gpio dc_emu_gpio_hal(dc_emu_gpio *g)
{
    dc_gpio h = {g, trigger_edges, write_protected};
    return h;
}
