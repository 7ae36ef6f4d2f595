/* CRC-32C (Castagnoli): reflected polynomial 0x82F63B78, initial value and
 * final XOR 0xFFFFFFFF, as in iSCSI (RFC 3720) and ext4. Check value:
 * dc_crc32c("123456789") = 0xE3069283. */
#ifndef DC_COMMON_CRC32C_H
#define DC_COMMON_CRC32C_H

#include <stddef.h>
#include <stdint.h>

#define DC_CRC32C_INIT 0xFFFFFFFFu

uint32_t dc_crc32c(const void *data, size_t len);

/* Incremental form: crc = DC_CRC32C_INIT; crc = dc_crc32c_update(crc, ...)...;
 * result = dc_crc32c_final(crc). */
uint32_t dc_crc32c_update(uint32_t crc, const void *data, size_t len);
static inline uint32_t dc_crc32c_final(uint32_t crc) { return crc ^ 0xFFFFFFFFu; }

#endif
