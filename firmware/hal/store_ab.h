/* The power-safe A/B calibration store on a filesystem directory.
 *
 * Two slot files, DIR/slot_a.bin and DIR/slot_b.bin, each
 *   u32 magic "DCSL", u32 generation, u32 record_length, u32 reserved (0),
 *   record, u32 CRC-32C of everything before it        (all little-endian)
 * A save goes to the older or invalid slot with generation = newest + 1:
 *   write DIR/slot_X.tmp, fsync it, rename it over slot_X.bin, fsync DIR.
 * Until the rename the other slot still holds the previous record; after
 * it the new file is complete and synced, so a cut at any point leaves one
 * whole record or the other. Load takes the valid slot with the highest
 * generation.
 *
 * Fault injection: dc_store_ab_cut_power_after(s, n) makes the n-th step
 * (counting write, fsync, rename, fsync-dir steps of every save since
 * start, from 1) the last one: the store then throws away what a real power
 * cut would lose (an unsynced write is left torn), refuses every later call
 * and returns DC_STORE_E_POWER_CUT. The emulator then exits at once. */
#ifndef DC_HAL_STORE_AB_H
#define DC_HAL_STORE_AB_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/store.h"

#define DC_STORE_AB_MAGIC 0x4C534344u /* "DCSL" in file order */
#define DC_STORE_AB_HEADER 16
#define DC_STORE_AB_PATH_MAX 512
#define DC_STORE_AB_STEPS_PER_SAVE 4

typedef enum {
    DC_STORE_STEP_WRITE = 1,
    DC_STORE_STEP_FSYNC = 2,
    DC_STORE_STEP_RENAME = 3,
    DC_STORE_STEP_FSYNC_DIR = 4,
} dc_store_step;

typedef struct {
    char dir[DC_STORE_AB_PATH_MAX];
    uint32_t steps;     /* steps done by every save so far */
    uint32_t cut_after; /* 0: never */
    int dead;           /* the simulated power is off */
    char err[DC_STORE_AB_PATH_MAX + 128];
} dc_store_ab;

/* Opens (creating it when missing) the store directory. Returns 0 or -1
 * with the reason in s->err. */
int dc_store_ab_open(dc_store_ab *s, const char *dir);
/* dc_store_ab_open on PARENT/NAME, e.g. the station key's own store beside
 * the calibration's. */
int dc_store_ab_open_in(dc_store_ab *s, const char *parent, const char *name);
void dc_store_ab_cut_power_after(dc_store_ab *s, uint32_t n);

dc_store_status dc_store_ab_load(dc_store_ab *s, uint8_t *buf, size_t cap, size_t *len, uint8_t *slot);
dc_store_status dc_store_ab_save(dc_store_ab *s, const uint8_t *rec, size_t len, uint8_t *slot);

/* Generation of a slot's valid content, 0 when the slot is missing or bad. */
uint32_t dc_store_ab_generation(dc_store_ab *s, uint8_t slot);

/* The store as a HAL object (ctx = s). */
dc_store dc_store_ab_hal(dc_store_ab *s);

#endif
