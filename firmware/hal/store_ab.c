#include "firmware/hal/store_ab.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/bytes.h"
#include "common/crc32c.h"

#define SLOT_MAX_RECORD (64u * 1024u * 1024u)

static void slot_path(const dc_store_ab *s, uint8_t slot, const char *ext, char *out, size_t cap)
{
    snprintf(out, cap, "%s/slot_%c.%s", s->dir, slot ? 'b' : 'a', ext);
}

static int fail(dc_store_ab *s, const char *what, const char *path)
{
    snprintf(s->err, sizeof s->err, "%s %s: %s", what, path, strerror(errno));
    return -1;
}

int dc_store_ab_open(dc_store_ab *s, const char *dir)
{
    if (s == NULL || dir == NULL)
        return -1;
    memset(s, 0, sizeof *s);
    size_t n = strlen(dir);
    if (n == 0 || n >= sizeof s->dir - 16) {
        snprintf(s->err, sizeof s->err, "store path is empty or too long");
        return -1;
    }
    memcpy(s->dir, dir, n + 1);
    if (mkdir(dir, 0755) != 0 && errno != EEXIST)
        return fail(s, "cannot create", dir);
    struct stat st;
    if (stat(dir, &st) != 0)
        return fail(s, "cannot stat", dir);
    if (!S_ISDIR(st.st_mode)) {
        snprintf(s->err, sizeof s->err, "%s is not a directory", dir);
        return -1;
    }
    return 0;
}

int dc_store_ab_open_in(dc_store_ab *s, const char *parent, const char *name)
{
    char dir[DC_STORE_AB_PATH_MAX];
    if (s == NULL || parent == NULL || name == NULL)
        return -1;
    if (snprintf(dir, sizeof dir, "%s/%s", parent, name) >= (int)sizeof dir) {
        memset(s, 0, sizeof *s);
        snprintf(s->err, sizeof s->err, "store path is too long");
        return -1;
    }
    return dc_store_ab_open(s, dir);
}

void dc_store_ab_cut_power_after(dc_store_ab *s, uint32_t n) { s->cut_after = n; }

/* Moves all len bytes between fd and one of the buffers: read into in, or
 * (in NULL) write out. Short transfers and EINTR go on; an error or the
 * end of the file is -1. */
static int transfer_full(int fd, uint8_t *in, const uint8_t *out, size_t len)
{
    size_t done = 0;
    while (done < len) {
        ssize_t r = in != NULL ? read(fd, in + done, len - done) : write(fd, out + done, len - done);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            return -1;
        done += (size_t)r;
    }
    return 0;
}

static int read_full(int fd, uint8_t *buf, size_t len) { return transfer_full(fd, buf, NULL, len); }
static int write_full(int fd, const uint8_t *buf, size_t len) { return transfer_full(fd, NULL, buf, len); }

/* Checks one slot by streaming its CRC; on success *generation and
 * *record_len describe it. When buf is given the record is copied there. */
static int slot_scan(const dc_store_ab *s, uint8_t slot, uint32_t *generation, uint32_t *record_len, uint8_t *buf,
                     size_t cap)
{
    char path[DC_STORE_AB_PATH_MAX + 32];
    slot_path(s, slot, "bin", path, sizeof path);
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        return -1;
    uint8_t head[DC_STORE_AB_HEADER];
    int ok = read_full(fd, head, sizeof head) == 0 && dc_get_u32le(head) == DC_STORE_AB_MAGIC &&
             dc_get_u32le(head + 12) == 0;
    uint32_t n = ok ? dc_get_u32le(head + 8) : 0;
    ok = ok && n > 0 && n <= SLOT_MAX_RECORD && (buf == NULL || n <= cap);
    struct stat st;
    ok = ok && fstat(fd, &st) == 0 && (uint64_t)st.st_size == (uint64_t)DC_STORE_AB_HEADER + n + 4u;
    uint32_t crc = dc_crc32c_update(DC_CRC32C_INIT, head, sizeof head);
    uint8_t chunk[4096];
    for (uint32_t done = 0; ok && done < n;) {
        uint32_t step = n - done < sizeof chunk ? n - done : (uint32_t)sizeof chunk;
        ok = read_full(fd, chunk, step) == 0;
        if (ok) {
            crc = dc_crc32c_update(crc, chunk, step);
            if (buf != NULL)
                memcpy(buf + done, chunk, step);
            done += step;
        }
    }
    uint8_t tail[4];
    ok = ok && read_full(fd, tail, 4) == 0 && dc_get_u32le(tail) == dc_crc32c_final(crc);
    close(fd);
    if (!ok)
        return -1;
    *generation = dc_get_u32le(head + 4);
    *record_len = n;
    return 0;
}

uint32_t dc_store_ab_generation(dc_store_ab *s, uint8_t slot)
{
    uint32_t gen = 0, n = 0;
    return slot_scan(s, slot ? 1 : 0, &gen, &n, NULL, 0) == 0 ? gen : 0;
}

/* Which slot holds the newest valid record: 0, 1, or -1 for none. */
static int newest_slot(const dc_store_ab *s, uint32_t *generation)
{
    uint32_t gen[2] = {0, 0}, n;
    int valid[2];
    for (uint8_t k = 0; k < 2; k++)
        valid[k] = slot_scan(s, k, &gen[k], &n, NULL, 0) == 0;
    int best = -1;
    if (valid[0] && (!valid[1] || gen[0] > gen[1]))
        best = 0;
    else if (valid[1])
        best = 1;
    *generation = best < 0 ? 0 : gen[best];
    return best;
}

