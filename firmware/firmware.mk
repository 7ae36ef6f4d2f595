# Builds the camera programs into build/bin: dotcam-emu (the emulator, host
# only) and dotcamd (Linux boards; this build: PGM-file camera, termios
# link). Called by the top-level Makefile's `firmware` target; reuses the
# libraries mk/c.mk builds in build/native (libdc_app.a: firmware/app and
# the A/B store).
#   make -f firmware/firmware.mk            build/bin/dotcam-emu, build/bin/dotcamd
SHELL := /bin/bash
CC ?= cc
OUT := build/native
BIN := build/bin
FW_CFLAGS := -std=c99 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -I. -D_POSIX_C_SOURCE=200809L -O2 -g

EMU_SRC := $(wildcard firmware/hal/emu/*.c)
LINUX_SRC := $(wildcard firmware/hal/linux/*.c)
LIBS := $(OUT)/lib/libdc_app.a $(OUT)/lib/libdc_render.a $(OUT)/lib/libdc_vision.a $(OUT)/lib/libdc_common.a
FW_OBJ := $(patsubst %.c,$(OUT)/obj/%.o,$(EMU_SRC))
LINUX_OBJ := $(patsubst %.c,$(OUT)/obj/%.o,$(LINUX_SRC))

.PHONY: all
# The libraries are mk/c.mk's: bring them up to date first, then link.
all:
	@$(MAKE) --no-print-directory -f mk/c.mk OUT=$(OUT) libs
	@$(MAKE) --no-print-directory -f firmware/firmware.mk $(BIN)/dotcam-emu $(BIN)/dotcamd

$(OUT)/obj/firmware/hal/linux/%.o: firmware/hal/linux/%.c
	@mkdir -p $(dir $@)
	$(CC) $(FW_CFLAGS) -MMD -MP -c $< -o $@

$(BIN)/dotcamd: $(LINUX_OBJ) $(OUT)/lib/libdc_app.a $(OUT)/lib/libdc_vision.a $(OUT)/lib/libdc_common.a
	@mkdir -p $(dir $@)
	$(CC) $(FW_CFLAGS) $(LINUX_OBJ) $(OUT)/lib/libdc_app.a $(OUT)/lib/libdc_vision.a $(OUT)/lib/libdc_common.a -o $@

$(OUT)/obj/firmware/hal/emu/%.o: firmware/hal/emu/%.c
	@mkdir -p $(dir $@)
	$(CC) $(FW_CFLAGS) -MMD -MP -c $< -o $@

$(BIN)/dotcam-emu: $(FW_OBJ) $(LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(FW_CFLAGS) $(FW_OBJ) $(LIBS) -lm -o $@

-include $(wildcard $(OUT)/obj/firmware/hal/emu/*.d $(OUT)/obj/firmware/hal/linux/*.d)
