#!/usr/bin/env bash
# Runs each libFuzzer target in build/fuzz/ for a bounded time, merges new
# inputs into tests/fuzz/corpus/<target>/ and prints a table.
#   tests/fuzz/run_fuzz.sh SECONDS TARGET...
# Called by `make fuzz`; exits 1 when any target found a crash, a hang, a
# leak or an out-of-memory (the input is in build/fuzz/artifacts/<target>/).
set -u
seconds=${1:?seconds}
shift
declare -A max_len=([frame]=4096 [wire]=8192 [calib]=8192 [target]=96 [detect]=4102)
declare -A dict=([target]=tests/fuzz/target.dict)
rows=()
found=0
for t in "$@"; do
    exe=build/fuzz/fuzz_$t
    work=build/fuzz/work/$t
    art=build/fuzz/artifacts/$t
    log=build/fuzz/logs/$t.log
    mkdir -p "$work" "$art" build/fuzz/logs tests/fuzz/corpus/$t
    stamp=$(mktemp)
    corpora=("$work" "tests/fuzz/corpus/$t")
    [ -d "tests/fuzz/regressions/$t" ] && corpora+=("tests/fuzz/regressions/$t")
    opts=(-max_len="${max_len[$t]:-4096}" -timeout=10 -rss_limit_mb=2048 -max_total_time="$seconds"
          -print_final_stats=1 -artifact_prefix="$art/")
    [ -n "${dict[$t]:-}" ] && opts+=(-dict="${dict[$t]}")
    echo "fuzz: $t for ${seconds}s (log: $log)"
    start=$(date +%s)
    "$exe" "${opts[@]}" "${corpora[@]}" >"$log" 2>&1
    rc=$?
    took=$(( $(date +%s) - start ))
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    # The committed corpus only gains inputs that reach new edges (hit
    # counts ignored), which keeps it small; build/fuzz/work keeps the rest.
    "$exe" -merge=1 -use_counters=0 -max_len="${max_len[$t]:-4096}" -timeout=10 -rss_limit_mb=2048 \
        "tests/fuzz/corpus/$t" "$work" >>"$log" 2>&1
    files=$(find "tests/fuzz/corpus/$t" -type f | wc -l)
    kbytes=$(( ($(find "tests/fuzz/corpus/$t" -type f -exec cat {} + | wc -c) + 1023) / 1024 ))
    crashes=$(find "$art" -newer "$stamp" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'leak-*' \
        -o -name 'oom-*' -o -name 'slow-unit-*' \) | wc -l)
    rm -f "$stamp"
    [ "$rc" -ne 0 ] && [ "$crashes" -eq 0 ] && crashes="rc=$rc"
    [ "$crashes" != 0 ] && found=1
    rows+=("$(printf '%-8s %8s %12s %8s %8s %8s' "$t" "$took" "${execs:-?}" "$files" "${kbytes}K" "$crashes")")
done
printf '\n%-8s %8s %12s %8s %8s %8s\n' fuzzer seconds executions corpus size crashes
printf '%s\n' "${rows[@]}"
if [ "$found" -ne 0 ]; then
    echo "fuzz: findings are in build/fuzz/artifacts/<target>/ (see build/fuzz/logs/<target>.log)"
    exit 1
fi