dc_store_status dc_store_ab_load(dc_store_ab *s, uint8_t *buf, size_t cap, size_t *len, uint8_t *slot)
{
    if (s == NULL || buf == NULL || len == NULL || slot == NULL)
        return DC_STORE_E_ARG;
    if (s->dead)
        return DC_STORE_E_POWER_CUT;
    uint32_t gen, n;
    int best = newest_slot(s, &gen);
    if (best < 0)
        return DC_STORE_EMPTY;
    if (slot_scan(s, (uint8_t)best, &gen, &n, NULL, 0) != 0 || n > cap) {
        snprintf(s->err, sizeof s->err, "stored record of %u bytes does not fit %zu", n, cap);
        return DC_STORE_E_SPACE;
    }
    if (slot_scan(s, (uint8_t)best, &gen, &n, buf, cap) != 0) {
        snprintf(s->err, sizeof s->err, "slot %c changed while reading", best ? 'B' : 'A');
        return DC_STORE_E_IO;
    }
    *len = n;
    *slot = (uint8_t)best;
    return DC_STORE_OK;
}

/* Counts one step of a save; when it is the step the power is cut after,
 * discards what the medium would lose and reports the cut. */
static int step_done(dc_store_ab *s, dc_store_step step, const char *tmp, off_t tmp_size)
{
    s->steps++;
    if (s->cut_after == 0 || s->steps != s->cut_after)
        return 0;
    if (step == DC_STORE_STEP_WRITE) {
        /* Written but not synced: the page cache is lost, the file is torn. */
        if (truncate(tmp, tmp_size / 2) != 0)
            (void)unlink(tmp);
    }
    /* After the fsync the temp file is durable but not in place; after the
     * rename the new slot is complete; both need nothing undone. */
    s->dead = 1;
    snprintf(s->err, sizeof s->err, "power cut after step %u", s->steps);
    return -1;
}

dc_store_status dc_store_ab_save(dc_store_ab *s, const uint8_t *rec, size_t len, uint8_t *slot)
{
    if (s == NULL || rec == NULL || slot == NULL || len == 0 || len > SLOT_MAX_RECORD)
        return DC_STORE_E_ARG;
    if (s->dead)
        return DC_STORE_E_POWER_CUT;
    uint32_t newest_gen;
    int newest = newest_slot(s, &newest_gen);
    uint8_t target = newest == 0 ? 1 : 0;
    char tmp[DC_STORE_AB_PATH_MAX + 32], dst[DC_STORE_AB_PATH_MAX + 32];
    slot_path(s, target, "tmp", tmp, sizeof tmp);
    slot_path(s, target, "bin", dst, sizeof dst);

    uint8_t head[DC_STORE_AB_HEADER];
    dc_put_u32le(head, DC_STORE_AB_MAGIC);
    dc_put_u32le(head + 4, newest_gen + 1u);
    dc_put_u32le(head + 8, (uint32_t)len);
    dc_put_u32le(head + 12, 0);
    uint8_t tail[4];
    dc_put_u32le(tail, dc_crc32c_final(dc_crc32c_update(dc_crc32c_update(DC_CRC32C_INIT, head, sizeof head), rec, len)));

    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
        fail(s, "cannot create", tmp);
        return DC_STORE_E_IO;
    }
    if (write_full(fd, head, sizeof head) != 0 || write_full(fd, rec, len) != 0 || write_full(fd, tail, 4) != 0) {
        fail(s, "cannot write", tmp);
        close(fd);
        return DC_STORE_E_IO;
    }
    off_t size = (off_t)(DC_STORE_AB_HEADER + len + 4);
    if (step_done(s, DC_STORE_STEP_WRITE, tmp, size) != 0) {
        close(fd);
        return DC_STORE_E_POWER_CUT;
    }
    if (fsync(fd) != 0) {
        fail(s, "cannot fsync", tmp);
        close(fd);
        return DC_STORE_E_IO;
    }
    close(fd);
    if (step_done(s, DC_STORE_STEP_FSYNC, tmp, size) != 0)
        return DC_STORE_E_POWER_CUT;
    if (rename(tmp, dst) != 0) {
        fail(s, "cannot rename", tmp);
        return DC_STORE_E_IO;
    }
    if (step_done(s, DC_STORE_STEP_RENAME, tmp, size) != 0)
        return DC_STORE_E_POWER_CUT;
    int dfd = open(s->dir, O_RDONLY | O_DIRECTORY);
    if (dfd < 0 || fsync(dfd) != 0) {
        fail(s, "cannot fsync", s->dir);
        if (dfd >= 0)
            close(dfd);
        return DC_STORE_E_IO;
    }
    close(dfd);
    if (step_done(s, DC_STORE_STEP_FSYNC_DIR, tmp, size) != 0)
        return DC_STORE_E_POWER_CUT;
    *slot = target;
    return DC_STORE_OK;
}

static dc_store_status hal_load(void *ctx, uint8_t *buf, size_t cap, size_t *len, uint8_t *slot)
{
    return dc_store_ab_load((dc_store_ab *)ctx, buf, cap, len, slot);
}

static dc_store_status hal_save(void *ctx, const uint8_t *rec, size_t len, uint8_t *slot)
{
    return dc_store_ab_save((dc_store_ab *)ctx, rec, len, slot);
}

static const char *hal_last_error(void *ctx) { return ((dc_store_ab *)ctx)->err; }

dc_store dc_store_ab_hal(dc_store_ab *s)
{
    dc_store h;
    h.ctx = s;
    h.load = hal_load;
    h.save = hal_save;
    h.last_error = hal_last_error;
    return h;
}
