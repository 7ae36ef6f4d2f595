#!/usr/bin/env bash
# The camera's build and C tests on Debian 13's libraries (libcamera 0.4,
# libgpiod 2, gcc 14), run inside the root scripts/root-trixie.sh makes:
#   make test-trixie      (makes the root if needed, then runs this inside it)
#   scripts/in-root.sh build/root-trixie scripts/test-trixie.sh
# Builds the C libraries and tests (mk/c.mk) and the camera programs
# (firmware/firmware.mk) for x86_64 and aarch64 with -Werror into
# build/trixie/{native,arm64}, apart from the host's objects; checks what
# `file` and the symbol tables say of dotcamd; runs the C tests natively.
# Environment: JOBS, make's -j (default 1).
set -uo pipefail
[ -f /etc/dotcal-root ] || { echo "test-trixie: not inside the Debian 13 root: run make test-trixie" >&2; exit 2; }
cd "$(dirname "$0")/.." || exit 2
out=build/trixie
jobs=${JOBS:-1}
passed=0
failed=0
pass() { passed=$((passed + 1)); echo "ok   $*"; }
fail() { failed=$((failed + 1)); echo "FAIL $*"; }
check() { # check NAME CMD...: one pass or fail, the command's output shown
  local name=$1
  shift
  echo "== $name"
  if "$@"; then pass "$name"; else fail "$name"; fi
}

echo "test-trixie: $(. /etc/os-release && echo "$PRETTY_NAME"), gcc $(gcc -dumpfullversion)," \
  "$(aarch64-linux-gnu-gcc -dumpfullversion) for aarch64, libcamera $(pkg-config --modversion libcamera)," \
  "libgpiod $(pkg-config --modversion libgpiod)"
arm64_libs=(CC=aarch64-linux-gnu-gcc LIB_FLAGS=-mgeneral-regs-only WITH_EMU=0)
check "mk/c.mk x86_64: libraries, tests" make --no-print-directory -j"$jobs" -f mk/c.mk OUT=$out/native all
check "firmware.mk x86_64: dotcamd, dotcam-emu, linux tests" \
  make --no-print-directory -j"$jobs" -f firmware/firmware.mk OUT=$out/native
check "mk/c.mk aarch64: libraries, tests" make --no-print-directory -j"$jobs" -f mk/c.mk OUT=$out/arm64 "${arm64_libs[@]}" all
check "firmware.mk aarch64: dotcamd, linux tests" \
  make --no-print-directory -j"$jobs" -f firmware/firmware.mk ARCH=arm64 OUT=$out/arm64

# What was built is what was meant: the machine, libgpiod 2's calls and the
# libraries linked.
says() { # says FILE PATTERN: `file` on FILE matches PATTERN
  local what
  what=$(file -b "$1" 2>&1)
  echo "$1: $what"
  grep -q "$2" <<<"$what"
}
# libgpiod 2 is told from 1.6 by calls only one of them has: 2.x requests
# lines from the chip with settings and configs and acts on the request
# object; 1.6 took line handles from the chip and acted on them.
gpiod2_only='^gpiod_(chip_request_lines|line_settings_new|line_config_new|line_request_release|line_request_get_value)$'
gpiod1_only='^gpiod_(chip_get_line|chip_find_line|chip_open_lookup|line_get_value|line_set_value|line_release|line_event_read|line_event_wait|line_request_output|line_request_input(_flags)?|line_request_rising_edge_events)$'
gpiod2_symbols() { # gpiod2_symbols NM FILE
  local syms two one
  syms=$("$1" -D --undefined-only "$2" 2>&1 | awk '{ sub(/@.*/, "", $NF); print $NF }' | grep '^gpiod_' | sort -u)
  two=$(grep -cE "$gpiod2_only" <<<"$syms")
  one=$(grep -E "$gpiod1_only" <<<"$syms" | tr '\n' ' ')
  echo "$2: $(grep -c . <<<"$syms") libgpiod calls, $two of 5 that only 2.x has (chip_request_lines, line_settings_new," \
    "line_config_new, line_request_release, line_request_get_value), 1.6's: ${one:-none}"
  [ "$two" -eq 5 ] && [ -z "$one" ]
}
links() { # links READELF FILE LIB...: FILE needs every LIB (soname prefix)
  local readelf=$1 file=$2 needed lib
  shift 2
  needed=$("$readelf" -d "$file" 2>&1 | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')
  echo "$file needs: $(echo $needed)"
  for lib in "$@"; do grep -q "^$lib" <<<"$needed" || return 1; done
}
gpiod_so=libgpiod.so.3 # libgpiod 2.x's soname (1.6's is libgpiod.so.2)
camera_so=libcamera.so.$(pkg-config --modversion libcamera | cut -d. -f1,2)
check "dotcamd x86_64: file says x86-64" says $out/native/bin/dotcamd 'ELF 64-bit.*x86-64'
check "dotcam-emu x86_64: file says x86-64" says $out/native/bin/dotcam-emu 'ELF 64-bit.*x86-64'
check "dotcamd aarch64: file says ARM aarch64" says $out/arm64/bin/dotcamd 'ELF 64-bit.*ARM aarch64'
check "dotcamd x86_64: libgpiod 2 symbols" gpiod2_symbols nm $out/native/bin/dotcamd
check "dotcamd aarch64: libgpiod 2 symbols" gpiod2_symbols aarch64-linux-gnu-nm $out/arm64/bin/dotcamd
check "dotcamd x86_64: links $gpiod_so, $camera_so" links readelf $out/native/bin/dotcamd $gpiod_so "$camera_so"
check "dotcamd aarch64: links $gpiod_so, $camera_so" links aarch64-linux-gnu-readelf $out/arm64/bin/dotcamd $gpiod_so "$camera_so"

# The C tests, natively: mk/c.mk's own run (each program one pass or fail,
# from its summary line), then each program of tests/c/linux.
echo "== mk/c.mk run-tests x86_64"
run_log=$(mktemp)
trap 'rm -f "$run_log"' EXIT
make --no-print-directory -f mk/c.mk OUT=$out/native run-tests 2>&1 | tee "$run_log"
summary=$(sed -n 's/^C tests in .*: \([0-9]*\) of \([0-9]*\) programs failed$/\1 \2/p' "$run_log")
if [ -n "$summary" ]; then
  read -r f n <<<"$summary"
  passed=$((passed + n - f))
  failed=$((failed + f))
  echo "mk/c.mk run-tests: $((n - f)) programs passed, $f failed"
else
  fail "mk/c.mk run-tests x86_64 (no summary: see above)"
fi
# Whatever firmware.mk builds there (the libgpiod back-end's tests are named
# by its generation); a program it failed to build failed its check above.
for t in "$out"/native/tests/linux/test_*; do
  case $t in *.d | *"*") continue ;; esac
  check "tests/c/linux ${t##*/} x86_64" "$t"
done

echo "test-trixie: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
