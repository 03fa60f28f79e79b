#!/usr/bin/env bash
# Recipes against training seeds: for each recipe and each seed 1..N, trains with
# `spikeservo train --in-process` and evaluates the result with `spikeservo evaluate --in-process`
# on the same held-out poses, then writes one comparison table, mean ± sd over the seeds that
# finished (OUT/sweep.md and OUT/sweep.json). In process, each run equals the multi-process run
# with the same settings (docs/training.md, "In process").
#
#   deploy/sweep.sh --recipes FILE [--seeds N] [--episodes E] [--poses P] [--steps S]
#                   [--workers W] [--eval-seed S] [--out DIR] [--retry-failed]
#
# FILE has one recipe a line: a name, then KEY=VALUE overrides of the learner's config
# (snn_learner.yaml), and model:KEY=VALUE overrides of the SNN model, applied to the learner
# (snn.model.KEY) and to snn_inference (model.KEY) alike, and physics:KEY=VALUE, camera:KEY=VALUE
# or expert:KEY=VALUE overrides of those services, for training and evaluation alike. '#' starts a
# comment. E.g.
#   main   dagger.beta=0.8 dagger.start_episode=300
#   bc_only  dagger.beta=0 model:output_stages=1 model:output_decay=0
#   paper_floating_marker  dagger.beta=0 model:output_decay=0 physics:board_collides=false
#
# Run again with the same arguments, it resumes: finished runs are kept, an interrupted training
# continues from its checkpoint. A run that fails is reported as failed (OUT/<recipe>/seed<s>/
# status says why) and never averaged in; --retry-failed runs those again (a training that finished
# is kept, and only its evaluation runs again).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"
recipes= seeds=3 episodes=1000 poses=50 steps=600 workers=2 eval_seed=1000001 out= retry=0
while [ $# -gt 0 ]; do
  case "$1" in
    --recipes) recipes=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --poses) poses=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --workers) workers=$2; shift 2 ;;
    --eval-seed) eval_seed=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --retry-failed) retry=1; shift ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done
[ -n "$recipes" ] || die "--recipes FILE is required (see --help)"
[ -f "$recipes" ] || die "--recipes: no file $recipes"
for opt in seeds episodes poses steps eval_seed; do
  [[ "${!opt}" =~ ^[0-9]+$ ]] && [ "${!opt}" -ge 1 ] || die "--${opt/_/-} takes a whole number >= 1, not '${!opt}'"
done
[[ "$workers" =~ ^[1-8]$ ]] || die "--workers takes a count from 1 to 8, not '$workers'"
cli=$build_dir/bin/spikeservo
[ -x "$cli" ] || die "$cli is not built (run deploy/build.sh)"
[ -n "$out" ] || out=$root/run/sweep-$(date +%Y%m%d-%H%M%S)
mkdir -p "$out"
out=$(cd "$out" && pwd)

names=()
lineno=0
while IFS= read -r line || [ -n "$line" ]; do
  lineno=$((lineno + 1))
  line=${line%%#*}
  read -r -a words <<<"$line" || true
  [ ${#words[@]} -gt 0 ] || continue
  name=${words[0]}
  [[ "$name" =~ ^[A-Za-z0-9_.-]+$ ]] || die "$recipes:$lineno: a recipe name is letters, digits, '_', '.', '-', not '$name'"
  for n in "${names[@]+"${names[@]}"}"; do [ "$n" != "$name" ] || die "$recipes:$lineno: recipe '$name' twice"; done
  learner=() inference=() worker_inference=()
  for kv in "${words[@]:1}"; do
    [[ "$kv" == *=* ]] || die "$recipes:$lineno: '$kv' is not KEY=VALUE"
    if [[ "$kv" == model:* ]]; then
      learner+=(--set "snn.model.${kv#model:}")
      inference+=(--inference-set "model.${kv#model:}")
      worker_inference+=(--service-set "snn_inference:model.${kv#model:}")
    elif [[ "$kv" =~ ^(physics|camera|expert): ]]; then
      # the world the vehicle flies in: the same for training and evaluation
      inference+=(--service-set "$kv")
      worker_inference+=(--service-set "$kv")
    else
      learner+=(--set "$kv")
    fi
  done
  names+=("$name")
  for ((s = 1; s <= seeds; s++)); do
    dir=$out/$name/seed$s
    status=$dir/status
    if [ -f "$status" ]; then
      if [ "$(head -c 4 "$status")" = done ] || [ $retry = 0 ]; then
        say "$name seed $s: $(head -n 1 "$status") (kept)"
        continue
      fi
      # A finished training is kept: only its evaluation runs again.
      grep -qs "^trained" "$dir/train.err" || rm -rf "$dir"
      rm -rf "$dir/eval" "$status"
    fi
    mkdir -p "$dir"
    if ! grep -qs "^trained" "$dir/train.err"; then
      resume=()
      [ -f "$dir/train/checkpoints/training_state.safetensors" ] && resume=(--resume)
      say "$name seed $s: training ${resume[*]:+(resuming) }$episodes episodes, $workers workers"
      if ! "$cli" train --in-process --workers "$workers" --episodes "$episodes" --set seed="$s" \
          ${learner[@]+"${learner[@]}"} ${worker_inference[@]+"${worker_inference[@]}"} --run-dir "$dir/train" ${resume[@]+"${resume[@]}"} >"$dir/train.out" 2>"$dir/train.err"; then
        echo "failed: training ($(tail -n 1 "$dir/train.err"))" >"$status"
        say "$name seed $s: $(cat "$status")"
        continue
      fi
      grep -q "^trained" "$dir/train.err" || { echo "interrupted" >&2; exit 130; }  # a signal stopped it: resumable
    fi
    say "$name seed $s: evaluating $poses poses x $steps steps"
    if ! "$cli" evaluate --in-process --workers "$workers" --weights "$dir/train/checkpoints/latest.safetensors" \
        --poses "$poses" --steps "$steps" --seed "$eval_seed" --frames 0 --out "$dir/eval" \
        ${inference[@]+"${inference[@]}"} >"$dir/eval.out" 2>"$dir/eval.err"; then
      echo "failed: evaluation ($(tail -n 1 "$dir/eval.err"))" >"$status"
      say "$name seed $s: $(cat "$status")"
      continue
    fi
    echo done >"$status"
  done
done <"$recipes"
[ ${#names[@]} -gt 0 ] || die "$recipes holds no recipe"

spread=()
for name in "${names[@]}"; do
  spread+=(--recipe "$name")
  for ((s = 1; s <= seeds; s++)); do spread+=("$s=$out/$name/seed$s"); done
done
/usr/bin/python3 "$root/deploy/report/seed_spread.py" "$out/sweep" "${spread[@]}"
say "table: $out/sweep.md (and sweep.json)"
