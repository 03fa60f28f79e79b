#!/usr/bin/python3
"""Why a recipe stops at p* or not: measurements from `spikeservo evaluate` output directories.

    paper_evidence.py --eval LABEL=EVAL_DIR [--eval ...] [--train-log LABEL=TRAIN_LOG.jsonl ...]
                      [--config DIR] [--out DIR]

For each evaluation (its runs/pose<NNN>_<controller>.csv and summary.json) it measures:
  1. how the runs end: success, board and floor contacts, where x ends against p*;
  2. what the observation o = [q, dx, dy, s, gx, gy] looks like by distance to p*: marker loss,
     the scale s, features at their clip bounds;
  3. open loop: the SNN's command on the expert's own flights (snn_inference answers every State
     of an expert run too, and the evaluation records it unflown), against the label;
     closed loop: what the SNN commands with the marker seen and lost near p*, against the
     expert's label for the same State (the evaluation records both);
  4. how many training samples the curriculum gives near p* (from the first evaluation's expert
     runs and the learner's curriculum), against the share of evaluation steps spent there;
  5. from each --train-log (snn_learner's train_log.jsonl): the samples trained on with the marker
     lost, in the episodes the expert flew and in those the SNN flew (DAgger).
Writes OUT/paper_evidence.md and two PNGs (paper_evidence_*.png) into OUT (default: the first
EVAL_DIR). Every number comes from the files given; docs/results.md ("The paper's recipe") shows
the command lines that made them.
"""
import argparse
import json
import pathlib
import sys

import numpy as np
import yaml

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import report  # noqa: E402  (load_run, save, matplotlib set up for files)

plt = report.plt
DISTANCE_BINS_M = [0.0, 0.02, 0.05, 0.10, 0.20, 0.50, 1.0, 10.0]
NEAR_M = 0.5  # "near p*" for the lost-marker table
RADII_M = [0.05, 0.10, 0.20]
FEATURES = ["q", "dx", "dy", "s", "gx", "gy"]
LO = {"q": 0, "dx": -1, "dy": -1, "s": 0, "gx": -1, "gy": -1}
HI = {"q": 1, "dx": 1, "dy": 1, "s": 1, "gx": 1, "gy": 1}


def load_yaml(path):
    with open(path) as f:
        return yaml.safe_load(f) or {}


class Geometry:
    def __init__(self, config_dir):
        world = load_yaml(config_dir / "world.yaml")
        physics = load_yaml(config_dir / "physics.yaml")
        learner = load_yaml(config_dir / "snn_learner.yaml")
        self.target = np.array(world["task"]["target_W"], dtype=float)
        self.board_face_x = float(world["marker"]["center_W"][0])
        radius = physics.get("vehicle", {}).get("collision_radius_m", 0.06)
        self.contact_x = self.board_face_x - radius  # where the vehicle's rim meets the face
        c = learner.get("curriculum", {})
        self.episodes = int(learner.get("episodes", 1000))
        self.start_steps = int(c.get("start_steps", 100))
        self.end_steps = int(c.get("end_steps", 600))
        self.ramp = int(c.get("ramp_episodes", 0)) or self.episodes

    def curriculum_steps(self, index):
        # snn_learner's curriculum_steps(): linear from start to end over the ramp, rounded
        f = 0.0 if index == 0 else 1.0
        if self.ramp > 1:
            f = min(1.0, index / (self.ramp - 1))
        return int(np.floor(self.start_steps + f * (self.end_steps - self.start_steps) + 0.5))


class Evaluation:
    def __init__(self, label, path):
        self.label, self.path = label, path
        self.summary = json.load(open(path / "summary.json"))
        self.runs = {"expert": [], "snn": []}
        self.empty = 0
        self._steps = {}
        for r in self.summary["runs"]:
            run = report.load_run(path / "runs" / f"pose{r['pose']:03d}_{r['controller']}.csv")
            if len(run["step"]) == 0:
                self.empty += 1  # a run that recorded no step (e.g. aborted): nothing to measure
                continue
            run["outcome"] = r["outcome"]
            run["success"] = r["success"]
            self.runs[r["controller"]].append(run)

    def steps(self, controller, geo):
        """Every recorded step of the controller's runs (the CSVs hold no terminal State), as arrays;
        made once per controller, as every table and figure reads them."""
        if controller not in self._steps:
            runs = self.runs[controller]
            cat = {k: np.concatenate([r[k] for r in runs]) for k in
                   ["px", "py", "pz", "snn_vx", "expert_vx"] + FEATURES}
            p = np.stack([cat["px"], cat["py"], cat["pz"]], axis=1)
            cat["d"] = np.linalg.norm(p - geo.target, axis=1)
            self._steps[controller] = cat
        return self._steps[controller]


