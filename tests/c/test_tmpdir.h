/* A scratch folder for each cmocka test, under $TMPDIR (else the C library's
 * P_tmpdir): made by the set-up, removed with everything in it by the
 * teardown, which cmocka runs even when the test's assertion failed. List a
 * test as DC_TEST_WITH_TMPDIR(test); it finds the folder's path in *state.
 * Include after tests/c/test_util.h, with _DEFAULT_SOURCE defined first. */
#ifndef DC_TEST_TMPDIR_H
#define DC_TEST_TMPDIR_H

#include <dirent.h>
#include <errno.h>
#include <sys/stat.h>
#include <unistd.h>

#ifndef P_tmpdir
#error "define _DEFAULT_SOURCE before the first #include: the scratch folder's default is P_tmpdir"
#endif

#define DC_TEST_PATH_MAX 1024

/* Removes a file, or a folder and all it holds (links are not followed). */
static inline int dc_test_remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0)
        return errno == ENOENT ? 0 : -1;
    if (!S_ISDIR(st.st_mode))
        return unlink(path);
    DIR *d = opendir(path);
    if (d == NULL)
        return -1;
    int rc = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        char child[DC_TEST_PATH_MAX];
        int n = snprintf(child, sizeof child, "%s/%s", path, e->d_name);
        if (n < 0 || n >= (int)sizeof child || dc_test_remove_tree(child) != 0)
            rc = -1;
    }
    closedir(d);
    return rmdir(path) == 0 ? rc : -1;
}

static inline int dc_test_tmpdir_setup(void **state)
{
    const char *base = getenv("TMPDIR");
    if (base == NULL || base[0] == '\0')
        base = P_tmpdir;
    char *dir = malloc(DC_TEST_PATH_MAX);
    if (dir == NULL)
        return -1;
    int n = snprintf(dir, DC_TEST_PATH_MAX, "%s/dotcal-test-XXXXXX", base);
    if (n < 0 || n >= DC_TEST_PATH_MAX || mkdtemp(dir) == NULL) {
        fprintf(stderr, "cannot make a scratch folder under %s (TMPDIR): %s\n", base, strerror(errno));
        free(dir);
        return -1;
    }
    *state = dir;
    return 0;
}

static inline int dc_test_tmpdir_teardown(void **state)
{
    char *dir = *state;
    int rc = dc_test_remove_tree(dir);
    if (rc != 0)
        fprintf(stderr, "cannot remove the scratch folder %s: %s\n", dir, strerror(errno));
    free(dir);
    *state = NULL;
    return rc;
}

/* A path inside the test's scratch folder. */
static inline void dc_test_path(char *out, size_t cap, void **state, const char *name)
{
    int n = snprintf(out, cap, "%s/%s", (const char *)*state, name);
    assert_true(n > 0 && (size_t)n < cap);
}

#define DC_TEST_WITH_TMPDIR(f) cmocka_unit_test_setup_teardown(f, dc_test_tmpdir_setup, dc_test_tmpdir_teardown)

#endif
