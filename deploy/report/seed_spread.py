#!/usr/bin/python3
"""Training seeds' spread: one table row per recipe, mean ± sd over the seeds that finished.

    seed_spread.py OUT_STEM --recipe NAME SEED=RUN_DIR [SEED=RUN_DIR ...] [--recipe NAME ...]

Each RUN_DIR holds `status` ("done", or why the run failed) and, when done, eval/summary.json
from `spikeservo evaluate`. A run that is not done is listed as not averaged, never averaged in.
Writes OUT_STEM.md and OUT_STEM.json and prints the markdown. deploy/sweep.sh and
deploy/run.sh --seeds K both use it, so their tables are the same.
"""
import json
import math
import pathlib
import sys

KEYS = ["success", "median_error_x_cm", "median_error_y_cm", "median_error_z_cm", "time_to_0.10m_s",
        "jerk_ratio", "tracking_excess_cm", "tracking_ratio", "rate_in_band"]
HEADS = ["success", "median \\|error\\| x (cm)", "y (cm)", "z (cm)", "time to 0.10 m (s)", "jerk (x expert)",
         "tracking: worst excess over 1.5 x expert + 2 cm (cm)", "bare ratio (worst x expert)", "rate in band"]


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
        "targets_met": sum(1 for t in s.get("targets", []) if t.get("met")),
        "targets": len(s.get("targets", [])),
    }


def parse(args):
    if not args or args[0] != "--recipe":
        sys.exit(__doc__)
    recipes = []
    for arg in args:
        if arg == "--recipe":
            recipes.append([None, []])
        elif recipes[-1][0] is None:
            recipes[-1][0] = arg
        else:
            seed, sep, path = arg.partition("=")
            if not sep or not seed.isdigit() or not path:
                sys.exit(f"seed_spread.py: '{arg}' is not SEED=RUN_DIR")
            recipes[-1][1].append((int(seed), pathlib.Path(path)))
    for n, runs in recipes:
        if n is None or not runs:
            sys.exit("seed_spread.py: every --recipe takes a name and at least one SEED=RUN_DIR")
    return recipes


def spread(recipes):
    result = {"recipes": []}
    rows = []
    for name, seed_dirs in recipes:
        runs, finished = [], []
        for seed, d in seed_dirs:
            status_file = d / "status"
            status = status_file.read_text().strip() if status_file.exists() else "not run"
            run = {"seed": seed, "status": status}
            if status == "done":
                run["metrics"] = metrics(json.loads((d / "eval" / "summary.json").read_text()))
                finished.append(run["metrics"])
            runs.append(run)
        stats = {}
        for k in KEYS:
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
        met = ", ".join(f"{m['targets_met']}/{m['targets']}" for m in finished) or "—"
        failed = [f"seed {r['seed']}: {r['status']}" for r in runs if r["status"] != "done"]
        rows.append(f"| {name} | {len(finished)} of {len(runs)} | " + " | ".join(cell(k) for k in KEYS) + f" | {met} |")
        if failed:
            rows.append(f"| | not averaged: {'; '.join(failed)} |" + " |" * (len(KEYS) + 1))
    md = ["| recipe | seeds finished | " + " | ".join(HEADS) + " | quality targets met, each seed |",
          "|---|---|" + "---|" * (len(KEYS) + 1)] + rows
    return result, "\n".join(md) + "\n\nmean ± sd over the seeds that finished (sd over seeds, n - 1).\n"


def main():
    stem = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else None
    if stem is None or stem.name.startswith("--"):
        sys.exit(__doc__)
    result, text = spread(parse(sys.argv[2:]))
    stem.with_suffix(".json").write_text(json.dumps(result, indent=2))
    stem.with_suffix(".md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
