# Builds the C libraries and cmocka tests for one toolchain into $(OUT).
# Called by the top-level Makefile; see there for the variants.
#   OUT          output folder (build/native, build/asan, build/arm64, ...)
#   CC           compiler
#   VARIANT_FLAGS  extra flags for everything (sanitizers, -O level)
#   LIB_FLAGS    extra flags for the camera's integer-only code: common/,
#                firmware/vision/, firmware/app/ and the A/B store
#                (arm64: -mgeneral-regs-only, so any float is an error)
#   CMOCKA_LIBS  how to link cmocka
#   WITH_EMU     1 to build the emulator's renderer and its tests (host only)
# The standard, warnings and defines are mk/flags.mk's.

OUT ?= build/native
CC ?= cc
VARIANT_FLAGS ?= -O2 -g
LIB_FLAGS ?=
CMOCKA_LIBS ?= -lcmocka
WITH_EMU ?= 1

include mk/flags.mk
CFLAGS_ALL := $(DC_CFLAGS) $(VARIANT_FLAGS)

COMMON_SRC := $(wildcard common/*.c)
VISION_SRC := $(wildcard firmware/vision/*.c)
RENDER_SRC := $(wildcard firmware/hal/emu/render/*.c)
APP_SRC := $(wildcard firmware/app/*.c) $(wildcard firmware/hal/store_ab.c)

obj = $(patsubst %.c,$(OUT)/obj/%.o,$(1))

COMMON_LIB := $(OUT)/lib/libdc_common.a
VISION_LIB := $(OUT)/lib/libdc_vision.a
RENDER_LIB := $(OUT)/lib/libdc_render.a
APP_LIB := $(OUT)/lib/libdc_app.a

COMMON_TESTS := $(patsubst tests/c/%.c,$(OUT)/tests/%,$(wildcard tests/c/common/test_*.c))
VISION_TESTS := $(patsubst tests/c/%.c,$(OUT)/tests/%,$(wildcard tests/c/vision/test_*.c))
EMU_TESTS := $(patsubst tests/c/%.c,$(OUT)/tests/%,$(wildcard tests/c/emu/test_*.c))
APP_TESTS := $(patsubst tests/c/%.c,$(OUT)/tests/%,$(wildcard tests/c/app/test_*.c))

TESTS := $(COMMON_TESTS) $(VISION_TESTS) $(APP_TESTS)
# Writes tests/vectors/ for `make vectors`; built with the tests so it cannot rot.
GEN_VECTORS := $(OUT)/tools/gen_vectors
LIBS := $(COMMON_LIB) $(VISION_LIB) $(APP_LIB)
ifeq ($(WITH_EMU),1)
TESTS += $(EMU_TESTS)
LIBS += $(RENDER_LIB)
endif

.PHONY: all libs tests run-tests vectors check-flags
all: libs tests $(GEN_VECTORS)
libs: $(LIBS)
tests: $(TESTS)

$(OUT)/obj/common/%.o: common/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LIB_FLAGS) -MMD -MP -c $< -o $@

$(OUT)/obj/firmware/vision/%.o: firmware/vision/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LIB_FLAGS) -MMD -MP -c $< -o $@

# The camera program and its store: integer only like the libraries, POSIX
# through firmware/hal/*.h only.
$(OUT)/obj/firmware/app/%.o: firmware/app/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LIB_FLAGS) -MMD -MP -c $< -o $@

$(OUT)/obj/firmware/hal/store_ab.o: firmware/hal/store_ab.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(LIB_FLAGS) -MMD -MP -c $< -o $@

$(OUT)/obj/firmware/hal/emu/render/%.o: firmware/hal/emu/render/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -MMD -MP -c $< -o $@

# Each library is the archive of its objects.
$(COMMON_LIB): $(call obj,$(COMMON_SRC))
$(VISION_LIB): $(call obj,$(VISION_SRC))
$(APP_LIB): $(call obj,$(APP_SRC))
$(RENDER_LIB): $(call obj,$(RENDER_SRC))
$(COMMON_LIB) $(VISION_LIB) $(APP_LIB) $(RENDER_LIB):
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

# Tests are linked against the libraries below them in the layout.
$(OUT)/tests/common/%: tests/c/common/%.c tests/c/test_util.h $(COMMON_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -Wno-strict-prototypes -MMD -MP $< -o $@ $(COMMON_LIB) $(CMOCKA_LIBS)

$(OUT)/tests/vision/%: tests/c/vision/%.c tests/c/test_util.h $(VISION_LIB) $(COMMON_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -Wno-strict-prototypes -MMD -MP $< -o $@ $(VISION_LIB) $(COMMON_LIB) $(CMOCKA_LIBS)

$(OUT)/tests/app/%: tests/c/app/%.c tests/c/test_util.h tests/c/app/fake_hal.h $(APP_LIB) $(VISION_LIB) $(COMMON_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -Wno-strict-prototypes -MMD -MP $< -o $@ $(APP_LIB) $(VISION_LIB) $(COMMON_LIB) $(CMOCKA_LIBS) -lm

$(OUT)/tests/emu/%: tests/c/emu/%.c tests/c/test_util.h $(RENDER_LIB) $(VISION_LIB) $(COMMON_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -Wno-strict-prototypes -MMD -MP $< -o $@ $(RENDER_LIB) $(VISION_LIB) $(COMMON_LIB) $(CMOCKA_LIBS) -lm

# The only writer of tests/vectors/ (tests never write it): candidates from
# golden.h go to a temporary folder, the summary says per file what changes,
# and only then are the committed files replaced.
$(GEN_VECTORS): tests/c/common/gen_vectors.c $(COMMON_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -MMD -MP $< -o $@ $(COMMON_LIB)

vectors: $(GEN_VECTORS)
	@tmp=$$(mktemp -d) && trap 'rm -rf "$$tmp"' EXIT && \
	$(GEN_VECTORS) "$$tmp" tests/vectors && \
	for f in tests/vectors/*.bin; do \
	  [ -e "$$tmp/$${f##*/}" ] || printf '%-20s not generated any more: left in place\n' "$${f##*/}"; \
	done && \
	changed=0 && for f in "$$tmp"/*.bin; do \
	  cmp -s "$$f" "tests/vectors/$${f##*/}" || { cp "$$f" tests/vectors/ && changed=$$((changed+1)); }; \
	done && \
	echo "vectors: $$changed file(s) replaced in tests/vectors/"

# host/CMakeLists.txt mirrors mk/flags.mk; a drift fails the tests.
check-flags:
	@python3 mk/check_flags.py

# RUNNER: empty for native, 'qemu-aarch64 -L ...' for arm64. Tests find
# golden vectors through DOTCAL_VECTORS.
run-tests: $(TESTS) check-flags
	@failed=0; for t in $(TESTS); do \
	  echo "== $$t"; \
	  DOTCAL_VECTORS=tests/vectors $(RUNNER) $$t || failed=$$((failed+1)); \
	done; \
	echo "C tests in $(OUT): $$failed of $(words $(TESTS)) programs failed"; \
	test $$failed -eq 0

-include $(shell find $(OUT)/obj $(OUT)/tests $(OUT)/tools -name '*.d' 2>/dev/null)
