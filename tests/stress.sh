#!/usr/bin/env bash
# The suite on a loaded machine, repeated: RUNS consecutive runs of deploy/test.sh at its default
# parallelism (one test per core), then OVERSUB runs at ctest -j 4 (twice this machine's cores).
# Not part of CI: it takes RUNS + OVERSUB times the suite's wall time.
#
#   tests/stress.sh [--runs N] [--oversubscribed N] [--out FILE] [ctest arguments...]
#
# Prints a markdown table (run, parallelism, tests, failed, wall time, failed tests) and writes
# it to FILE (default: stress-<date>.md in the build directory). Exit 1 if any run failed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
runs=5 oversub=2 out=
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --oversubscribed) oversub=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) break ;;
  esac
done
[[ "$runs" =~ ^[0-9]+$ && "$oversub" =~ ^[0-9]+$ ]] || { echo "stress.sh: --runs and --oversubscribed take a count" >&2; exit 2; }
source "$here/../deploy/lib.sh"
[ -n "$out" ] || out=$build_dir/stress-$(date +%Y%m%d-%H%M%S).md
logs=$(mktemp -d /tmp/spikeservo-stress-XXXXXX)

rows=() failed_runs=0
one_run() {  # label parallelism command...
  local label=$1 jobs=$2; shift 2
  local log=$logs/$label.log start end rc=0
  start=$(date +%s)
  "$@" >"$log" 2>&1 || rc=$?
  end=$(date +%s)
  local total failed names
  total=$(sed -n 's/.*tests passed, \([0-9]*\) tests failed out of \([0-9]*\).*/\2/p' "$log" | tail -1)
  failed=$(sed -n 's/.*tests passed, \([0-9]*\) tests failed out of \([0-9]*\).*/\1/p' "$log" | tail -1)
  names=$(sed -n '/The following tests FAILED/,$ s/^[[:space:]]*[0-9]* - \([^ ]*\).*/\1/p' "$log" | paste -sd, -)
  [ -n "$total" ] || { total='?'; failed="rc=$rc"; names="no ctest summary: see $log"; }
  [ "$rc" = 0 ] || failed_runs=$((failed_runs + 1))
  rows+=("| $label | $jobs | $total | $failed | $((end - start)) s | ${names:--} |")
  echo "stress: $label: $failed of $total failed in $((end - start)) s (log: $log)" >&2
}

bash "$here/../deploy/setup.sh" >/dev/null
bash "$here/../deploy/build.sh" >/dev/null
for i in $(seq 1 "$runs"); do
  one_run "default-$i" "$(nproc)" bash "$here/../deploy/test.sh" "$@"
done
for i in $(seq 1 "$oversub"); do
  one_run "oversubscribed-$i" 4 bash -c 'cd "$1" && shift && ctest --output-on-failure --timeout 300 -j 4 "$@"' _ "$build_dir" "$@"
done

{
  echo "Machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo), $(uname -r); $(date -u +%Y-%m-%dT%H:%MZ)"
  echo
  echo "| run | ctest -j | tests | failed | wall time | failed tests |"
  echo "|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
} | tee "$out"
echo "stress: table in $out, logs in $logs" >&2
[ "$failed_runs" = 0 ]
