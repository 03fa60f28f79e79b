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
# (snn.model.KEY) and to snn_inference (model.KEY) alike. '#' starts a comment. E.g.
#   main
#   paper  dagger.beta=0 snn.training.loss.rate_penalty=episode model:output_decay=0
#
# Run again with the same arguments, it resumes: finished runs are kept, an interrupted training
# continues from its checkpoint. A run that fails is reported as failed (OUT/<recipe>/seed<s>/
# status says why) and never averaged in; --retry-failed runs those again.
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
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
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
      rm -rf "$dir"
    fi
    mkdir -p "$dir"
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

python3 - "$out" "$seeds" "${names[@]}" <<'PY'
import json, math, os, sys
out, seeds, names = sys.argv[1], int(sys.argv[2]), sys.argv[3:]

def metrics(s):
    snn, expert = s["snn"], s["expert"]
    axis = snn["final_error_abs_m"]
    return {
        "success": snn["success_rate"],
        "median_error_x_cm": 100 * axis["x"]["median"],
        "median_error_y_cm": 100 * axis["y"]["median"],
        "median_error_z_cm": 100 * axis["z"]["median"],
        # over the runs that got within 0.10 m; none if none did
        "time_to_0.10m_s": snn["time_to_radius_s"]["median"] if snn["time_to_radius_s"]["n"] > 0 else None,
        "jerk_ratio": snn["jerk_mean_mps"]["mean"] / expert["jerk_mean_mps"]["mean"],
        # from step 300: the worst excess over 1.5 x the expert's + 2 cm (the target; <= 0 is met),
        # and the bare worst ratio beside it; none when no step from 300 on was compared
        "tracking_excess_cm": 100 * s["tracking"]["max_excess_m"] if "max_excess_m" in s["tracking"] else None,
        "tracking_ratio": s["tracking"].get("max_ratio"),
        "rate_in_band": snn["rate_in_band_fraction"]["mean"],
    }

keys = ["success", "median_error_x_cm", "median_error_y_cm", "median_error_z_cm", "time_to_0.10m_s",
        "jerk_ratio", "tracking_excess_cm", "tracking_ratio", "rate_in_band"]
heads = ["success", "median \\|error\\| x (cm)", "y (cm)", "z (cm)", "time to 0.10 m (s)", "jerk (x expert)",
         "tracking: worst excess over 1.5 x expert + 2 cm (cm)", "bare ratio (worst x expert)", "rate in band"]
result = {"seeds": seeds, "recipes": []}
rows = []
for name in names:
    runs, finished = [], []
    for s in range(1, seeds + 1):
        d = os.path.join(out, name, f"seed{s}")
        status = open(os.path.join(d, "status")).read().strip() if os.path.exists(os.path.join(d, "status")) else "not run"
        run = {"seed": s, "status": status}
        if status == "done":
            run["metrics"] = metrics(json.load(open(os.path.join(d, "eval", "summary.json"))))
            finished.append(run["metrics"])
        runs.append(run)
    stats = {}
    for k in keys:
        v = [m[k] for m in finished if m[k] is not None and math.isfinite(m[k])]
        if v:
            mean = sum(v) / len(v)
            sd = math.sqrt(sum((x - mean) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
            stats[k] = {"mean": mean, "sd": sd, "n": len(v)}
    result["recipes"].append({"name": name, "runs": runs, "finished": len(finished), "stats": stats})
    def cell(k):
        if k not in stats:
            return "—"
        m, sd = stats[k]["mean"], stats[k]["sd"]
        if k in ("success", "rate_in_band"):
            return f"{100 * m:.1f} ± {100 * sd:.1f} %"
        return f"{m:.3g} ± {sd:.2g}"
    failed = [f"seed {r['seed']}: {r['status']}" for r in runs if r["status"] != "done"]
    rows.append(f"| {name} | {len(finished)} of {seeds} | " + " | ".join(cell(k) for k in keys) + " |")
    if failed:
        rows.append(f"| | not averaged: {'; '.join(failed)} |" + " |" * len(keys))
with open(os.path.join(out, "sweep.json"), "w") as f:
    json.dump(result, f, indent=2)
md = ["| recipe | seeds finished | " + " | ".join(heads) + " |", "|---|---|" + "---|" * len(keys)] + rows
text = "\n".join(md) + "\n\nmean ± sd over the seeds that finished (sd over seeds, n - 1).\n"
open(os.path.join(out, "sweep.md"), "w").write(text)
print(text, end="")
PY
say "table: $out/sweep.md (and sweep.json)"