def pct(x):
    return f"{100 * x:.3f} %" if 0 < x < 0.001 else f"{100 * x:.1f} %"


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def outcomes(evals, geo):
    rows = []
    for e in evals:
        for controller in ("expert", "snn"):
            runs = e.runs[controller]
            if not runs:
                continue
            final_x = np.array([r["px"][-1] for r in runs])
            max_x = np.array([np.nanmax(r["px"]) for r in runs])
            crashed = np.array([r["outcome"] == "crashed" for r in runs])
            board = crashed & (max_x > geo.contact_x - 0.03)
            lost = np.concatenate([1 - r["visible"] for r in runs])
            rows.append([e.label, controller, pct(np.mean([r["success"] for r in runs])),
                         f"{int(board.sum())} of {len(runs)}", f"{int((crashed & ~board).sum())}",
                         f"{int(sum(r['outcome'] == 'out_of_bounds' for r in runs))}",
                         f"{100 * np.median(final_x - geo.target[0]):+.1f} cm",
                         f"{int((max_x > geo.target[0] + 0.05).sum())} of {len(runs)}", pct(np.nanmean(lost))])
    return table(["evaluation", "flown by", "success", "board contact", "floor contact", "out of bounds",
                  "median final x − p*x", "runs passing p* by > 5 cm in x", "marker lost (steps)"], rows)


def observation_by_distance(evals, geo):
    rows = []
    for e in evals:
        for controller in ("expert", "snn"):
            if not e.runs[controller]:
                continue
            st = e.steps(controller, geo)
            for lo, hi in zip(DISTANCE_BINS_M[:-1], DISTANCE_BINS_M[1:]):
                m = (st["d"] >= lo) & (st["d"] < hi)
                n = int(m.sum())
                if n == 0:
                    continue
                seen = m & (st["q"] > 0.5)
                s_seen = st["s"][seen]
                at_bound = np.zeros(n, dtype=bool)
                for k in ("dx", "dy", "s", "gx", "gy"):
                    v = st[k][m]
                    at_bound |= (v <= LO[k] + 1e-6) | (v >= HI[k] - 1e-6)
                s_cell = (f"{np.median(s_seen):.3f} ({np.percentile(s_seen, 5):.3f}–{np.percentile(s_seen, 95):.3f})"
                          if len(s_seen) else "—")
                rows.append([e.label, controller, f"{100 * lo:g}–{100 * hi:g} cm" if hi < 10 else f"≥ {100 * lo:g} cm",
                             n, pct(1 - seen.sum() / n), s_cell,
                             f"{np.median(np.abs(st['dx'][seen])):.3f}" if len(s_seen) else "—",
                             f"{np.median(np.abs(st['dy'][seen])):.3f}" if len(s_seen) else "—",
                             pct(at_bound.mean())])
    return table(["evaluation", "flown by", "distance to p*", "steps", "marker lost", "s when seen: median (p5–p95)",
                  "\\|dx\\| median", "\\|dy\\| median", "a feature at its clip bound"], rows)


def open_loop(evals, geo):
    rows = []
    for e in evals:
        runs = e.runs["expert"]
        if not runs or np.all(np.isnan(np.concatenate([r["snn_vx"] for r in runs]))):
            continue
        cat = {k: np.concatenate([r[k] for r in runs]) for k in
               ["px", "py", "pz"] + [f"{c}_v{a}" for c in ("snn", "expert") for a in "xyz"]}
        d = np.linalg.norm(np.stack([cat["px"], cat["py"], cat["pz"]], axis=1) - geo.target, axis=1)
        for lo, hi in zip(DISTANCE_BINS_M[:-1], DISTANCE_BINS_M[1:]):
            m = (d >= lo) & (d < hi)
            if not m.any():
                continue
            rms = [np.sqrt(np.nanmean((cat[f"snn_v{a}"][m] - cat[f"expert_v{a}"][m]) ** 2)) for a in "xyz"]
            rows.append([e.label, f"{100 * lo:g}–{100 * hi:g} cm" if hi < 10 else f"≥ {100 * lo:g} cm", int(m.sum()),
                         f"{np.nanmean(cat['expert_vx'][m]):+.3f}", f"{np.nanmean(cat['snn_vx'][m]):+.3f}",
                         " / ".join(f"{v:.3f}" for v in rms)])
    return table(["evaluation (expert runs)", "distance to p*", "steps", "mean label vx (m/s)",
                  "mean SNN vx, not flown (m/s)", "RMS SNN − label x / y / z (m/s)"], rows)


