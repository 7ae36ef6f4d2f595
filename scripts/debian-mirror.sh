#!/usr/bin/env bash
# Prints the Debian archive this machine's apt already uses (only read, never
# changed): the first deb822 stanza of /etc/apt/sources.list.d/*.sources, or
# line of sources.list, that serves a release suite (not -security,
# -updates, ...) of Debian; TRIXIE_MIRROR overrides it. Fails saying so when
# there is none. Used by scripts/root-trixie.sh and boards/qemu-arm64/build.sh.
set -euo pipefail
machine_mirror() {
  local f
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -r "$f" ] || continue
    awk 'BEGIN { RS = ""; FS = "\n" }
      {
        uris = ""; suites = ""; types = ""; enabled = "yes"
        for (i = 1; i <= NF; i++) {
          if ($i ~ /^[ \t]*#/) continue
          split($i, kv, ":[ \t]*")
          key = tolower(kv[1]); val = substr($i, length(kv[1]) + 2); sub(/^[ \t]+/, "", val)
          if (key == "uris") uris = val
          else if (key == "suites") suites = val
          else if (key == "types") types = val
          else if (key == "enabled") enabled = tolower(val)
        }
        if (enabled == "no" || types !~ /(^|[ \t])deb([ \t]|$)/) next
        n = split(suites, s, /[ \t]+/)
        for (j = 1; j <= n; j++) if (s[j] ~ /^[a-z]+$/ && uris ~ /debian/) { split(uris, u, /[ \t]+/); print u[1]; exit }
      }' "$f"
  done
  if [ -r /etc/apt/sources.list ]; then
    awk '$1 == "deb" { i = 2; if ($i ~ /^\[/) while ($i !~ /\]$/) i++; if ($i ~ /^\[/ || $i ~ /\]$/) i++;
      if ($(i + 1) ~ /^[a-z]+$/ && $i ~ /debian/) { print $i; exit } }' /etc/apt/sources.list
  fi
}
mirror=${TRIXIE_MIRROR:-$(machine_mirror | head -n1)}
[ -n "$mirror" ] || { echo "found no Debian archive in /etc/apt/sources.list.d/*.sources or /etc/apt/sources.list: set TRIXIE_MIRROR" >&2; exit 1; }
echo "$mirror"
