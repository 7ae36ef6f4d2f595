/* dotcam-emu: the camera program on emulated hardware. A rendered board
 * moved by a simulated operator, a pty for the link, scripted GPIO lines
 * and the A/B file store with power-cut injection; the app on top is the
 * same code a real camera runs. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "firmware/app/app.h"
#include "firmware/hal/cli_args.h"
#include "firmware/hal/emu/emu.h"
#include "firmware/hal/store_ab.h"

#define EMU_EXIT_POWER_CUT 75

static volatile sig_atomic_t stop_requested;
static void on_stop(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static void usage(FILE *f)
{
    fprintf(f, "usage: dotcam-emu [--scenario FILE.json] --store DIR [--link PATH] [--gpio FILE]\n"
               "                  [--truth FILE.jsonl] [--power-cut-after N]\n"
               "  --scenario FILE     camera, board, rendering, motion (default: the seed paper's rig)\n"
               "  --store DIR         calibration store (two slot files, created when missing)\n"
               "  --link PATH         make PATH a symlink to the pty\n"
               "  --gpio FILE         control file; a line write_protect=1 asserts write-protect\n"
               "  --truth FILE        write each frame's pose and dot truth as one JSON line\n"
               "  --power-cut-after N cut the power after the N-th store step (write, fsync, rename,\n"
               "                      fsync dir; counted over all saves) and exit with status %d\n"
               "SIGUSR1 is one trigger edge. Prints 'serial port: /dev/pts/N' first, runs until killed.\n",
            EMU_EXIT_POWER_CUT);
}

static dc_store_ab store_ab;
static dc_store_status save_or_die(void *ctx, const uint8_t *rec, size_t len, uint8_t *slot)
{
    dc_store_status s = dc_store_ab_save(ctx, rec, len, slot);
    if (s == DC_STORE_E_POWER_CUT) {
        fprintf(stderr, "dotcam-emu: %s: power off\n", store_ab.err);
        _exit(EMU_EXIT_POWER_CUT);
    }
    return s;
}

int main(int argc, char **argv)
{
    const char *scenario_path = NULL, *store_dir = NULL, *link_path = NULL, *gpio_path = NULL, *truth_path = NULL;
    long power_cut = 0;
    dc_cli_args cli;
    dc_cli_args_init(&cli, "dotcam-emu", usage, argc, argv);
    const char *a, *v;
    dc_cli_step step;
    while ((step = dc_cli_next(&cli, &a, &v)) == DC_CLI_OPTION) {
        if (strcmp(a, "--scenario") == 0)
            scenario_path = v;
        else if (strcmp(a, "--store") == 0)
            store_dir = v;
        else if (strcmp(a, "--link") == 0)
            link_path = v;
        else if (strcmp(a, "--gpio") == 0)
            gpio_path = v;
        else if (strcmp(a, "--truth") == 0)
            truth_path = v;
        else if (strcmp(a, "--power-cut-after") == 0) {
            if (dc_cli_long(v, 1, 1000000, &power_cut) != 0) {
                fprintf(stderr, "dotcam-emu: --power-cut-after needs a whole number 1..1000000, got '%s'\n", v);
                return 2;
            }
        } else {
            step = dc_cli_unknown(&cli, a);
            break;
        }
    }
    if (step != DC_CLI_END)
        return step == DC_CLI_HELP ? 0 : 2;
    if (store_dir == NULL) {
        fprintf(stderr, "dotcam-emu: --store DIR is required\n");
        usage(stderr);
        return 2;
    }

    static dc_emu_scenario scenario;
    char err[512];
    int rc = scenario_path ? dc_emu_scenario_load(scenario_path, &scenario, err, sizeof err)
                           : dc_emu_scenario_parse(NULL, &scenario, err, sizeof err);
    if (rc != 0) {
        fprintf(stderr, "dotcam-emu: scenario %s\n", err);
        return 2;
    }
    if (dc_store_ab_open(&store_ab, store_dir) != 0) {
        fprintf(stderr, "dotcam-emu: store: %s\n", store_ab.err);
        return 2;
    }
    if (power_cut > 0)
        dc_store_ab_cut_power_after(&store_ab, (uint32_t)power_cut);
    /* The station key has its own power-safe A/B store in DIR/key. */
    static dc_store_ab key_store_ab;
    if (dc_store_ab_open_in(&key_store_ab, store_dir, "key") != 0) {
        fprintf(stderr, "dotcam-emu: key store: %s\n", key_store_ab.err);
        return 2;
    }

    dc_clock clock = dc_monotonic_clock();
    static dc_emu_cam cam;
    if (dc_emu_cam_create(&cam, &scenario, clock, truth_path, err, sizeof err) != 0) {
        fprintf(stderr, "dotcam-emu: camera: %s\n", err);
        return 2;
    }
    static dc_emu_gpio gpio;
    dc_emu_gpio_init(&gpio, &scenario, gpio_path, clock);
    static dc_emu_pty pty;
    if (dc_emu_pty_open(&pty, link_path, err, sizeof err) != 0) {
        fprintf(stderr, "dotcam-emu: link: %s\n", err);
        return 2;
    }

    dc_app_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.camera = dc_emu_cam_hal(&cam);
    cfg.link = dc_emu_pty_hal(&pty);
    cfg.gpio = dc_emu_gpio_hal(&gpio);
    cfg.store = dc_store_ab_hal(&store_ab);
    cfg.store.save = save_or_die;
    cfg.key_store = dc_store_ab_hal(&key_store_ab);
    cfg.clock = clock;
    cfg.serial = scenario.serial;
    cfg.board = scenario.board;
    size_t mem_bytes = dc_app_memory_bytes(scenario.camera.width, scenario.camera.height);
    void *mem = malloc(mem_bytes); /* the app's one allocation, for its whole life */
    static dc_app app;
    if (mem == NULL || dc_app_init(&app, &cfg, mem, mem_bytes, err, sizeof err) != 0) {
        fprintf(stderr, "dotcam-emu: app: %s\n", mem ? err : "out of memory");
        return 2;
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    sa.sa_handler = dc_emu_gpio_on_sigusr1;
    sigaction(SIGUSR1, &sa, NULL);
    sa.sa_handler = on_stop;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sa.sa_handler = SIG_IGN;
    sigaction(SIGPIPE, &sa, NULL);

    printf("serial port: %s\n", pty.slave_name);
    fflush(stdout);
    fprintf(stderr, "dotcam-emu: %s, %dx%d at up to %.1f fps, board %s, %u views, store %s%s\n", scenario.serial,
            (int)scenario.camera.width, (int)scenario.camera.height, scenario.fps, scenario.target_spec,
            scenario.views, store_dir, app.calib_len ? " (calibration loaded)" : " (no calibration)");

    while (!stop_requested)
        dc_app_step(&app);

    if (link_path != NULL)
        unlink(link_path);
    dc_emu_cam_destroy(&cam);
    free(mem);
    return 0;
}