def lost_marker_response(evals, geo):
    rows = []
    for e in evals:
        if not e.runs["snn"]:
            continue
        st = e.steps("snn", geo)
        near = st["d"] < NEAR_M
        for name, m in (("seen", near & (st["q"] > 0.5)), ("lost", near & (st["q"] < 0.5))):
            n = int(m.sum())
            if n == 0:
                rows.append([e.label, name, 0, "—", "—", "—", "—"])
                continue
            gap = st["snn_vx"][m] - st["expert_vx"][m]
            rows.append([e.label, name, n, f"{np.mean(st['s'][m]):.3f}", f"{np.mean(st['snn_vx'][m]):+.3f}",
                         f"{np.mean(st['expert_vx'][m]):+.3f}", f"{np.mean(gap):+.3f}"])
    return table(["evaluation (SNN runs, within 50 cm of p*)", "marker", "steps", "mean s", "mean SNN vx (m/s)",
                  "mean expert label vx (m/s)", "SNN − label (m/s)"], rows)


def training_distribution(evals, geo):
    """Expected samples near p* over the curriculum, were the expert to fly every episode (BC)."""
    expert_runs = [r for r in evals[0].runs["expert"]]
    if not expert_runs:
        return "(no expert runs in the first evaluation)\n"
    horizon = min(len(r["px"]) for r in expert_runs)
    lengths = [min(geo.curriculum_steps(i), horizon) for i in range(geo.episodes)]
    total = sum(lengths)
    rows = []
    for radius in RADII_M:
        within = []
        for r in expert_runs:
            p = np.stack([r["px"], r["py"], r["pz"]], axis=1)[:horizon]
            inside = np.linalg.norm(p - geo.target, axis=1) < radius
            within.append(np.cumsum(inside))  # within[k - 1] = steps inside among the first k
        within = np.mean(within, axis=0)
        near = sum(within[L - 1] for L in lengths)
        short = sum(1 for L in lengths if within[L - 1] < 1)  # on average under one step inside
        cells = [f"< {100 * radius:g} cm", f"{near:,.0f} of {total:,}", pct(near / total),
                 f"{short} of {geo.episodes}"]
        for e in evals:
            for controller in ("expert", "snn"):
                if e.runs[controller]:
                    st = e.steps(controller, geo)
                    cells.append(pct(np.mean(st["d"] < radius)))
        rows.append(cells)
    head = ["radius", "training samples inside (expert flies every episode)", "share of training samples",
            "episodes with on average under one step inside"]
    for e in evals:
        for controller in ("expert", "snn"):
            if e.runs[controller]:
                head.append(f"evaluation steps inside: {e.label}, {controller}")
    note = (f"Curriculum: {geo.episodes} episodes, {geo.start_steps} → {geo.end_steps} steps (capped at the "
            f"evaluation's {horizon}); the expected count is the mean over the {len(expert_runs)} expert runs of "
            f"{evals[0].label} of the steps inside the radius among each episode's first L steps.\n\n")
    return note + table(head, rows)


def lost_in_training(logs):
    rows = []
    for label, path in logs:
        lines = [json.loads(line) for line in open(path) if line.strip()]
        trained = [x for x in lines if x.get("trained")]
        # the learner trains on the steps that flew (a crashed episode's too), and the lost fraction is of those
        steps = sum(x["steps_completed"] for x in trained)
        expert = [x for x in trained if x.get("snn_steps", 0) == 0]
        snn = [x for x in trained if x.get("snn_steps", 0) > 0]
        lost = lambda xs: sum(x["marker_lost_fraction"] * x["steps_completed"] for x in xs)  # noqa: E731
        share = f" ({pct(lost(trained) / steps)})" if steps > 0 else ""
        rows.append([label, len(trained), f"{steps:,}", f"{lost(trained):,.0f}{share}",
                     f"{len(expert)}: {lost(expert):,.0f}", f"{len(snn)}: {lost(snn):,.0f}"])
    return table(["training run", "episodes trained", "samples", "samples with the marker lost",
                  "expert-flown episodes: lost samples", "SNN-flown episodes (DAgger): lost samples"], rows)


