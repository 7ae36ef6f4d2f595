/* A stack-like scratch arena: one buffer given at start-up, carved up per
 * frame and released by rewinding to a mark. Nothing is ever freed singly,
 * so a frame's scratch costs no heap calls. */
#ifndef DC_COMMON_ARENA_H
#define DC_COMMON_ARENA_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    uint8_t *base;
    size_t capacity;
    size_t used;
    size_t peak; /* highest 'used' seen since init or dc_arena_reset_peak */
} dc_arena;

void dc_arena_init(dc_arena *a, void *buffer, size_t capacity);

/* size bytes aligned to 16, or NULL when the arena is exhausted (the arena
 * is then unchanged). */
void *dc_arena_alloc(dc_arena *a, size_t size);

/* As dc_arena_alloc for count elements of elem_size, NULL on overflow too. */
void *dc_arena_alloc_array(dc_arena *a, size_t count, size_t elem_size);

static inline size_t dc_arena_mark(const dc_arena *a) { return a->used; }
static inline void dc_arena_release(dc_arena *a, size_t mark)
{
    if (mark <= a->used)
        a->used = mark;
}
static inline void dc_arena_reset_peak(dc_arena *a) { a->peak = a->used; }

#endif
