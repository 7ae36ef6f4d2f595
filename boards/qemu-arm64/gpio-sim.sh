#!/usr/bin/env bash
# Builds gpio-sim for the board's kernel, out of tree, from Debian 13's own
# packages: Debian's arm64 kernels build neither CONFIG_GPIO_SIM nor
# CONFIG_IRQ_SIM, so the module carries irq_sim.c inside it.
#   boards/qemu-arm64/gpio-sim.sh [OUT]     OUT defaults to build/board-arm64
# Sources: drivers/gpio/gpio-sim.c and kernel/irq/irq_sim.c from
# linux-source-6.12 of the kernel's own version; the build files from
# linux-headers-KVER (arm64) and -common, whose scripts are linux-kbuild's
# (amd64 host programs); compiled with the Debian 13 root's
# aarch64-linux-gnu-gcc-14 (the compiler the kernel was built with).
# Result: OUT/gpio-sim.cpio, usr/lib/modules/KVER/extra/gpio-sim.ko for
# boot.sh to lay over the board. Cached: remade when its inputs change.
# Environment: TRIXIE_ROOT (default build/root-trixie).
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
board=$here/boards/qemu-arm64
out=$(realpath -m "${1:-$here/build/board-arm64}")
root=${TRIXIE_ROOT:-$here/build/root-trixie}
say() { echo "gpio-sim: $*"; }
die() { echo "gpio-sim: $*" >&2; exit 1; }
# shellcheck source=boards/qemu-arm64/apt.sh
. "$board/apt.sh"

kver=$(sed -n 's/^kernel-version=//p' "$out/base/stamp" 2>/dev/null) || true
[ -n "$kver" ] || die "no board in $out: make board-arm64 first"
work=$out/gpio-sim
stamp="kernel=$kver script=$(sha256sum "$0" | cut -c1-16)"
if [ -f "$out/gpio-sim.cpio" ] && [ "$(cat "$work/stamp" 2>/dev/null)" = "$stamp" ]; then
  say "reusing $out/gpio-sim.cpio ($kver)"
  exit 0
fi
mkdir -p "$work/debs"
board_apt "$work/apt" arm64 amd64
pkgver=$(apt-cache "${apt_opts[@]}" show "linux-image-$kver" | sed -n 's/^Version: //p' | head -n1)
headers_deps=$(apt-cache "${apt_opts[@]}" show "linux-headers-$kver" | sed -n 's/^Depends: //p' | head -n1)
common=$(tr ',' '\n' <<<"$headers_deps" | sed -n 's/^ *\(linux-headers-[^ ]*-common\).*/\1/p' | head -n1)
kbuild=$(tr ',' '\n' <<<"$headers_deps" | sed -n 's/^ *\(linux-kbuild-[^ ]*\).*/\1/p' | head -n1)
[ -n "$pkgver" ] && [ -n "$common" ] && [ -n "$kbuild" ] ||
  die "cannot tell linux-headers-$kver's packages (version '$pkgver', Depends: $headers_deps)"
(cd "$work/debs" && rm -f ./*.deb && apt-get "${apt_opts[@]}" download -q "linux-source-6.12=$pkgver" \
  "linux-headers-$kver:arm64=$pkgver" "$common=$pkgver" "$kbuild:amd64=$pkgver" >/dev/null) ||
  die "could not download linux-source-6.12, linux-headers-$kver, $common, $kbuild ($pkgver)"

tree=$work/tree
rm -rf "$tree" "$work/mod"
mkdir -p "$tree" "$work/mod"
for deb in "$work"/debs/linux-headers-*.deb "$work"/debs/linux-kbuild-*.deb; do dpkg-deb -x "$deb" "$tree"; done
dpkg-deb --fsys-tarfile "$work"/debs/linux-source-6.12_*.deb | tar -xO ./usr/src/linux-source-6.12.tar.xz |
  tar -xJ -C "$work/mod" --strip-components=3 linux-source-6.12/drivers/gpio/gpio-sim.c linux-source-6.12/kernel/irq/irq_sim.c ||
  die "linux-source-6.12 ($pkgver) lacks drivers/gpio/gpio-sim.c or kernel/irq/irq_sim.c"
mv "$work/mod/gpio-sim.c" "$work/mod/gpio-sim-main.c" # the module keeps gpio-sim's name
# irq_sim.c, built in, calls handle_simple_irq(irq_to_desc(irq)); a module
# cannot (irq_to_desc is not exported). generic_handle_irq(irq) looks up the
# same descriptor and runs its handler, which irq_sim sets to handle_simple_irq.
grep -q 'handle_simple_irq(irq_to_desc(irqnum));' "$work/mod/irq_sim.c" ||
  die "irq_sim.c ($pkgver) no longer calls handle_simple_irq(irq_to_desc(irqnum)): see the patch here"
sed -i 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' "$work/mod/irq_sim.c"
printf '%s\n' "# gpio-sim with the irq_sim it needs, which this kernel does not build in" \
  "obj-m := gpio-sim.o" "gpio-sim-y := gpio-sim-main.o irq_sim.o" >"$work/mod/Kbuild"

inside() { echo "/src/${1#"$here"/}"; }
# The arm64 headers' Makefile includes the -common one by its installed path:
# point it where the tree is, as the root sees it.
sed -i "s|/usr/src/linux-headers-|$(inside "$tree")/usr/src/linux-headers-|g" "$tree/usr/src/linux-headers-$kver/Makefile"
kdir=$(inside "$tree/usr/src/linux-headers-$kver")
# No BTF for the module: that needs pahole (dwarves), and nothing here reads it.
"$here/scripts/in-root.sh" "$root" make -C "$kdir" M="$(inside "$work/mod")" CONFIG_DEBUG_INFO_BTF_MODULES= modules >"$work/build.log" 2>&1 ||
  { tail -n 20 "$work/build.log" >&2; die "the module did not build (log: $work/build.log)"; }
ko=$work/mod/gpio-sim.ko
modinfo -F vermagic "$ko" | grep -q "^$kver " || die "$ko is not for $kver: $(modinfo -F vermagic "$ko")"
c=$work/cpio
rm -rf "$c"
mkdir -p "$c/usr/lib/modules/$kver/extra"
cp "$ko" "$c/usr/lib/modules/$kver/extra/"
(cd "$c" && find . -mindepth 1 | LC_ALL=C sort | cpio -o -H newc --quiet -R 0:0) >"$out/gpio-sim.cpio"
rm -rf "$c" "$tree"
echo "$stamp" >"$work/stamp"
say "built $out/gpio-sim.cpio: gpio-sim.ko for $kver ($(modinfo -F vermagic "$ko"))"
