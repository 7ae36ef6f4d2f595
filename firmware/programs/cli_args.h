/* Command-line options of the camera programs (dotcam-emu, dotcamd): every
 * option takes one value, "--name VALUE"; -h/--help prints the usage. A
 * program lists its options in a table for dc_cli_read; dc_cli_next and the
 * helpers below are the steps it takes. */
#ifndef DC_PROGRAMS_CLI_ARGS_H
#define DC_PROGRAMS_CLI_ARGS_H

#include <stddef.h>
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

/* One option. Its value goes to exactly one of text (as given), whole (a
 * whole decimal number) or real (a decimal number); a number outside lo..hi
 * is reported as "prog: " and then bad, a format with one %s for the value. */
typedef struct {
    const char *name; /* "--store" */
    const char **text;
    long *whole;
    double *real;
    double lo, hi;
    const char *bad;
} dc_cli_option;

#define DC_CLI_TEXT(name, out) {(name), (out), NULL, NULL, 0, 0, NULL}
#define DC_CLI_WHOLE(name, out, lo, hi, bad) {(name), NULL, (out), NULL, (lo), (hi), (bad)}
#define DC_CLI_REAL(name, out, lo, hi, bad) {(name), NULL, NULL, (out), (lo), (hi), (bad)}

void dc_cli_args_init(dc_cli_args *c, const char *prog, void (*usage)(FILE *out), int argc, char **argv);

/* Reads every argument against the n options. DC_CLI_END: all were read;
 * DC_CLI_HELP: the usage went to stdout; DC_CLI_ERROR: a message went to
 * stderr, followed by the usage unless the message was a number's bad. */
dc_cli_step dc_cli_read(dc_cli_args *c, const dc_cli_option *options, size_t n);

/* The next option and its value. */
dc_cli_step dc_cli_next(dc_cli_args *c, const char **name, const char **value);

/* Reports name as unknown (with the usage) and returns DC_CLI_ERROR. */
dc_cli_step dc_cli_unknown(const dc_cli_args *c, const char *name);

/* value as a whole decimal number in lo..hi: 0, or -1 (nothing printed). */
int dc_cli_long(const char *value, long lo, long hi, long *out);

/* value as a decimal number in lo..hi: 0, or -1 (nothing printed). */
int dc_cli_double(const char *value, double lo, double hi, double *out);

#endif
