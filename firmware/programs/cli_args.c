#include "firmware/programs/cli_args.h"

#include <stdlib.h>
#include <string.h>

void dc_cli_args_init(dc_cli_args *c, const char *prog, void (*usage)(FILE *out), int argc, char **argv)
{
    c->prog = prog;
    c->usage = usage;
    c->argc = argc;
    c->argv = argv;
    c->next = 1;
}

dc_cli_step dc_cli_next(dc_cli_args *c, const char **name, const char **value)
{
    if (c->next >= c->argc)
        return DC_CLI_END;
    const char *a = c->argv[c->next++];
    if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
        c->usage(stdout);
        return DC_CLI_HELP;
    }
    if (c->next >= c->argc) {
        fprintf(stderr, "%s: %s needs a value\n", c->prog, a);
        c->usage(stderr);
        return DC_CLI_ERROR;
    }
    *name = a;
    *value = c->argv[c->next++];
    return DC_CLI_OPTION;
}

dc_cli_step dc_cli_unknown(const dc_cli_args *c, const char *name)
{
    fprintf(stderr, "%s: unknown option '%s'\n", c->prog, name);
    c->usage(stderr);
    return DC_CLI_ERROR;
}

int dc_cli_long(const char *value, long lo, long hi, long *out)
{
    char *end = NULL;
    long v = strtol(value, &end, 10);
    if (*value == '\0' || *end != '\0' || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int dc_cli_double(const char *value, double lo, double hi, double *out)
{
    char *end = NULL;
    double v = strtod(value, &end);
    if (*value == '\0' || *end != '\0' || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

/* Stores value where option o puts it; 0, or -1 after o's message. */
static int take_value(const dc_cli_args *c, const dc_cli_option *o, const char *value)
{
    if (o->text != NULL) {
        *o->text = value;
        return 0;
    }
    int ok = o->whole != NULL ? dc_cli_long(value, (long)o->lo, (long)o->hi, o->whole) == 0
                              : dc_cli_double(value, o->lo, o->hi, o->real) == 0;
    if (ok)
        return 0;
    fprintf(stderr, "%s: ", c->prog);
    fprintf(stderr, o->bad, value);
    fputc('\n', stderr);
    return -1;
}

dc_cli_step dc_cli_read(dc_cli_args *c, const dc_cli_option *options, size_t n)
{
    const char *name, *value;
    dc_cli_step step;
    while ((step = dc_cli_next(c, &name, &value)) == DC_CLI_OPTION) {
        size_t k = 0;
        while (k < n && strcmp(name, options[k].name) != 0)
            k++;
        if (k == n)
            return dc_cli_unknown(c, name);
        if (take_value(c, &options[k], value) != 0)
            return DC_CLI_ERROR;
    }
    return step;
}
