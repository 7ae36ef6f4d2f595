#!/usr/bin/env bash
# Boots the qemu arm64 board that build.sh assembled:
#   boards/qemu-arm64/boot.sh [EXTRA.cpio...] [-- QEMU ARGS...]
# The console (the PL011, ttyAMA0) is this terminal (qemu -nographic: Ctrl-A x
# quits); the camera's link is a virtio serial port (named link in the guest) that
# qemu shows as a host pty, named on its line "char device redirected to
# /dev/pts/N (label link)": `dotcal info --port /dev/pts/N`. A second one,
# label ctl, is a shell in the guest (tests drive the board with it). Ports,
# not virtio consoles: a console's output (hvc) can stall in the guest until
# the next input arrives, which a request-and-answer protocol never survives. EXTRA.cpio
# archives (a test's frames, virtual.yaml, /etc/board.d/*.sh) are laid over
# base.cpio and board.cpio: the kernel unpacks concatenated archives in turn.
# Environment: BOARD_OUT (default build/board-arm64), BOARD_APPEND (more
# kernel arguments).
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
out=${BOARD_OUT:-$here/build/board-arm64}
extra=()
while [ $# -gt 0 ] && [ "$1" != -- ]; do extra+=("$1"); shift; done
[ "${1:-}" = -- ] && shift
for f in "$out/base/vmlinuz" "$out/base/base.cpio" "$out/board.cpio"; do
  [ -f "$f" ] || { echo "boot: $f is missing: make board-arm64" >&2; exit 1; }
done
# One initrd for qemu, deleted at once and handed over by its open descriptor.
initrd=$(mktemp "${TMPDIR:-/tmp}/board-arm64-initrd.XXXXXX")
gpio_sim=()
[ -f "$out/gpio-sim.cpio" ] && gpio_sim=("$out/gpio-sim.cpio") # gpio-sim.sh's module, when built
cat "$out/base/base.cpio" "$out/board.cpio" ${gpio_sim[@]+"${gpio_sim[@]}"} ${extra[@]+"${extra[@]}"} >"$initrd"
exec 9<"$initrd"
rm -f "$initrd"
exec qemu-system-aarch64 -M virt -cpu cortex-a72 -smp 2 -m 1024 -nographic -nic none \
  -kernel "$out/base/vmlinuz" -initrd /dev/fd/9 \
  -append "console=ttyAMA0 rdinit=/init quiet loglevel=3 ${BOARD_APPEND:-}" \
  -device virtio-serial-pci -chardev pty,id=link -device virtserialport,chardev=link,name=link \
  -chardev pty,id=ctl -device virtserialport,chardev=ctl,name=ctl "$@"
