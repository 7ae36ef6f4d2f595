#!/usr/bin/env bash
# Installs what the build needs, and nothing that is already there.
# Usage: scripts/deps.sh host|arm64|trixie|board
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)

sudo_if_needed() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'; }

# Installs what is missing, or stops naming every package it could not
# install: a build must never go on without one and leave a program out.
apt_install() {
  local missing=() still=()
  for pkg in "$@"; do
    installed "$pkg" || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "deps: installing ${missing[*]}"
  if ! { sudo_if_needed apt-get update -qq &&
    sudo_if_needed env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"; }; then
    echo "deps: apt-get could not install ${missing[*]}" >&2
  fi
  for pkg in "${missing[@]}"; do
    installed "$pkg" || still+=("$pkg")
  done
  if [ ${#still[@]} -ne 0 ]; then
    echo "deps: missing ${still[*]}: install them (apt-get install ${still[*]}) and run make again" >&2
    exit 1
  fi
}

host_packages=(build-essential pkg-config cmake ninja-build libeigen3-dev libcmocka-dev
  libcamera-dev libgpiod-dev gpiod python3-dev python3-venv clang libclang-rt-14-dev
  postgresql util-linux  # the storage tests start a throw-away server (initdb, pg_ctl; setpriv under root)
  librsvg2-bin  # rsvg-convert: the printable-board tests rasterise `dotcal target --svg` with it
  chromium)  # the browser station's tests drive it with Playwright (its own browser download is not used)

case "${1:-host}" in
  host)
    apt_install "${host_packages[@]}"
    ;;
  arm64)
    if ! dpkg --print-foreign-architectures | grep -qx arm64; then
      sudo_if_needed dpkg --add-architecture arm64
    fi
    apt_install gcc-aarch64-linux-gnu g++-aarch64-linux-gnu qemu-user libc6-dev-arm64-cross \
      libcmocka-dev:arm64 libcmocka0:arm64 libcamera-dev:arm64 libgpiod-dev:arm64
    ;;
  trixie)
    # scripts/root-trixie.sh: debootstrap makes the Debian 13 root, the keyring
    # (Debian 12's holds Debian 13's key) checks what it fetches, unshare and
    # chroot (util-linux, coreutils) run commands inside it.
    apt_install debootstrap debian-archive-keyring util-linux
    ;;
  board)
    # boards/qemu-arm64: qemu-system-aarch64 boots it (qemu-system-arm), depmod
    # and modprobe pick the kernel's modules (kmod), cpio packs the initramfs,
    # xz unpacks the modules; apt-get and dpkg-deb fetch and unpack the .debs.
    # libyuv0: the live check encodes the virtual camera's JPEGs against the
    # decoder that camera uses (tests/py/virtual_camera.py, libyuv_decode_y).
    apt_install qemu-system-arm kmod cpio xz-utils file libyuv0
    ;;
  *) echo "usage: $0 host|arm64|trixie|board" >&2; exit 2 ;;
esac
