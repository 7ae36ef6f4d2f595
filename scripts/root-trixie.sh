#!/usr/bin/env bash
# Makes (or reuses) a minimal Debian 13 (trixie) root for the camera's tests on
# Debian 13's libraries: libcamera 0.4, libgpiod 2, gcc 14, and the aarch64
# cross compiler with Debian's arm64 -dev packages beside it (multiarch).
#   scripts/root-trixie.sh [ROOT]          ROOT defaults to build/root-trixie
# Environment:
#   TRIXIE_MIRROR   the Debian archive to fetch from; by default the one this
#                   machine's own apt sources name (its sources are only read)
# The root records a hash of its recipe (suite and package lists) in
# /etc/dotcal-root; a second run with the same recipe reuses it, a changed
# recipe builds a new one beside it and swaps it in. Needs root: run through
# sudo otherwise (it re-runs itself so). scripts/in-root.sh runs commands in it.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
root=$(realpath -m "${1:-$here/build/root-trixie}")
suite=trixie

# What the root holds, and why. Changing either list rebuilds the root.
native_packages=(build-essential pkg-config file binutils
  libcamera-dev libcamera-tools libgpiod-dev gpiod libcmocka-dev
  python3-minimal  # mk/c.mk's run-tests first checks the flag mirror (mk/check_flags.py)
  gcc-aarch64-linux-gnu g++-aarch64-linux-gnu)
arm64_packages=(libgpiod-dev:arm64 libcmocka-dev:arm64)
# Debian 13's libcamera-dev is not Multi-Arch: same (its generated headers
# differ: arm64's declare the Raspberry Pi vendor controls), so apt cannot
# hold its amd64 and arm64 builds side by side. The arm64 library comes
# through apt (libcamera0.N:arm64, the version libcamera-dev names);
# libcamera-dev:arm64 is unpacked beside the amd64 one the multiarch way:
# its .so links and .pc files into /usr/lib/aarch64-linux-gnu, its headers
# into /usr/include/aarch64-linux-gnu, where its .pc files then point.
arm64_unpacked=(libcamera-dev)
recipe_version=1 # raise when the steps below change what a root contains

say() { echo "root-trixie: $*"; }
die() { echo "root-trixie: $*" >&2; exit 1; }

if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || die "needs root (debootstrap, chroot, mounts) and sudo is missing: run it as root"
  exec sudo --preserve-env=TRIXIE_MIRROR "$0" "$root"
fi

recipe=$(printf '%s\n' "suite=$suite" "version=$recipe_version" "native=${native_packages[*]}" "arm64=${arm64_packages[*]}" \
  "arm64-unpacked=${arm64_unpacked[*]}")
recipe_hash=$(sha256sum <<<"$recipe" | cut -d' ' -f1)
stamp=etc/dotcal-root

mkdir -p "$(dirname "$root")"
# One builder at a time; scripts/in-root.sh holds the lock shared while a
# command runs, so a rebuild never pulls a root from under a running test.
exec 9>"$root.lock"
flock 9

if [ -f "$root/$stamp" ] && grep -qx "recipe=$recipe_hash" "$root/$stamp"; then
  say "reusing $root ($(grep -E '^(libcamera|libgpiod|gcc)=' "$root/$stamp" | tr '\n' ' '))"
  exit 0
fi

command -v debootstrap >/dev/null || die "debootstrap is missing: run scripts/deps.sh trixie (or apt-get install debootstrap)"
keyring=/usr/share/keyrings/debian-archive-keyring.gpg
[ -r "$keyring" ] || die "$keyring is missing: run scripts/deps.sh trixie (or apt-get install debian-archive-keyring)"

# The Debian archive this machine already uses (read only; TRIXIE_MIRROR overrides it).
mirror=$("$here/scripts/debian-mirror.sh") || die "no Debian archive to build the root from: set TRIXIE_MIRROR"

# Removes a root, first taking off anything still mounted inside it (a
# command killed before its namespace went away, a chroot made by hand):
# rm must never walk into a bound /dev or source tree.
remove_root() {
  local dir=$1 m
  [ -e "$dir" ] || return 0
  while read -r m; do
    umount -l "$m" 2>/dev/null || true
  done < <(findmnt -rn -o TARGET | awk -v d="$dir" 'index($0, d "/") == 1' | sort -r)
  if findmnt -rn -o TARGET | awk -v d="$dir" 'index($0, d "/") == 1 { found = 1 } END { exit !found }'; then
    die "$dir still has mounts inside; not removing it"
  fi
  rm -rf --one-file-system "$dir"
}

new=$root.new
log=$root.log
remove_root "$new"
start=$SECONDS
say "debootstrap --variant=minbase $suite into $new from $mirror (log: $log)"
if ! debootstrap --variant=minbase --merged-usr --keyring="$keyring" "$suite" "$new" "$mirror" >"$log" 2>&1; then
  grep -E "^(E|W): |Couldn't|Failed|[Uu]nable" "$log" | tail -n 5 >&2 || true
  die "debootstrap of $suite from $mirror failed (full log: $log)"
