/* The few things gpio_gpiod.c needs from libgpiod, one file per library
 * generation: gpio_gpiod_v1.c (1.6) or gpio_gpiod_v2.c (2.x); firmware.mk
 * compiles the one pkg-config reports. Everything else (line lookup rules,
 * messages, the debounce, the HAL) is gpio_gpiod.c's, so both generations
 * behave alike by construction. Failures return -1 with errno set. */
#ifndef DC_LINUX_GPIO_GPIOD_LIB_H
#define DC_LINUX_GPIO_GPIOD_LIB_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/linux/gpio_gpiod.h"

#define DC_GPIOD_CONSUMER "dotcamd"

typedef enum { DC_GPIOD_TRIGGER = 0, DC_GPIOD_STROBE, DC_GPIOD_WRITE_PROTECT, DC_GPIOD_ROLES } dc_gpiod_role;

typedef enum { DC_GPIOD_RISING_EDGES, DC_GPIOD_OUTPUT_LOW, DC_GPIOD_INPUT } dc_gpiod_use;

typedef struct {
    dc_gpiod_use use;
    int active_low;
    dc_gpiod_bias bias;
    uint32_t debounce_us; /* rising edges: the kernel's debounce to ask for, 0: none */
} dc_gpiod_request;

/* Opens the chip that descr names (label, name, number or path; dev_dir
 * NULL: /dev). NULL with errno set when there is none. */
struct dc_gpiod_lib *dc_gpiod_lib_open(const char *descr, const char *dev_dir);
/* Releases every line requested and closes the chip. */
void dc_gpiod_lib_close(struct dc_gpiod_lib *lib);
unsigned dc_gpiod_lib_num_lines(struct dc_gpiod_lib *lib);
/* The offset of the line called name: 0, or -1 when no line has it. */
int dc_gpiod_lib_find(struct dc_gpiod_lib *lib, const char *name, unsigned *offset);
/* Requests the line at offset for role. 0 with *kernel_debounce_us set (what
 * the kernel applies, 0 when it debounces nothing), or -1. */
int dc_gpiod_lib_request(struct dc_gpiod_lib *lib, dc_gpiod_role role, unsigned offset, const dc_gpiod_request *rq,
                         uint32_t *kernel_debounce_us);
/* Reads, without waiting, at most cap of the trigger's queued edge events:
 * how many were read (0: none queued, or the queue cannot be read); the
 * kernel's timestamps of the rising ones in ts_ns[0..*rising). */
int dc_gpiod_lib_read_edges(struct dc_gpiod_lib *lib, uint64_t *ts_ns, int cap, int *rising);
/* The role's logical level (active-low applied): 0 or 1, -1 when it cannot
 * be read; 0 for a role without a line. */
int dc_gpiod_lib_get(struct dc_gpiod_lib *lib, dc_gpiod_role role);
/* Drives the role's output (no-op for a role without a line). */
void dc_gpiod_lib_set(struct dc_gpiod_lib *lib, dc_gpiod_role role, int value);

#endif