def figures(evals, geo, out):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    edges = np.linspace(0, 1.0, 26)
    for e in evals:
        for controller in ("expert", "snn"):
            if not e.runs[controller]:
                continue
            st = e.steps(controller, geo)
            seen = st["q"] > 0.5
            if e is evals[0]:
                axes[0].plot(st["d"][seen], st["s"][seen], ".", ms=1.5, alpha=0.3, label=f"{e.label}, {controller}")
            idx = np.digitize(st["d"], edges) - 1
            lost = [np.mean(~seen[idx == i]) if np.any(idx == i) else np.nan for i in range(len(edges) - 1)]
            axes[1].plot(0.5 * (edges[1:] + edges[:-1]), lost, "-o", ms=3, label=f"{e.label}, {controller}")
    axes[0].set(xlabel="distance to p* (m)", ylabel="s (marker seen)", xlim=(0, 1.0))
    axes[1].set(xlabel="distance to p* (m)", ylabel="fraction of steps with the marker lost", xlim=(0, 1.0))
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].legend(fontsize=7, markerscale=6)
    axes[1].legend(fontsize=7)
    report.save(fig, out, "paper_evidence_observation")

    snn_evals = [e for e in evals if e.runs["snn"]]
    if not snn_evals:
        return
    fig, axes = plt.subplots(len(snn_evals), 1, figsize=(11, 2.6 * len(snn_evals)), squeeze=False)
    for a, e in zip(axes[:, 0], snn_evals):
        for r in e.runs["snn"]:
            a.plot(r["t_s"], r["px"], lw=0.6, color="tab:orange" if r["success"] else "tab:red", alpha=0.6)
            lost = r["visible"] < 0.5
            a.plot(r["t_s"][lost], r["px"][lost], ".", ms=1.5, color="k")
        a.axhline(geo.target[0], color="tab:green", lw=1, label="p* x")
        a.axhline(geo.contact_x, color="k", lw=1, ls="--", label="board contact")
        a.set(ylabel="x (m)", title=f"{e.label}: SNN runs (red: failed; black dots: marker lost)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="lower right")
    axes[-1, 0].set(xlabel="t (s)")
    report.save(fig, out, "paper_evidence_approach")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eval", action="append", required=True, metavar="LABEL=EVAL_DIR",
                    help="an evaluation output directory and its label in the tables (repeatable)")
    ap.add_argument("--train-log", action="append", default=[], metavar="LABEL=TRAIN_LOG",
                    help="a training run's train_log.jsonl and its label (repeatable)")
    ap.add_argument("--config", type=pathlib.Path, default=pathlib.Path(__file__).resolve().parents[1] / "config",
                    help="the config directory the evaluations ran with (world, physics, learner)")
    ap.add_argument("--out", type=pathlib.Path, help="where paper_evidence.md and the PNGs go (default: the first EVAL_DIR)")
    a = ap.parse_args()
    evals = []
    for item in a.eval:
        label, sep, path = item.partition("=")
        if not sep or not label or not path:
            ap.error(f"--eval takes LABEL=EVAL_DIR, not '{item}'")
        path = pathlib.Path(path)
        if not (path / "summary.json").is_file():
            ap.error(f"--eval {item}: no summary.json in {path} (is it a `spikeservo evaluate --out` directory?)")
        evals.append(Evaluation(label, path))
    logs = []
    for item in a.train_log:
        label, sep, path = item.partition("=")
        if not sep or not label or not pathlib.Path(path).is_file():
            ap.error(f"--train-log takes LABEL=TRAIN_LOG.jsonl of an existing file, not '{item}'")
        logs.append((label, pathlib.Path(path)))
    geo = Geometry(a.config)
    out = a.out or evals[0].path
    out.mkdir(parents=True, exist_ok=True)
    skipped = sum(e.empty for e in evals)
    md = ["# Evidence: why a recipe stops at p*, or does not\n",
          *([f"({skipped} runs recorded no step and are left out.)\n"] if skipped else []),
          f"p* = {geo.target.tolist()} m; the board's face at x = {geo.board_face_x} m, which the vehicle touches "
          f"at x = {geo.contact_x:.3f} m.\n",
          "## 1. How the runs end\n", outcomes(evals, geo),
          "## 2. The observation by distance to p*\n", observation_by_distance(evals, geo),
          "## 3. The SNN's command: open loop on the expert's flights\n", open_loop(evals, geo),
          "## 3b. The SNN's command in its own flights, with the marker seen and lost\n",
          lost_marker_response(evals, geo),
          "## 4. Training samples near p* against evaluation steps\n", training_distribution(evals, geo),
          "## 5. Training samples with the marker lost\n",
          lost_in_training(logs) if logs else "(no --train-log given)\n",
          "![observation](paper_evidence_observation.png)\n\n![approach](paper_evidence_approach.png)\n"]
    figures(evals, geo, out)
    text = "\n".join(md)
    (out / "paper_evidence.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
