#!/usr/bin/env bash
# Installs what the build needs, and nothing that is already there.
# Usage: scripts/deps.sh host|arm64
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)

sudo_if_needed() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

apt_install() {
  local missing=()
  for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "deps: installing ${missing[*]}"
  sudo_if_needed apt-get update -qq
  sudo_if_needed env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

host_packages=(build-essential pkg-config cmake ninja-build libeigen3-dev libcmocka-dev
  libcamera-dev libgpiod-dev gpiod python3-dev python3-venv clang libclang-rt-14-dev
  postgresql util-linux)  # the storage tests start a throw-away server (initdb, pg_ctl; setpriv under root)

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
  *) echo "usage: $0 host|arm64" >&2; exit 2 ;;
esac
