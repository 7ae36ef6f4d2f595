# Fuzz targets for the parsers in common/, firmware/hal/linux/ (PGM, board.conf)
# and the detector.
# Called by the top-level Makefile:
#   make fuzz [FUZZ_SECONDS=60] [FUZZ_TARGETS="frame wire"]
#       clang libFuzzer + ASan + UBSan builds in build/fuzz/; runs each target
#       for FUZZ_SECONDS, merges new inputs into tests/fuzz/corpus/<target>/,
#       prints a table (tests/fuzz/run_fuzz.sh)
#   make fuzz-replay
#       gcc + ASan + UBSan builds in build/asan-fuzz/ (no clang needed) that
#       replay tests/fuzz/corpus/ and tests/fuzz/regressions/ (replay_main.c)
# A crash found by `make fuzz` is left in build/fuzz/artifacts/<target>/;
# copy it into tests/fuzz/regressions/<target>/ together with the fix.

FUZZ_TARGETS ?= frame wire calib target detect pgm board_conf
# Targets whose parser lives outside common/ and firmware/vision/ compile it in.
FUZZ_EXTRA_pgm := firmware/hal/linux/camera_file.c
FUZZ_EXTRA_board_conf := firmware/hal/linux/board_conf.c
FUZZ_SECONDS ?= 60
FUZZ_CC ?= clang
REPLAY_CC ?= gcc

FUZZ_DIR := build/fuzz
REPLAY_DIR := build/asan-fuzz
include mk/flags.mk
FUZZ_WARN := $(DC_CFLAGS)
FUZZ_SAN := -g -O1 -fno-omit-frame-pointer -fno-sanitize-recover=all
FUZZ_LIB_FLAGS := $(FUZZ_WARN) $(FUZZ_SAN) -fsanitize=fuzzer-no-link,address,undefined
FUZZ_EXE_FLAGS := $(FUZZ_WARN) $(FUZZ_SAN) -fsanitize=fuzzer,address,undefined
REPLAY_FLAGS := $(FUZZ_WARN) $(FUZZ_SAN) -fsanitize=address,undefined

FUZZ_LIB_SRC := $(wildcard common/*.c) $(wildcard firmware/vision/*.c)
FUZZ_LIB_OBJ := $(patsubst %.c,$(FUZZ_DIR)/obj/%.o,$(FUZZ_LIB_SRC))
REPLAY_LIB_OBJ := $(patsubst %.c,$(REPLAY_DIR)/obj/%.o,$(FUZZ_LIB_SRC))
FUZZ_EXES := $(patsubst %,$(FUZZ_DIR)/fuzz_%,$(FUZZ_TARGETS))
REPLAY_EXES := $(patsubst %,$(REPLAY_DIR)/replay_%,$(FUZZ_TARGETS))

.PHONY: fuzz fuzz-build replay replay-build
.SECONDARY: $(REPLAY_DIR)/obj/tests/fuzz/replay_main.o
fuzz-build: $(FUZZ_EXES)
replay-build: $(REPLAY_EXES)

$(FUZZ_DIR)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_LIB_FLAGS) -MMD -MP -c $< -o $@

$(REPLAY_DIR)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(REPLAY_CC) $(REPLAY_FLAGS) -MMD -MP -c $< -o $@

$(FUZZ_DIR)/libdc_fuzz.a: $(FUZZ_LIB_OBJ)
	rm -f $@ && ar rcs $@ $^

$(REPLAY_DIR)/libdc_replay.a: $(REPLAY_LIB_OBJ)
	rm -f $@ && ar rcs $@ $^

$(FUZZ_DIR)/fuzz_%: tests/fuzz/fuzz_%.c $(FUZZ_DIR)/libdc_fuzz.a
	$(FUZZ_CC) $(FUZZ_EXE_FLAGS) -MMD -MP $< $(FUZZ_EXTRA_$*) -o $@ $(FUZZ_DIR)/libdc_fuzz.a

$(REPLAY_DIR)/replay_%: tests/fuzz/fuzz_%.c $(REPLAY_DIR)/obj/tests/fuzz/replay_main.o $(REPLAY_DIR)/libdc_replay.a
	$(REPLAY_CC) $(REPLAY_FLAGS) -MMD -MP $< $(FUZZ_EXTRA_$*) $(REPLAY_DIR)/obj/tests/fuzz/replay_main.o -o $@ \
	  $(REPLAY_DIR)/libdc_replay.a

fuzz: $(FUZZ_EXES)
	tests/fuzz/run_fuzz.sh $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# Every committed input of every target, corpus and regressions, in one pass.
replay: $(REPLAY_EXES)
	@failed=0; for t in $(FUZZ_TARGETS); do \
	  dirs="tests/fuzz/corpus/$$t"; \
	  if [ -d tests/fuzz/regressions/$$t ]; then dirs="$$dirs tests/fuzz/regressions/$$t"; fi; \
	  $(REPLAY_DIR)/replay_$$t $$dirs || failed=$$((failed+1)); \
	done; \
	echo "fuzz replay: $$failed of $(words $(FUZZ_TARGETS)) targets failed"; \
	test $$failed -eq 0

-include $(shell find $(FUZZ_DIR) $(REPLAY_DIR) -name '*.d' 2>/dev/null)
