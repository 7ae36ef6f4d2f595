/* Runs a libFuzzer target's LLVMFuzzerTestOneInput over files, without
 * libFuzzer: `make test` builds the same targets with gcc and ASan/UBSan
 * and replays the committed corpus and every regression through this.
 *
 *   replay_<target> DIR_OR_FILE...
 *
 * Each input is handed over in a buffer of exactly its size, as libFuzzer
 * does, so an overread is an ASan report. Exit status 0 when all inputs
 * ran; a finding aborts (the target's FUZZ_CHECK or the sanitizer). */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define INPUT_MAX (16u * 1024u * 1024u)

static int replay_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return -1;
    }
    uint8_t *buf = malloc(INPUT_MAX);
    size_t n = buf ? fread(buf, 1, INPUT_MAX, f) : 0;
    int too_big = buf && fgetc(f) != EOF;
    fclose(f);
    if (buf == NULL || too_big) {
        fprintf(stderr, "replay: %s: %s\n", path, buf ? "over 16 MiB" : "out of memory");
        free(buf);
        return -1;
    }
    uint8_t *exact = malloc(n ? n : 1);
    if (exact == NULL) {
        free(buf);
        return -1;
    }
    memcpy(exact, buf, n);
    free(buf);
    LLVMFuzzerTestOneInput(exact, n);
    free(exact);
    return 0;
}

/* Returns the number of files run, or -1 on an unreadable path. */
static long replay_path(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        fprintf(stderr, "replay: no such file or folder: %s\n", path);
        return -1;
    }
    if (!S_ISDIR(st.st_mode))
        return replay_file(path) == 0 ? 1 : -1;
    DIR *dir = opendir(path);
    if (dir == NULL)
        return -1;
    long count = 0;
    struct dirent *e;
    while ((e = readdir(dir)) != NULL) {
        if (e->d_name[0] == '.')
            continue; /* ., .. and hidden files such as .gitkeep */
        char child[4096];
        if ((size_t)snprintf(child, sizeof child, "%s/%s", path, e->d_name) >= sizeof child)
            continue;
        if (stat(child, &st) != 0 || !S_ISREG(st.st_mode))
            continue;
        if (replay_file(child) != 0) {
            closedir(dir);
            return -1;
        }
        count++;
    }
    closedir(dir);
    return count;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s DIR_OR_FILE...\n", argv[0]);
        return 2;
    }
    long total = 0;
    for (int i = 1; i < argc; i++) {
        long n = replay_path(argv[i]);
        if (n < 0)
            return 1;
        total += n;
    }
    printf("%s: %ld inputs replayed, no finding\n", argv[0], total);
    return 0;
}
