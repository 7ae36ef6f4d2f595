#!/usr/bin/env bash
# Runs one command inside a root made by scripts/root-trixie.sh, with the
# source tree at /src (the command starts in the folder matching the caller's,
# or /src), and the machine's /proc, /dev (with /dev/pts, so a pty opened
# outside reaches a program inside), /sys and resolv.conf.
#   scripts/in-root.sh [--as-root] ROOT CMD [ARG...]
# The command runs as the caller (under sudo: the user who ran sudo), so what
# it builds in the tree is theirs; --as-root runs it as root (installing).
# Environment: DOTCAL_SRC, the tree bound at /src (default: this checkout).
# The mounts live in a mount namespace of this command alone: two commands
# run side by side without seeing each other's mounts, and a command killed
# outright leaves no mount behind (the namespace goes with its last process);
# on a normal exit or a failure they are unmounted on the way out anyway.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
die() { echo "in-root: $*" >&2; exit 1; }

as_root=0
if [ "${1:-}" = --as-root ]; then as_root=1; shift; fi
[ $# -ge 2 ] || die "usage: $0 [--as-root] ROOT CMD [ARG...]"
root=$(realpath -m "$1")
shift
[ -x "$root/usr/bin/env" ] || die "$root is not a root: make root-trixie (or scripts/root-trixie.sh $root) first"
src=$(realpath "${DOTCAL_SRC:-$here}")

if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || die "needs root (chroot, mounts) and sudo is missing"
  args=("$root" "$@")
  [ $as_root -eq 1 ] && args=(--as-root "${args[@]}")
  exec sudo --preserve-env=DOTCAL_SRC,TERM DOTCAL_CWD="$PWD" "$0" "${args[@]}"
fi

if [ "${DOTCAL_IN_NAMESPACE:-}" != "$root" ]; then
  # A rebuild of the root (root-trixie.sh holds this lock alone) waits for
  # running commands, and they for it; the command itself does not keep it.
  exec 8>>"$root.lock"
  flock -s 8
  args=("$root" "$@")
  [ $as_root -eq 1 ] && args=(--as-root "${args[@]}")
  DOTCAL_IN_NAMESPACE=$root DOTCAL_CWD=${DOTCAL_CWD:-$PWD} \
    unshare --mount --propagation private -- "$0" "${args[@]}" 8>&-
  exit
fi

# In the namespace from here on.
mounted=()
cleanup() {
  local i
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do
    umount -R "${mounted[i]}" 2>/dev/null || umount -l "${mounted[i]}" 2>/dev/null || true
  done
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
bind() { # bind SOURCE TARGET [MOUNT OPTIONS...]
  local from=$1 to=$root$2
  shift 2
  [ -d "$to" ] || [ -f "$to" ] || mkdir -p "$to"
  mount "$@" "$from" "$to" || die "could not mount $from at $to"
  mounted+=("$to")
}
bind "$src" /src --bind
bind proc /proc -t proc
bind /dev /dev --rbind
bind /sys /sys --rbind
if [ -f /etc/resolv.conf ] && [ -f "$root/etc/resolv.conf" ] && [ ! -L "$root/etc/resolv.conf" ]; then
  bind /etc/resolv.conf /etc/resolv.conf --bind
fi

# The caller's folder, if it lies in the tree, seen from inside.
cwd=$(realpath -m "${DOTCAL_CWD:-$PWD}")
case "$cwd/" in
  "$src"/*) inner_cwd=/src${cwd#"$src"} ;;
  *) inner_cwd=/src ;;
esac

user=()
home=/root
if [ $as_root -eq 0 ] && [ -n "${SUDO_UID:-}" ] && [ "${SUDO_UID}" != 0 ]; then
  user=(--userspec="$SUDO_UID:${SUDO_GID:-$SUDO_UID}" --groups="${SUDO_GID:-$SUDO_UID}")
  home=/tmp
fi
status=0
chroot "${user[@]}" "$root" /usr/bin/env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
  HOME="$home" TERM="${TERM:-dumb}" LANG=C.UTF-8 \
  /bin/sh -c 'cd "$0" && exec "$@"' "$inner_cwd" "$@" || status=$?
exit $status
