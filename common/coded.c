#include "common/coded.h"

#include <string.h>

/* The coded v1 master, as dc_coded_generate computes it: row y is
 * master_rows[y], bit x (least significant first) is column x. */
static const uint32_t master_rows[DC_CODED_MASTER_ROWS] = {
    0x36018D1Du, 0x279A8517u, 0x28CD2F2Cu, 0x29A8D44Cu, 0x2AA5891Fu,
    0x06111499u, 0x1D1EF756u, 0x3FB35B3Du, 0x3817A825u, 0x0D3D30BBu,
    0x21B287B9u, 0x31227FEFu, 0x3C88A533u, 0x035322FDu, 0x09971EF8u,
    0x02018E0Du, 0x065A878Bu, 0x344B8904u, 0x36B27B6Du, 0x3A0AC012u,
};

int dc_coded_size_ok(int32_t cols, int32_t rows)
{
    int32_t lo = cols < rows ? cols : rows, hi = cols < rows ? rows : cols;
    return lo >= DC_CODED_MIN_SIDE && hi <= DC_CODED_MAX_LONG && lo <= DC_CODED_MAX_SHORT;
}

static int master_bit(int32_t y, int32_t x) { return (int)((master_rows[y] >> x) & 1u); }

int dc_coded_bit(int32_t cols, int32_t rows, int32_t row, int32_t col)
{
    if (!dc_coded_size_ok(cols, rows) || row < 0 || col < 0 || row >= rows || col >= cols)
        return 0;
    return cols >= rows ? master_bit(row, col) : master_bit(col, row);
}

uint16_t dc_coded_window(int32_t cols, int32_t rows, int32_t row, int32_t col)
{
    uint32_t w = 0;
    for (int32_t i = 0; i < DC_CODED_WINDOW; i++)
        for (int32_t j = 0; j < DC_CODED_WINDOW; j++)
            w |= (uint32_t)dc_coded_bit(cols, rows, row + i, col + j) << (4 * i + j);
    return (uint16_t)w;
}

uint16_t dc_coded_rotate(uint16_t w)
{
    uint32_t out = 0;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            out |= (uint32_t)((w >> (4 * (3 - j) + i)) & 1u) << (4 * i + j);
    return (uint16_t)out;
}

/* Heap sort: no recursion, no extra memory. */
static void sift(uint32_t *a, uint32_t root, uint32_t n)
{
    for (;;) {
        uint32_t child = 2 * root + 1;
        if (child >= n)
            return;
        if (child + 1 < n && a[child + 1] > a[child])
            child++;
        if (a[root] >= a[child])
            return;
        uint32_t t = a[root];
        a[root] = a[child];
        a[child] = t;
        root = child;
    }
}

static void sort_u32(uint32_t *a, uint32_t n)
{
    for (uint32_t i = n / 2; i-- > 0;)
        sift(a, i, n);
    for (uint32_t end = n; end-- > 1;) {
        uint32_t t = a[0];
        a[0] = a[end];
        a[end] = t;
        sift(a, 0, end);
    }
}

int dc_coded_table_build(dc_coded_table *table, int32_t cols, int32_t rows)
{
    if (table == NULL || !dc_coded_size_ok(cols, rows))
        return -1;
    table->cols = cols;
    table->rows = rows;
    uint32_t n = 0;
    int32_t wc = cols - 3;
    for (int32_t r = 0; r + 3 < rows; r++)
        for (int32_t c = 0; c + 3 < cols; c++) {
            uint16_t w = dc_coded_window(cols, rows, r, c);
            for (uint32_t rot = 0; rot < 4; rot++) {
                table->entries[n++] = (uint32_t)w << 16 | rot << 12 | (uint32_t)(r * wc + c);
                w = dc_coded_rotate(w);
            }
        }
    table->count = n;
    sort_u32(table->entries, n);
    return 0;
}

int dc_coded_table_find(const dc_coded_table *table, uint16_t w, int32_t *row, int32_t *col, int32_t *rotation)
{
    uint32_t lo = 0, hi = table->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        uint32_t key = table->entries[mid] >> 16;
        if (key < w)
            lo = mid + 1;
        else if (key > w)
            hi = mid;
        else {
            uint32_t e = table->entries[mid], k = e & 0xFFFu;
            int32_t wc = table->cols - 3;
            *row = (int32_t)k / wc;
            *col = (int32_t)k % wc;
            *rotation = (int32_t)((e >> 12) & 3u);
            return 1;
        }
    }
    return 0;
}

/* ---- the definition of the master (PROTOCOL.md section 7) ---- */

#define GEN_W DC_CODED_MASTER_COLS
#define GEN_H DC_CODED_MASTER_ROWS
#define GEN_WC (GEN_W - 3)
#define GEN_WINDOWS DC_CODED_MAX_WINDOWS
#define GEN_SEED 0x9E3779B9u
#define GEN_NOISE 8 /* one step in 8 flips a random cell of the window */
#define GEN_MAX_STEPS 1000000

typedef struct {
    uint8_t m[GEN_H][GEN_W];
    uint16_t word[GEN_WINDOWS];
    uint16_t *count; /* 65536: (window, rotation) pairs whose rotated word is the index */
    uint32_t state;
} generator;

static uint32_t gen_next(generator *g)
{
    g->state ^= g->state << 13;
    g->state ^= g->state >> 17;
    g->state ^= g->state << 5;
    return g->state;
}

