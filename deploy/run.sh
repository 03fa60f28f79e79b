#!/usr/bin/env bash
# The main job, end to end on a fresh Debian 12 machine: install what is missing, build, train the
# SNN by imitation of the expert over DDS (camera in the loop), evaluate it against the expert
# from held-out initial poses, draw the report, stop the services, print the summary.
#
#   deploy/run.sh [--quick | --smoke] [--paper] [--episodes N] [--poses N] [--steps N] [--seed S] [--seeds K]
#                 [--workers N] [--run-dir D]
#
#   default   the paper's 1,000-episode curriculum with the project's recipe (DAgger beta 0.8 from
#             episode 300; the output stages, readout bound and command limit, synaptic time
#             constant, primed start, learning rate and loss weights of deploy/config): 50 poses x
#             600 steps (~15 min)
#   --quick   150 episodes (DAgger from 50), 10 poses (a few minutes)
#   --smoke   4 short episodes, 1 pose of 100 steps: checks the whole chain (CI runs it, < 2 min)
#   --seeds K  train and evaluate K training seeds, S to S + K - 1, on the same held-out poses, and
#             print their spread as a second table (D/seeds.md); the report is the first seed's
#   --workers N  train with N worker sets (deploy/train.sh --workers; default 1, docs/benchmarks.md)
#   --paper   the seed paper's Algorithm 1 as written: no DAgger, the memoryless readout, its LIF
#             constants from rest, its loss weights (docs/results.md: it does not stop at the target)
#
# SPIKESERVO_SKIP_SETUP_BUILD=1 skips steps 1 and 2 (the test suite sets it; the build must exist).
#
# Leaves D/train/ (checkpoints, train_log.jsonl, service logs) and D/eval/ (runs/, frames/,
# summary.json, summary.md, figures/, report.html); with --seeds K also D/seed<S>/{train,eval}/ for
# the other seeds and D/seeds.md, D/seeds.json. Default D: run/main-<date>-<time>.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
episodes=1000 dagger_from=300 poses=50 steps=600 seed=1 seeds=1 mode=full paper_model=()
learner_extra=()
dagger=0.8
workers=1
dir=
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) mode=quick; episodes=150; dagger_from=50; poses=10; shift ;;
    --smoke) mode=smoke; episodes=4; dagger_from=2; poses=1; steps=100
             learner_extra+=(--set curriculum.start_steps=40 --set curriculum.end_steps=60); shift ;;
    --episodes) episodes=$2; shift 2 ;;
    --poses) poses=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --workers) workers=$2; shift 2 ;;
    --paper) dagger=0
             # What deploy/config changes from the paper, set back: model keys for the learner,
             # snn_inference and evaluate alike, loss keys for the learner.
             paper_model=(model.output_decay=0 model.output_stages=1 model.internal_steps=8
                          'model.v_max_mps=[0.35,0.35,0.25]' 'model.command_limit_mps=[0,0,0]'
                          model.tau_syn_inv_per_s=5 model.prime_steps=0)
             for kv in loss.rate_penalty=episode loss.rate_high=0.18 loss.jerk_weight=0.02 loss.rate_weight=0.01 \
                       optimiser.lr=1e-4 optimiser.lr_decay_episodes=0; do
               learner_extra+=(--set "snn.training.$kv")
             done
             shift ;;
    --run-dir) dir=$2; shift 2 ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "run.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
