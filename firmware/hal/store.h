/* Store HAL: where the camera keeps its calibration record. An
 * implementation must be power-safe: after a cut at any point of a save,
 * load returns either the previous record or the new one, never a mix. */
#ifndef DC_HAL_STORE_H
#define DC_HAL_STORE_H

#include <stddef.h>
#include <stdint.h>

typedef enum {
    DC_STORE_OK = 0,
    DC_STORE_EMPTY = 1,           /* load: no valid record in any slot */
    DC_STORE_E_ARG = -1,          /* NULL pointer, zero length */
    DC_STORE_E_SPACE = -2,        /* load: the record is larger than the buffer */
    DC_STORE_E_IO = -3,           /* the medium failed; see the store's text */
    DC_STORE_E_POWER_CUT = -4,    /* fault injection: the power was cut during the save */
} dc_store_status;

typedef struct {
    void *ctx;
    /* Copies the newest valid record into buf; *len gets its length and
     * *slot where it was found (0 = A, 1 = B). */
    dc_store_status (*load)(void *ctx, uint8_t *buf, size_t cap, size_t *len, uint8_t *slot);
    /* Stores rec so that a later load returns it; *slot gets the slot used. */
    dc_store_status (*save)(void *ctx, const uint8_t *rec, size_t len, uint8_t *slot);
    /* Why the last call failed, for a NAK's text. */
    const char *(*last_error)(void *ctx);
} dc_store;

#endif
