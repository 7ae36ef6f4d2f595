#include "common/arena.h"

#define DC_ARENA_ALIGN 16u

void dc_arena_init(dc_arena *a, void *buffer, size_t capacity)
{
    size_t skip = (DC_ARENA_ALIGN - ((uintptr_t)buffer % DC_ARENA_ALIGN)) % DC_ARENA_ALIGN;
    if (buffer == NULL || capacity < skip) {
        skip = 0;
        capacity = 0;
    }
    a->base = buffer == NULL ? NULL : (uint8_t *)buffer + skip;
    a->capacity = capacity - skip;
    a->used = 0;
    a->peak = 0;
}

void *dc_arena_alloc(dc_arena *a, size_t size)
{
    size_t rounded = (size + DC_ARENA_ALIGN - 1) & ~(size_t)(DC_ARENA_ALIGN - 1);
    if (rounded < size || a->base == NULL || rounded > a->capacity - a->used)
        return NULL;
    void *p = a->base + a->used;
    a->used += rounded;
    if (a->used > a->peak)
        a->peak = a->used;
    return p;
}

void *dc_arena_alloc_array(dc_arena *a, size_t count, size_t elem_size)
{
    if (elem_size != 0 && count > SIZE_MAX / elem_size)
        return NULL;
    return dc_arena_alloc(a, count * elem_size);
}
