# Sourced by build.sh and gpio-sim.sh: apt with a private configuration,
# state and cache under a folder of build/, for Debian 13 (trixie). This
# machine's own apt sources, lists and dpkg database are never touched.
#   board_apt DIR ARCH...   sets apt_opts (the first ARCH is apt's native one)
#                           and fetches the lists; then apt-get "${apt_opts[@]}" ...
# Needs here (the tree), say and die.
board_apt() {
  local dir=$1 mirror arch
  shift
  local archs=("$@") list
  list=$(IFS=,; echo "${archs[*]}")
  apt_opts=(-o Dir::Etc::SourceList="$dir/sources.list" -o Dir::Etc::SourceParts=/dev/null
    -o Dir::Etc::Preferences=/dev/null -o Dir::Etc::PreferencesParts=/dev/null
    -o Dir::State="$dir/state" -o Dir::State::status="$dir/state/status" -o Dir::Cache="$dir/cache"
    -o APT::Architecture="${archs[0]}" -o APT::Install-Recommends=false
    -o Acquire::Languages=none -o Acquire::IndexTargets::deb::DEP-11::DefaultEnabled=false
    -o Acquire::IndexTargets::deb::DEP-11-icons::DefaultEnabled=false
    -o Acquire::IndexTargets::deb::DEP-11-icons-small::DefaultEnabled=false
    -o Debug::NoLocking=1 -o APT::Sandbox::User=root)
  for arch in "${archs[@]}"; do apt_opts+=(-o APT::Architectures::="$arch"); done
  mirror=$("$here/scripts/debian-mirror.sh") || die "no Debian archive to fetch from: set TRIXIE_MIRROR"
  mkdir -p "$dir/state/lists/partial" "$dir/cache/archives/partial"
  : >"$dir/state/status" # an empty dpkg database: apt resolves every dependency
  echo "deb [arch=$list signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] $mirror trixie main" \
    >"$dir/sources.list"
  say "apt-get update (trixie $list from $mirror)"
  apt-get "${apt_opts[@]}" update -q >"$dir/update.log" 2>&1 ||
    { tail -n 5 "$dir/update.log" >&2; die "apt-get update of trixie $list from $mirror failed"; }
}
