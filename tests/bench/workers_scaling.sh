#!/usr/bin/env bash
# Training throughput against the number of worker sets, side by side in one run: for each mode
# and each N given, deploy/train.sh --workers N (multi-process: every service its own process,
# over DDS), netns-hosts (the same, worker i on a network-namespace host of its own and the
# learner with the discovery server on another, over UDP; needs root) or
# `spikeservo train --in-process --workers N` (one process, a thread per worker),
# camera in the loop, DAgger 0.5 from episode 0, the same plan for each. Prints a markdown table:
# mode, N, episodes trained, control steps, wall time (from start to end, for multi-process with
# services up and down), training time (the learner's, from its first request to its last
# episode), control steps/s over the training time, and the speed-up over the first row.
#
#   tests/bench/workers_scaling.sh [--episodes E] [--steps S] [--workers "1 2 4"]
#                                  [--modes "multi-process in-process"] [--out FILE]
#
# Not a test: it trains E episodes once per N (the paper's scale is --episodes 1000 --steps 600,
# with the curriculum: pass --steps 0 for it).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/../../deploy/lib.sh"
episodes=100 steps=200 counts="1 2 4" modes="multi-process in-process" out=
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --workers) counts=$2; shift 2 ;;
    --modes) modes=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done
base=$(mktemp -d /tmp/spikeservo-workers-bench-XXXXXX)
curriculum=()
[ "$steps" = 0 ] || curriculum=(--set "curriculum.start_steps=$steps" --set "curriculum.end_steps=$steps")
rows=() first_rate=
for mode in $modes; do
for n in $counts; do
  dir=$base/$mode-n$n
  start=$(date +%s.%N)
  case "$mode" in
    multi-process)
      SPIKESERVO_DOMAIN=${SPIKESERVO_DOMAIN:-77} bash "$root/deploy/train.sh" --workers "$n" --episodes "$episodes" \
        --dagger 0.5 --run-dir "$dir" -- "${curriculum[@]}" >"$dir.out" 2>&1 || { cat "$dir.out" >&2; die "training with $n workers failed"; }
      learner_log=$dir/snn_learner.log ;;
    netns-hosts)
      [ "$(id -u)" -eq 0 ] || die "netns-hosts needs root"
      [ "$n" -ge 2 ] || die "netns-hosts places whole workers: give it 2 or more"
      hosts=(h0)
      for ((i = 1; i <= n; i++)); do hosts+=("h$i"); done
      bash "$root/deploy/netns.sh" up ssbench "${hosts[@]}" >/dev/null
      place=(SPIKESERVO_DDS_PROFILE=spikeservo_discovery_client SPIKESERVO_DISCOVERY_SERVER=10.231.0.1:11811
             SPIKESERVO_PLACE_DISCOVERY=ssbench-h0 SPIKESERVO_PLACE_CLI=ssbench-h0)
      for ((i = 1; i <= n; i++)); do place+=("SPIKESERVO_PLACE_W$i=ssbench-h$i"); done
      rc=0
      ip netns exec ssbench-h0 env "${place[@]}" SPIKESERVO_DOMAIN=${SPIKESERVO_DOMAIN:-77} bash "$root/deploy/train.sh" \
        --workers "$n" --episodes "$episodes" --dagger 0.5 --run-dir "$dir" -- "${curriculum[@]}" >"$dir.out" 2>&1 || rc=$?
      bash "$root/deploy/netns.sh" down ssbench
      [ $rc -eq 0 ] || { cat "$dir.out" >&2; die "training with $n workers on namespace hosts failed"; }
      learner_log=$dir/snn_learner.log ;;
    in-process)
      "$build_dir/bin/spikeservo" train --in-process --workers "$n" --episodes "$episodes" --dagger 0.5 \
        --run-dir "$dir" "${curriculum[@]}" >"$dir.out" 2>"$dir.err" || { cat "$dir.err" >&2; die "in-process training with $n workers failed"; }
      learner_log=$dir.err ;;
    *) die "unknown mode $mode (multi-process, netns-hosts, in-process)" ;;
  esac
  end=$(date +%s.%N)
  row=$(python3 - "$dir/train_log.jsonl" "$learner_log" "$start" "$end" "$n" "${first_rate:-0}" <<'PY'
import json, re, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
steps = sum(r["steps_completed"] for r in rows)
wall = float(sys.argv[4]) - float(sys.argv[3])
m = re.search(r"attempts dropped\) in ([0-9.]+) s", open(sys.argv[2]).read())
train = float(m.group(1)) if m else wall
rate = steps / train
first = float(sys.argv[6]) or rate
print(f"{sys.argv[5]} {len([r for r in rows if r['trained']])} {steps} {wall:.0f} {train:.1f} {rate:.0f} {rate / first:.2f}")
PY
)
  read -r _ trained total wall train rate speedup <<<"$row"
  [ -n "$first_rate" ] || first_rate=$rate
  rows+=("| $mode | $n | $trained | $total | $wall s | $train s | $rate | ${speedup}x |")
  echo "workers_scaling: $mode N=$n: $rate control steps/s" >&2
done
done
{
  echo "Machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo); $(date -u +%Y-%m-%dT%H:%MZ); $episodes episodes of ${steps/#0/curriculum} steps"
  echo
  echo "| mode | workers | episodes trained | control steps | wall time | training time | control steps/s (training) | speed-up |"
  echo "|---|---|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
} | tee ${out:+"$out"}
rm -rf "$base"
