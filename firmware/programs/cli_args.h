/* Command-line options of the camera programs (dotcam-emu, dotcamd): every
 * option takes one value, "--name VALUE"; -h/--help prints the usage. */
#ifndef DC_PROGRAMS_CLI_ARGS_H
#define DC_PROGRAMS_CLI_ARGS_H

#include <stdio.h>

typedef struct {
    const char *prog;         /* for messages: "prog: ..." */
    void (*usage)(FILE *out); /* the program's usage text */
    int argc;
    char **argv;
    int next; /* index of the next argument */
} dc_cli_args;

typedef enum {
    DC_CLI_OPTION = 0, /* *name and *value are set */
    DC_CLI_END = 1,    /* no arguments left */
    DC_CLI_HELP = 2,   /* the usage went to stdout: exit 0 */
    DC_CLI_ERROR = 3,  /* a message and the usage went to stderr: exit 2 */
} dc_cli_step;

void dc_cli_args_init(dc_cli_args *c, const char *prog, void (*usage)(FILE *out), int argc, char **argv);

/* The next option and its value. */
dc_cli_step dc_cli_next(dc_cli_args *c, const char **name, const char **value);

/* Reports name as unknown (with the usage) and returns DC_CLI_ERROR. */
dc_cli_step dc_cli_unknown(const dc_cli_args *c, const char *name);

/* value as a whole decimal number in lo..hi: 0, or -1 (nothing printed). */
int dc_cli_long(const char *value, long lo, long hi, long *out);

#endif
