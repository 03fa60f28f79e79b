#!/usr/bin/env bash
# Trains the SNN by imitation of the expert over DDS (seed paper Algorithm 1), camera in the loop.
# Starts physics (waiting for the camera each step), camera, expert and snn_inference, each its
# own process; runs snn_learner in the foreground with a progress line; stops everything at the
# end, on failure and on Ctrl-C. Leaves D/checkpoints/latest.safetensors (the trained weights,
# for snn_inference --weights) and D/train_log.jsonl (one line per episode).
#
#   deploy/train.sh [--episodes N] [--dagger BETA] [--workers N] [--run-dir D] [--resume] [-- LEARNER_ARGS...]
#
# --workers N: N worker sets (physics, camera, expert, snn_inference in namespaces w1..wN, logs
# in D/w1..D/wN) feed the one learner; results depend on N, not on timing (docs/training.md).
#
# Default run dir: run/train. Killed or stopped, `deploy/train.sh --resume --run-dir D` continues
# from the last checkpoint. The DDS domain is $SPIKESERVO_DOMAIN (default 0).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"

learner_args=()
workers=1
train_dir=$root/run/train
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) learner_args+=(--episodes "$2"); shift 2 ;;
    --dagger) learner_args+=(--dagger "$2"); shift 2 ;;
    --workers) workers=${2:-}; shift 2 ;;
    --run-dir) train_dir=$2; shift 2 ;;
    --resume) learner_args+=(--resume); shift ;;
    --) shift; learner_args+=("$@"); break ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done
[[ "$workers" =~ ^[1-8]$ ]] || die "--workers takes a count from 1 to 8, not '$workers'"
learner_args+=(--workers "$workers")
for svc in "${all_services[@]}"; do
  [ -x "$build_dir/bin/spikeservo_$svc" ] || die "$build_dir/bin/spikeservo_$svc is not built (run deploy/build.sh)"
done
mkdir -p "$train_dir"
train_dir=$(cd "$train_dir" && pwd)
# Services log and keep pid files in the training run directory.
run_dir=$train_dir
export SPIKESERVO_RUN_DIR=$train_dir

learner_pid=
cleanup() {
  [ -n "$learner_pid" ] && kill -TERM "$learner_pid" 2>/dev/null && wait "$learner_pid" 2>/dev/null
  bash "$here/down.sh" --run-dir "$train_dir" >/dev/null 2>&1 || true
}
trap cleanup EXIT
# The learner runs in the background so that a signal reaches this script at once; cleanup then
# stops the learner (it keeps its last checkpoint) and the services.
trap 'exit 130' INT
trap 'exit 143' TERM

SPIKESERVO_ARGS_PHYSICS="--set lockstep.await_features=true ${SPIKESERVO_ARGS_PHYSICS:-}" \
  bash "$here/up.sh" --run-dir "$train_dir" --workers "$workers" physics camera expert snn_inference

say "training (log: $train_dir/snn_learner.log)"
t0=$(date +%s)
"$build_dir/bin/spikeservo_snn_learner" --run-dir "$train_dir" "${learner_args[@]}" 2>"$train_dir/snn_learner.log" &
learner_pid=$!
rc=0
wait "$learner_pid" || rc=$?
learner_pid=
if [ $rc -ne 0 ]; then
  echo "--- $train_dir/snn_learner.log (last lines)" >&2
  tail -n 20 "$train_dir/snn_learner.log" >&2
  echo "train.sh: snn_learner failed (exit $rc)" >&2
  exit "$rc"
fi
python3 - "$train_dir/train_log.jsonl" "$(( $(date +%s) - t0 ))" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
trained = [r for r in rows if r["trained"]]
t = {k: sum(r["time_s"][k] for r in rows) for k in ("episode", "physics", "camera", "train")}
steps = sum(r["steps_completed"] for r in rows)
wall = float(sys.argv[2])
print(f"\ntrained {len(trained)} episodes ({len(rows) - len(trained)} attempts dropped), {steps} control steps in {wall:.0f} s")
if trained:
    last = trained[-max(1, len(trained) // 10):]
    print(f"  loss (last 10%)   {sum(r['loss']['total'] for r in last) / len(last):.4f}"
          f"   mean rate {sum(r['mean_rate'] for r in last) / len(last):.3f}")
other = t["episode"] - t["physics"] - t["camera"]
print(f"  time split        physics {t['physics']:.0f} s, camera {t['camera']:.0f} s, "
      f"DDS + expert + waits {other:.0f} s, learning {t['train']:.0f} s")
PY
say "weights: $train_dir/checkpoints/latest.safetensors   log: $train_dir/train_log.jsonl"