source "$here/lib.sh"
[[ "$seed" =~ ^[0-9]+$ ]] || die "--seed takes a whole number, not '$seed'"
[[ "$seeds" =~ ^[0-9]+$ ]] && [ "$((10#$seeds))" -ge 1 ] || die "--seeds takes a whole number >= 1, not '$seeds'"
seed=$((10#$seed)) seeds=$((10#$seeds))  # decimal, whatever leading zeros it was given
[ -n "$dir" ] || dir=$root/run/main-$(date +%Y%m%d-%H%M%S)
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
weights=$dir/train/checkpoints/latest.safetensors
inference_set=() evaluate_set=()
for kv in ${paper_model[@]+"${paper_model[@]}"}; do
  learner_extra+=(--set "snn.$kv")
  inference_set+=("--set $kv")  # up.sh splits these on white space: no value may hold any
  evaluate_set+=(--inference-set "$kv")
done
export SPIKESERVO_ARGS_SNN_INFERENCE="${inference_set[*]} ${SPIKESERVO_ARGS_SNN_INFERENCE:-}"
recipe="DAgger beta $dagger from episode $dagger_from"
[ "$dagger" = 0 ] && recipe="the paper's Algorithm 1 (behavioural cloning only)"

if [ "${SPIKESERVO_SKIP_SETUP_BUILD:-0}" = 1 ]; then
  # The suite runs this script next to other tests: a build here would relink binaries they run.
  say "1/6 setup and 2/6 build skipped (SPIKESERVO_SKIP_SETUP_BUILD=1)"
  for svc in physics camera expert snn_inference snn_learner; do
    [ -x "$build_dir/bin/spikeservo_$svc" ] || die "$build_dir/bin/spikeservo_$svc is not built (run deploy/build.sh)"
  done
else
  say "1/6 setup (installs missing Debian packages)"
  bash "$here/setup.sh"
  say "2/6 build"
  bash "$here/build.sh"
fi
# Seed `seed` trains into D/train and is evaluated into D/eval with the report; with --seeds K the
# next seeds go to D/seed<S>/, each evaluated on the same held-out poses, and a second table gives
# the seeds' spread.
seed_dir() { if [ "$1" = "$seed" ]; then echo "$dir"; else echo "$dir/seed$1"; fi; }
spread=(--recipe "$(if [ "$dagger" = 0 ]; then echo paper; else echo main; fi)")
for ((s = seed; s < seed + seeds; s++)); do
  d=$(seed_dir "$s")
  of=""; [ "$seeds" -gt 1 ] && of=" (training seed $s, $((s - seed + 1)) of $seeds)"
  mkdir -p "$d/eval"
  rm -f "$d/status"
  say "3/6 train$of: $episodes episodes ($mode), $recipe, camera in the loop"
  bash "$here/train.sh" --run-dir "$d/train" --episodes "$episodes" --dagger "$dagger" --workers "$workers" -- \
    --set dagger.start_episode="$dagger_from" --set seed="$s" ${learner_extra[@]+"${learner_extra[@]}"}
  say "4/6 start physics, camera, expert and snn_inference flying the trained weights$of"
  trap 'bash "$here/down.sh" --run-dir "$d/eval" >/dev/null 2>&1 || true' EXIT
  SPIKESERVO_ARGS_PHYSICS="--set lockstep.await_features=true ${SPIKESERVO_ARGS_PHYSICS:-}" \
    bash "$here/up.sh" --run-dir "$d/eval" fly-snn --weights "$d/train/checkpoints/latest.safetensors"
  say "5/6 evaluate$of: $poses held-out poses x $steps steps, expert and SNN each alone from the same poses"
  "$build_dir/bin/spikeservo" evaluate --weights "$d/train/checkpoints/latest.safetensors" --poses "$poses" \
    --steps "$steps" --seed $((1000000 + seed)) --out "$d/eval" --log-level warn ${evaluate_set[@]+"${evaluate_set[@]}"} \
    > "$d/eval/summary.txt"
  if [ "$s" = "$seed" ]; then
    say "6/6 report"
    "$build_dir/bin/spikeservo" report "$d/eval" --train-log "$d/train/train_log.jsonl" >/dev/null
  fi
  bash "$here/down.sh" --run-dir "$d/eval" >/dev/null
  trap - EXIT
  echo done > "$d/status"
  spread+=("$s=$d")
done
echo
cat "$dir/eval/summary.md"
echo
if [ "$seeds" -gt 1 ]; then
  echo "Training seeds $seed to $((seed + seeds - 1)), each evaluated on the same $poses held-out poses:"
  echo
  /usr/bin/python3 "$root/deploy/report/seed_spread.py" "$dir/seeds" "${spread[@]}"
  echo
fi
say "report: $dir/eval/report.html   weights: $weights"