static uint16_t gen_word(const generator *g, int32_t x, int32_t y)
{
    uint32_t w = 0;
    for (int32_t i = 0; i < 4; i++)
        for (int32_t j = 0; j < 4; j++)
            w |= (uint32_t)g->m[y + i][x + j] << (4 * i + j);
    return (uint16_t)w;
}

static void gen_count(generator *g, uint16_t w, int delta)
{
    for (int r = 0; r < 4; r++) {
        g->count[w] = (uint16_t)(g->count[w] + delta);
        w = dc_coded_rotate(w);
    }
}

static int popcount16(uint32_t v)
{
    int n = 0;
    for (v &= 0xFFFFu; v; v &= v - 1)
        n++;
    return n;
}

/* Rotations r in 0..3 of w within distance 1 of w (r = 0 always is). */
static int32_t gen_own(uint16_t w)
{
    int32_t n = 0;
    uint16_t x = w;
    for (int r = 0; r < 4; r++) {
        n += popcount16((uint32_t)(w ^ x)) <= 1;
        x = dc_coded_rotate(x);
    }
    return n;
}

/* Conflicts of one window word: other windows' rotated words within
 * distance 1, plus 4 for each own rotation that close. 0 means good. */
static int32_t gen_cost(const generator *g, uint16_t w)
{
    int32_t s = g->count[w];
    for (int b = 0; b < 16; b++)
        s += g->count[(uint16_t)(w ^ (1u << b))];
    int32_t own = gen_own(w);
    return s - own + 4 * (own - 1);
}

/* Windows that contain cell (x, y); returns how many. */
static int32_t gen_affected(int32_t x, int32_t y, int32_t *out)
{
    int32_t n = 0;
    for (int32_t wy = y - 3; wy <= y; wy++)
        for (int32_t wx = x - 3; wx <= x; wx++)
            if (wx >= 0 && wy >= 0 && wx < GEN_WC && wy < GEN_H - 3)
                out[n++] = wy * GEN_WC + wx;
    return n;
}

static void gen_flip(generator *g, int32_t x, int32_t y, const int32_t *aff, int32_t na)
{
    for (int32_t a = 0; a < na; a++)
        gen_count(g, g->word[aff[a]], -1);
    g->m[y][x] ^= 1u;
    for (int32_t a = 0; a < na; a++) {
        g->word[aff[a]] = gen_word(g, aff[a] % GEN_WC, aff[a] / GEN_WC);
        gen_count(g, g->word[aff[a]], 1);
    }
}

static int32_t gen_sum_cost(const generator *g, const int32_t *aff, int32_t na)
{
    int32_t s = 0;
    for (int32_t a = 0; a < na; a++)
        s += gen_cost(g, g->word[aff[a]]);
    return s;
}

int32_t dc_coded_generate(uint8_t *bits, void *work, size_t work_bytes)
{
    generator g; /* about 1.5 KiB of stack; the counts live in work */
    if (bits == NULL || work == NULL || work_bytes < DC_CODED_GENERATE_WORK_BYTES || ((uintptr_t)work & 1u))
        return -1;
    g.count = work;
    memset(g.count, 0, DC_CODED_GENERATE_WORK_BYTES);
    g.state = GEN_SEED;
    for (int32_t y = 0; y < GEN_H; y++)
        for (int32_t x = 0; x < GEN_W; x++)
            g.m[y][x] = (uint8_t)(gen_next(&g) >> 31);
    for (int32_t k = 0; k < GEN_WINDOWS; k++) {
        g.word[k] = gen_word(&g, k % GEN_WC, k / GEN_WC);
        gen_count(&g, g.word[k], 1);
    }
    for (int32_t step = 0; step < GEN_MAX_STEPS; step++) {
        int32_t start = (int32_t)(gen_next(&g) % GEN_WINDOWS), bad = -1;
        for (int32_t k = 0; k < GEN_WINDOWS && bad < 0; k++) {
            int32_t w = (start + k) % GEN_WINDOWS;
            if (gen_cost(&g, g.word[w]) > 0)
                bad = w;
        }
        if (bad < 0) {
            for (int32_t y = 0; y < GEN_H; y++)
                for (int32_t x = 0; x < GEN_W; x++)
                    bits[y * GEN_W + x] = g.m[y][x];
            return step;
        }
        int32_t bx = bad % GEN_WC, by = bad / GEN_WC;
        int32_t best = INT32_MAX, ties[16], nties = 0;
        for (int32_t c = 0; c < 16; c++) {
            int32_t x = bx + c % 4, y = by + c / 4, aff[16];
            int32_t na = gen_affected(x, y, aff);
            int32_t before = gen_sum_cost(&g, aff, na);
            gen_flip(&g, x, y, aff, na);
            int32_t delta = gen_sum_cost(&g, aff, na) - before;
            gen_flip(&g, x, y, aff, na);
            if (delta < best) {
                best = delta;
                nties = 0;
            }
            if (delta == best)
                ties[nties++] = c;
        }
        int32_t c = gen_next(&g) % GEN_NOISE == 0 ? (int32_t)(gen_next(&g) % 16) : ties[gen_next(&g) % (uint32_t)nties];
        int32_t aff[16];
        int32_t na = gen_affected(bx + c % 4, by + c / 4, aff);
        gen_flip(&g, bx + c % 4, by + c / 4, aff, na);
    }
    return -1;
}
