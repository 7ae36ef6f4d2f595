/* dotcam-emu: the camera program on emulated hardware. A rendered board
 * moved by a simulated operator, a pty for the link, scripted GPIO lines
 * and the A/B file store with power-cut injection; the app on top is the
 * same code a real camera runs, started and stopped by the same
 * firmware/programs/program.c as dotcamd. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "firmware/hal/emu/emu.h"
#include "firmware/programs/cli_args.h"
#include "firmware/programs/program.h"

#define EMU_EXIT_POWER_CUT 75

static void usage(FILE *f)
{
    fprintf(f, "usage: dotcam-emu [--scenario FILE.json] --store DIR [--link PATH] [--gpio FILE]\n"
               "                  [--truth FILE.jsonl] [--frames DIR] [--power-cut-after N]\n"
               "  --scenario FILE     camera, board, rendering, motion (default: the seed paper's rig)\n"
               "  --store DIR         calibration store (two slot files, created when missing)\n"
               "  --link PATH         make PATH a symlink to the pty\n"
               "  --gpio FILE         control file; a line write_protect=1 asserts write-protect\n"
               "  --truth FILE        write each frame's pose and dot truth as one JSON line\n"
               "  --frames DIR        write each rendered frame as DIR/FRAME_ID.pgm\n"
               "  --power-cut-after N cut the power after the N-th store step (write, fsync, rename,\n"
               "                      fsync dir; counted over all saves) and exit with status %d\n"
               "SIGUSR1 is one trigger edge. Prints 'serial port: /dev/pts/N' first, runs until killed.\n",
            EMU_EXIT_POWER_CUT);
}

/* A power cut is the end of the process, as it would be of a camera: the
 * test then restarts the emulator on what the store kept. */
static dc_store_status save_or_die(void *ctx, const uint8_t *rec, size_t len, uint8_t *slot)
{
    dc_store_ab *store = ctx;
    dc_store_status s = dc_store_ab_save(store, rec, len, slot);
    if (s == DC_STORE_E_POWER_CUT) {
        fprintf(stderr, "dotcam-emu: %s: power off\n", store->err);
        _exit(EMU_EXIT_POWER_CUT);
    }
    return s;
}

/* The emulated hardware. */
typedef struct {
    const char *store_dir, *link_path, *gpio_path, *truth_path, *frames_dir;
    long power_cut;
    dc_emu_scenario scenario;
    dc_emu_cam cam;
    dc_emu_gpio gpio;
    dc_emu_pty pty;
} rig;

static void destroy_cam(void *cam) { dc_emu_cam_destroy(cam); }
static void remove_link(void *ctx) { unlink(((rig *)ctx)->link_path); }

/* The stores first (the power cut applies to the calibration's), then
 * camera, GPIO and the pty. */
static int open_rig(void *ctx, dc_program *p, dc_app_config *cfg)
{
    rig *r = ctx;
    char err[512];
    if (dc_program_open_stores(p, cfg, r->store_dir, NULL, NULL) != 0)
        return -1;
    if (r->power_cut > 0)
        dc_store_ab_cut_power_after(&p->store, (uint32_t)r->power_cut);
    cfg->store.save = save_or_die;

    dc_clock clock = dc_monotonic_clock();
    cfg->clock = clock;
    if (dc_emu_cam_create(&r->cam, &r->scenario, clock, r->truth_path, err, sizeof err) != 0) {
        fprintf(stderr, "dotcam-emu: camera: %s\n", err);
        return -1;
    }
    dc_program_on_close(p, destroy_cam, &r->cam);
    if (r->frames_dir != NULL && dc_emu_cam_save_frames(&r->cam, r->frames_dir, err, sizeof err) != 0) {
        fprintf(stderr, "dotcam-emu: camera: %s\n", err);
        return -1;
    }
    cfg->camera = dc_emu_cam_hal(&r->cam);
    dc_emu_gpio_init(&r->gpio, &r->scenario, r->gpio_path, clock);
    cfg->gpio = dc_emu_gpio_hal(&r->gpio);
    if (dc_emu_pty_open(&r->pty, r->link_path, err, sizeof err) != 0) {
        fprintf(stderr, "dotcam-emu: link: %s\n", err);
        return -1;
    }
    if (r->link_path != NULL)
        dc_program_on_close(p, remove_link, r);
    cfg->link = dc_emu_pty_hal(&r->pty);
    cfg->serial = r->scenario.serial;
    cfg->board = r->scenario.board;
    return 0;
}

/* The pty's name on stdout first: the host reads it to find the camera. */
static void announce(void *ctx, const dc_program *p)
{
    const rig *r = ctx;
    const dc_emu_scenario *s = &r->scenario;
    printf("serial port: %s\n", r->pty.slave_name);
    fflush(stdout);
    fprintf(stderr, "dotcam-emu: %s, %dx%d at up to %.1f fps, board %s, %u views, store %s%s\n", s->serial,
            (int)s->camera.width, (int)s->camera.height, s->fps, s->target_spec, s->views, r->store_dir,
            p->app.calib_len ? " (calibration loaded)" : " (no calibration)");
}

int main(int argc, char **argv)
{
    static rig r;
    const char *scenario_path = NULL;
    const dc_cli_option options[] = {
        DC_CLI_TEXT("--scenario", &scenario_path),
        DC_CLI_TEXT("--store", &r.store_dir),
        DC_CLI_TEXT("--link", &r.link_path),
        DC_CLI_TEXT("--gpio", &r.gpio_path),
        DC_CLI_TEXT("--truth", &r.truth_path),
        DC_CLI_TEXT("--frames", &r.frames_dir),
        DC_CLI_WHOLE("--power-cut-after", &r.power_cut, 1, 1000000,
                     "--power-cut-after needs a whole number 1..1000000, got '%s'"),
    };
    dc_cli_args cli;
    dc_cli_args_init(&cli, "dotcam-emu", usage, argc, argv);
    dc_cli_step step = dc_cli_read(&cli, options, sizeof options / sizeof options[0]);
    if (step != DC_CLI_END)
        return step == DC_CLI_HELP ? DC_PROGRAM_EXIT_OK : DC_PROGRAM_EXIT_START;
    if (r.store_dir == NULL) {
        fprintf(stderr, "dotcam-emu: --store DIR is required\n");
        usage(stderr);
        return DC_PROGRAM_EXIT_START;
    }
    char err[512];
    int rc = scenario_path ? dc_emu_scenario_load(scenario_path, &r.scenario, err, sizeof err)
                           : dc_emu_scenario_parse(NULL, &r.scenario, err, sizeof err);
    if (rc != 0) {
        fprintf(stderr, "dotcam-emu: scenario %s\n", err);
        return DC_PROGRAM_EXIT_START;
    }

    static const dc_program_def def = {"dotcam-emu", "app: ", dc_emu_gpio_on_sigusr1, &r, open_rig, announce};
    static dc_program program;
    return dc_program_main(&program, &def);
}
