#!/usr/bin/env bash
# Runs the timing-sensitive test modules RUNS times in a row (default 20)
# while busy loops keep the cores loaded (BUSY of them, default 2): a test
# that only passes on an idle machine fails here. Stops at the first failed
# run (KEEP_GOING=1 runs them all). The busy loops end with the script,
# however it ends.
# Usage: scripts/stress-tests.sh [RUNS] [TEST_FILE ...]   (after make build)
set -euo pipefail
cd "$(dirname "$0")/.."

runs=${1:-20}
[ $# -gt 0 ] && shift
modules=("$@")
if [ ${#modules[@]} -eq 0 ]; then
  modules=(
    tests/py/test_emu_stream.py tests/py/test_dotcamd.py tests/py/test_dotcamd_board.py
    tests/py/test_interrupt.py tests/py/test_link_faults.py tests/py/test_emu_live.py
    tests/py/test_multi_camera.py tests/py/test_live_average.py tests/py/test_cli_calibrate_port.py
    tests/py/test_verify.py tests/py/test_verify_log.py tests/py/test_write_protect.py
    tests/py/test_emu_store.py tests/py/test_emu_measure.py tests/py/test_station_key.py
    tests/py/test_emu_coded_live.py tests/py/test_preview.py tests/py/test_plant_restore.py
    tests/py/test_plant_several.py tests/py/test_plant_offline.py
    tests/py/test_station_ui.py tests/py/test_station_guard.py tests/py/test_station_coded.py
  )
fi
busy_count=${BUSY:-2}
py=.venv/bin/python
case "$runs" in '' | *[!0-9]*) echo "usage: $0 [RUNS] [TEST_FILE ...]" >&2; exit 2 ;; esac
[ -x "$py" ] || { echo "stress-tests: $py is missing: run make build" >&2; exit 2; }

busy=()
stop_busy() {
  for pid in "${busy[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${busy[@]}"; do wait "$pid" 2>/dev/null || true; done
  busy=()
}
trap stop_busy EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
for _ in $(seq "$busy_count"); do
  (while :; do :; done) &
  busy+=("$!")
done
echo "stress-tests: ${#modules[@]} test files, $runs runs, $busy_count busy loops (pids ${busy[*]})"

start=$SECONDS
passed=0
failed=()
for run in $(seq "$runs"); do
  t0=$SECONDS
  if "$py" -m pytest -q -p no:cacheprovider "${modules[@]}"; then
    passed=$((passed + 1))
    echo "stress-tests: run $run/$runs passed in $((SECONDS - t0)) s"
  else
    failed+=("$run")
    echo "stress-tests: run $run/$runs FAILED after $((SECONDS - t0)) s"
    [ "${KEEP_GOING:-0}" = 1 ] || break
  fi
done
total=$((SECONDS - start))
echo "stress-tests: $passed of $runs runs passed with $busy_count busy loops, $total s in all${failed[*]:+; failed: run ${failed[*]}}"
[ ${#failed[@]} -eq 0 ] && [ "$passed" -eq "$runs" ]
