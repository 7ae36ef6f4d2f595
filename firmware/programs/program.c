#include "firmware/programs/program.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static volatile sig_atomic_t stop_requested;

static void on_stop(int sig)
{
    (void)sig;
    stop_requested = 1;
}

void dc_program_on_close(dc_program *p, void (*close_fn)(void *obj), void *obj)
{
    if (p->closer_count == DC_PROGRAM_MAX_CLOSERS) {
        fprintf(stderr, "%s: more than %d back-ends to close\n", p->def->name, DC_PROGRAM_MAX_CLOSERS);
        abort();
    }
    p->closers[p->closer_count++] = (dc_program_closer){close_fn, obj};
}

static void run_closers(dc_program *p)
{
    while (p->closer_count > 0) {
        const dc_program_closer *c = &p->closers[--p->closer_count];
        c->close_fn(c->obj);
    }
}

int dc_program_open_stores(dc_program *p, dc_app_config *cfg, const char *dir, const char *store_hint,
                           const char *key_store_hint)
{
    const char *name = p->def->name;
    if (dc_store_ab_open(&p->store, dir) != 0) {
        fprintf(stderr, "%s: store: %s%s\n", name, p->store.err, store_hint ? store_hint : "");
        return -1;
    }
    if (dc_store_ab_open_in(&p->key_store, dir, "key") != 0) {
        fprintf(stderr, "%s: key store: %s%s\n", name, p->key_store.err, key_store_hint ? key_store_hint : "");
        return -1;
    }
    cfg->store = dc_store_ab_hal(&p->store);
    cfg->key_store = dc_store_ab_hal(&p->key_store);
    return 0;
}

/* Sizes the memory block for the camera's mode and starts the app in it. */
static int start_app(dc_program *p, const dc_app_config *cfg)
{
    const dc_program_def *def = p->def;
    char err[512];
    if (cfg->camera.get_info == NULL) {
        fprintf(stderr, "%s: %sincomplete HAL\n", def->name, def->app_error_label);
        return -1;
    }
    cfg->camera.get_info(cfg->camera.ctx, &p->camera);
    p->mem_bytes = dc_app_memory_bytes(p->camera.width, p->camera.height);
    p->mem = malloc(p->mem_bytes);
    if (p->mem == NULL) {
        fprintf(stderr, "%s: %sout of memory\n", def->name, def->app_error_label);
        return -1;
    }
    if (dc_app_init(&p->app, cfg, p->mem, p->mem_bytes, err, sizeof err) != 0) {
        fprintf(stderr, "%s: %s%s\n", def->name, def->app_error_label, err);
        return -1;
    }
    return 0;
}

static void install_signals(void (*on_trigger_signal)(int))
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    /* No SA_RESTART: a stop must cut the link's wait short, not sit it out. */
    if (on_trigger_signal != NULL) {
        sa.sa_handler = on_trigger_signal;
        sigaction(SIGUSR1, &sa, NULL);
    }
    sa.sa_handler = on_stop;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sa.sa_handler = SIG_IGN;
    sigaction(SIGPIPE, &sa, NULL);
}

int dc_program_main(dc_program *p, const dc_program_def *def)
{
    memset(p, 0, sizeof *p);
    p->def = def;
    stop_requested = 0;
    dc_app_config cfg;
    memset(&cfg, 0, sizeof cfg);
    int started = def->open(def->ctx, p, &cfg) == 0 && start_app(p, &cfg) == 0;
    if (started) {
        install_signals(def->on_trigger_signal);
        if (def->announce != NULL)
            def->announce(def->ctx, p);
        while (!stop_requested)
            dc_app_step(&p->app);
    }
    run_closers(p);
    free(p->mem);
    p->mem = NULL;
    return started ? DC_PROGRAM_EXIT_OK : DC_PROGRAM_EXIT_START;
}
