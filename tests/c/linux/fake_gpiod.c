#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tests/c/linux/fake_gpiod.h"

fake_gpiod_chip fake_chips[FAKE_GPIOD_CHIPS];
char fake_gpiod_dir[64];
int fake_gpiod_objects;

static void node_path(char *out, size_t cap, const char *name) { snprintf(out, cap, "%s/%s", fake_gpiod_dir, name); }

static void remove_dir(void)
{
    char path[128];
    for (int k = 0; k < FAKE_GPIOD_CHIPS; k++)
        if (fake_chips[k].name != NULL) {
            node_path(path, sizeof path, fake_chips[k].name);
            unlink(path);
        }
    node_path(path, sizeof path, "gpiochip-notes");
    unlink(path);
    rmdir(fake_gpiod_dir);
}

static void touch(const char *name)
{
    char path[128];
    node_path(path, sizeof path, name);
    FILE *f = fopen(path, "w");
    if (f != NULL)
        fclose(f);
}

void fake_gpiod_reset(void)
{
    if (fake_gpiod_dir[0] == '\0') {
        snprintf(fake_gpiod_dir, sizeof fake_gpiod_dir, "/tmp/dc-fake-gpiod-XXXXXX");
        if (mkdtemp(fake_gpiod_dir) == NULL) {
            perror("fake_gpiod: mkdtemp");
            exit(1);
        }
        atexit(remove_dir);
    }
    char path[128];
    for (int k = 0; k < FAKE_GPIOD_CHIPS; k++)
        if (fake_chips[k].name != NULL) {
            node_path(path, sizeof path, fake_chips[k].name);
            unlink(path);
        }
    memset(fake_chips, 0, sizeof fake_chips);
    fake_gpiod_objects = 0;
    touch("gpiochip-notes");
}

fake_gpiod_chip *fake_gpiod_add_chip(const char *name, const char *label, int num_lines,
                                     const char *const names[FAKE_GPIOD_LINES])
{
    for (int k = 0; k < FAKE_GPIOD_CHIPS; k++) {
        fake_gpiod_chip *c = &fake_chips[k];
        if (c->name != NULL)
            continue;
        c->name = name;
        c->label = label;
        c->num_lines = num_lines;
        for (int j = 0; j < num_lines && names != NULL; j++)
            c->lines[j].name = names[j];
        touch(name);
        return c;
    }
    fprintf(stderr, "fake_gpiod: more than %d chips\n", FAKE_GPIOD_CHIPS);
    exit(1);
}

void fake_gpiod_push_event(fake_gpiod_line *l, uint64_t t_ns, int rising)
{
    if (l->events < FAKE_GPIOD_EVENTS) {
        l->event_ns[l->events] = t_ns;
        l->event_rising[l->events++] = rising;
    }
}

fake_gpiod_chip *fake_gpiod_chip_at(const char *path)
{
    size_t n = strlen(fake_gpiod_dir);
    if (n == 0 || strncmp(path, fake_gpiod_dir, n) != 0 || path[n] != '/')
        return NULL;
    for (int k = 0; k < FAKE_GPIOD_CHIPS; k++)
        if (fake_chips[k].name != NULL && strcmp(path + n + 1, fake_chips[k].name) == 0)
            return &fake_chips[k];
    return NULL;
}

int fake_gpiod_take(fake_gpiod_line *l, fake_gpiod_use use, const char *consumer)
{
    if (l->busy || l->use != FAKE_FREE) {
        errno = EBUSY;
        return -1;
    }
    l->use = use;
    snprintf(l->consumer, sizeof l->consumer, "%s", consumer != NULL ? consumer : "");
    return 0;
}

int fake_gpiod_poll_events(fake_gpiod_line *l, int could_block)
{
    if (l == NULL || l->use != FAKE_EDGES || could_block) {
        errno = EINVAL;
        return -1;
    }
    if (l->events_fail) {
        errno = EIO;
        return -1;
    }
    return l->next_event < l->events ? 1 : 0;
}