fi
say "base system in $((SECONDS - start)) s"

# The root's apt reads the same archive; recommends stay out so it stays small.
rm -f "$new/etc/apt/sources.list"
cat >"$new/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: $suite
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
printf 'APT::Install-Recommends "false";\nAPT::Install-Suggests "false";\nAcquire::Languages "none";\n' \
  >"$new/etc/apt/apt.conf.d/90dotcal"
# No service starts inside the root.
printf '#!/bin/sh\nexit 101\n' >"$new/usr/sbin/policy-rc.d" && chmod 755 "$new/usr/sbin/policy-rc.d"
mkdir -p "$new/src"
touch "$new/etc/resolv.conf"

in_new() { "$here/scripts/in-root.sh" --as-root "$new" "$@" >>"$log" 2>&1; }
in_new dpkg --add-architecture arm64
if ! in_new env DEBIAN_FRONTEND=noninteractive apt-get update -q; then
  grep -E "^(E|W|Err):" "$log" | tail -n 5 >&2 || true
  die "apt-get update in the root failed (full log: $log)"
fi
all_packages=("${native_packages[@]}" "${arm64_packages[@]}")
in_new env DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${all_packages[@]}" ||
  grep -E "^E:" "$log" | tail -n 5 >&2 || true
missing=()
for p in "${all_packages[@]}"; do
  chroot "$new" dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -ne 0 ]; then
  # apt installs all or nothing: name the packages the archive lacks, if any.
  unknown=()
  for p in "${missing[@]}"; do
    chroot "$new" apt-cache show "$p" >/dev/null 2>&1 || unknown+=("$p")
  done
  [ ${#unknown[@]} -eq 0 ] || die "$suite at $mirror has no ${unknown[*]}; nothing installed (full log: $log)"
  die "could not get ${missing[*]} from $mirror ($suite): apt's errors above, full log: $log"
fi

# ARCH:arm64's side of a -dev package apt cannot co-install (see arm64_unpacked).
unpack_arm64_dev() {
  local dev=$1 lib
  lib=$(chroot "$new" dpkg-query -W -f='${Depends}' "$dev" | tr ',' '\n' | sed -n 's/^ *\(lib[^ ]*\) (= \([^)]*\)).*/\1=\2/p' | head -n1)
  [ -n "$lib" ] || die "$dev names no library of its own version (Depends: $(chroot "$new" dpkg-query -W -f='${Depends}' "$dev"))"
  in_new env DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${lib%%=*}:arm64=${lib#*=}" ||
    die "could not get ${lib%%=*}:arm64 (${lib#*=}) from $mirror; full log: $log"
  in_new sh -ec "rm -rf /tmp/dev-arm64 && mkdir -p /tmp/dev-arm64 && chown _apt /tmp/dev-arm64 && cd /tmp/dev-arm64 &&
    apt-get download -q '$dev:arm64=${lib#*=}' && dpkg-deb -x ./*.deb x" ||
    die "could not get $dev:arm64 (${lib#*=}) from $mirror; full log: $log"
  local x=$new/tmp/dev-arm64/x pc
  [ -d "$x/usr/lib/aarch64-linux-gnu/pkgconfig" ] && [ -d "$x/usr/include" ] ||
    die "$dev:arm64 holds no /usr/lib/aarch64-linux-gnu/pkgconfig or /usr/include"
  mkdir -p "$new/usr/include/aarch64-linux-gnu"
  cp -a "$x/usr/include/." "$new/usr/include/aarch64-linux-gnu/"
  for pc in "$x"/usr/lib/aarch64-linux-gnu/pkgconfig/*.pc; do
    grep -qx 'includedir=${prefix}/include' "$pc" || die "$dev:arm64's $(basename "$pc") has an includedir this script does not know"
    sed -i 's|^includedir=${prefix}/include$|includedir=${prefix}/include/aarch64-linux-gnu|' "$pc"
  done
  cp -a "$x/usr/lib/aarch64-linux-gnu/." "$new/usr/lib/aarch64-linux-gnu/"
  rm -rf "$new/tmp/dev-arm64"
}
for p in "${arm64_unpacked[@]}"; do unpack_arm64_dev "$p"; done
in_new apt-get clean
rm -rf "$new/var/lib/apt/lists/"* # apt-get update inside brings them back when needed

version() { chroot "$new" dpkg-query -W -f='${Version}' "$1"; }
{
  echo "recipe=$recipe_hash"
  echo "libcamera=$(chroot "$new" pkg-config --modversion libcamera)"
  echo "libgpiod=$(chroot "$new" pkg-config --modversion libgpiod)"
  echo "gcc=$(chroot "$new" gcc -dumpfullversion)"
  echo "cross-gcc=$(version gcc-aarch64-linux-gnu)"
  echo "$recipe"
} >"$new/$stamp"

remove_root "$root"
mv "$new" "$root"
rm -f "$new.lock"
say "built $root in $((SECONDS - start)) s, $(du -sh --one-file-system "$root" | cut -f1): $(grep -E '^(libcamera|libgpiod|gcc)=' "$root/$stamp" | tr '\n' ' ')"
