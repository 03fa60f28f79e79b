#!/usr/bin/python3
"""The evaluation report: the seed paper's figures from `spikeservo evaluate`'s output.

    report.py EVAL_DIR [--train-log TRAIN_LOG.jsonl]

Reads EVAL_DIR/summary.json, EVAL_DIR/runs/pose<NNN>_<controller>.csv and the annotated camera
frames in EVAL_DIR/frames/, draws PNGs with matplotlib into EVAL_DIR/figures/ and writes
EVAL_DIR/report.html, which embeds them all (base64), so the page is one self-contained file.
Uses Debian's python3-matplotlib (deploy/setup.sh).
"""
import argparse
import base64
import csv
import html
import json
import pathlib
import re
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {"expert": "tab:blue", "snn": "tab:orange"}
DT_S = 0.04


def load_run(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    def col(name):
        return np.array([float(r[name]) if r[name] != "" else np.nan for r in rows])
    run = {k: col(k) for k in ("step", "t_s", "px", "py", "pz", "vx", "vy", "vz", "expert_vx", "expert_vy",
                               "expert_vz", "snn_vx", "snn_vy", "snn_vz", "q", "dx", "dy", "s", "gx", "gy",
                               "visible", "rate", "spikes")}
    return run


def command(run, controller):
    return np.stack([run[f"{controller}_v{a}"] for a in "xyz"], axis=1)


def save(fig, out, name):
    path = out / f"{name}.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def fig_trajectory(runs, target, out, pose):
    fig = plt.figure(figsize=(13, 4.2))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    axz = fig.add_subplot(1, 3, 2)
    axy = fig.add_subplot(1, 3, 3)
    for c, run in runs.items():
        p = np.stack([run["px"], run["py"], run["pz"]], axis=1)
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], color=COLOURS[c], label=c)
        strobe = p[:: max(1, len(p) // 12)]  # a stroboscopic view: the vehicle every ~1/12 of the run
        ax3.scatter(strobe[:, 0], strobe[:, 1], strobe[:, 2], color=COLOURS[c], s=14)
        sc = axz.scatter(p[:, 0], p[:, 2], c=run["t_s"], cmap="viridis", s=4, marker="o" if c == "expert" else "^")
        axy.scatter(p[:, 0], p[:, 1], c=run["t_s"], cmap="viridis", s=4, marker="o" if c == "expert" else "^")
    for ax, (i, j) in ((axz, (0, 2)), (axy, (0, 1))):
        ax.plot(target[i], target[j], "r*", markersize=12, label="p*")
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)
    ax3.plot([target[0]], [target[1]], [target[2]], "r*", markersize=12)
    ax3.set_xlabel("x [m]"), ax3.set_ylabel("y [m]"), ax3.set_zlabel("z [m]")
    ax3.legend(loc="upper left")
    axz.set_ylabel("z [m]"), axz.set_title("x–z (o expert, ^ SNN), colour = time")
    axy.set_ylabel("y [m]"), axy.set_title("x–y")
    fig.colorbar(sc, ax=[axz, axy], label="t [s]")
    fig.suptitle(f"Fig. 2: trajectory from pose {pose}")
    return save(fig, out, "fig2_trajectory")


def fig_error(all_runs, target, out, tracking_from_step=None):
    fig, ax = plt.subplots(figsize=(8, 4))
    for c in ("expert", "snn"):
        curves = [np.linalg.norm(np.stack([r["px"], r["py"], r["pz"]], 1) - target, axis=1) for r in all_runs[c]]
        if not curves:
            continue
        n = max(len(e) for e in curves)
        m = np.full((len(curves), n), np.nan)
        for i, e in enumerate(curves):
            m[i, : len(e)] = e
        t = np.arange(n) * DT_S
        mean = np.nanmean(m, axis=0)
        ax.plot(t, mean, color=COLOURS[c], label=f"{c}: mean over {len(curves)} poses")
        ax.fill_between(t, np.nanpercentile(m, 5, axis=0), np.nanpercentile(m, 95, axis=0), color=COLOURS[c], alpha=0.15)
    ax.axhline(0.10, color="k", ls=":", label="success radius 0.10 m")
    if tracking_from_step is not None:
        ax.axvline(tracking_from_step * DT_S, color="grey", ls="--", lw=1,
                   label=f"tracking target judged from step {tracking_from_step}")
    ax.set_xlabel("t [s]"), ax.set_ylabel("‖p − p*‖ [m]"), ax.set_yscale("log"), ax.grid(alpha=0.3), ax.legend()
    ax.set_title("Fig. 3: tracking error, expert vs SNN (band: 5–95 %)")
    return save(fig, out, "fig3_tracking_error")


def fig_axes(runs, target, out, pose):
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, a in enumerate("xyz"):
        for c, run in runs.items():
            axs[i].plot(run["t_s"], run[f"p{a}"], color=COLOURS[c], label=c)
            lost = run["visible"] < 0.5
            axs[i].plot(run["t_s"][lost], run[f"p{a}"][lost], "x", color=COLOURS[c], ms=3,
                        label=f"{c}: marker lost" if i == 0 else None)
        axs[i].axhline(target[i], color="r", ls="--", lw=1)
        axs[i].set_ylabel(f"{a} [m]"), axs[i].grid(alpha=0.3)
    axs[0].legend(fontsize=8), axs[-1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 4: position per axis, pose {pose} (x: steps without a marker detection)")
    return save(fig, out, "fig4_position")


def fig_commands(runs, out, pose):
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, a in enumerate("xyz"):
        for c, run in runs.items():
            axs[i].plot(run["t_s"], command(run, c)[:, i], color=COLOURS[c], label=c)
        axs[i].set_ylabel(f"v{a} [m/s]"), axs[i].grid(alpha=0.3)
    axs[0].legend(), axs[-1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 5: velocity commands per axis, pose {pose}")
    return save(fig, out, "fig5_commands")


def fig_jerk(runs, out, pose):
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for c, run in runs.items():
        v = command(run, c)
        j = np.linalg.norm(v[2:] - 2 * v[1:-1] + v[:-2], axis=1)
        ax.plot(run["t_s"][2:], j, color=COLOURS[c], label=f"{c} (mean {np.nanmean(j):.2g} m/s)")
    ax.set_xlabel("t [s]"), ax.set_ylabel("‖v_t − 2v_{t−1} + v_{t−2}‖ [m/s]"), ax.grid(alpha=0.3), ax.legend()
    ax.set_title(f"Fig. 6: command jerk, pose {pose}")
    return save(fig, out, "fig6_jerk")


def fig_rate(runs, band, out, pose):
    fig, ax = plt.subplots(figsize=(8, 3.5))
    run = runs.get("snn")
    if run is not None:
        ax.plot(run["t_s"], run["rate"], color=COLOURS["snn"], label="SNN hidden rate")
    ax.axhspan(band[0], band[1], color="g", alpha=0.15, label=f"target band [{band[0]}, {band[1]}]")
    ax.set_xlabel("t [s]"), ax.set_ylabel("spikes / neuron / step"), ax.grid(alpha=0.3), ax.legend()
    ax.set_title(f"Fig. 7: hidden spike rate, pose {pose}")
    return save(fig, out, "fig7_spike_rate")


def fig_random_poses(all_runs, target, out):
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, c in zip(axs, ("expert", "snn")):
        for r in all_runs[c]:
            ax.plot(r["px"], r["py"], color=COLOURS[c], lw=0.8, alpha=0.7)
            ax.plot(r["px"][0], r["py"][0], "k.", ms=4)
        ax.plot(target[0], target[1], "r*", ms=12)
        ax.set_title(f"{c}: {len(all_runs[c])} poses"), ax.set_xlabel("x [m]"), ax.grid(alpha=0.3)
    axs[0].set_ylabel("y [m]")
    fig.suptitle("Fig. 8: trajectories from randomised initial poses (top view; dots: starts)")
    return save(fig, out, "fig8_random_poses")


def fig_training(log_path, out):
    rows = [json.loads(l) for l in open(log_path)]
    trained = [r for r in rows if r.get("trained")]
    if not trained:
        return None
    idx = np.array([r["index"] for r in trained])
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.6))
    axs[0].semilogy(idx, [r["loss"]["total"] for r in trained], ".", ms=2, label="total")
    axs[0].semilogy(idx, [r["loss"]["bc"] for r in trained], ".", ms=2, label="L_bc")
    axs[0].set_title("training loss"), axs[0].legend()
    axs[1].plot(idx, [r["mean_rate"] for r in trained], ".", ms=2)
    axs[1].axhspan(0.05, 0.18, color="g", alpha=0.15)
    axs[1].set_title("mean hidden rate r̄")
    axs[2].semilogy(idx, [max(r.get("final_error_m", np.nan), 1e-4) for r in trained], ".", ms=2)
    axs[2].set_title("final error of the flown episode [m]")
    for ax in axs:
        ax.set_xlabel("episode"), ax.grid(alpha=0.3)
    fig.suptitle(f"Training: {len(trained)} episodes trained, {len(rows) - len(trained)} attempts dropped")
    return save(fig, out, "training_curves")


def table_html(md):
    """Every markdown table in md (runs of lines starting with '|') as an HTML table."""
    tables, current = [], []
    for line in md.strip().splitlines() + [""]:
        if line.startswith("|"):
            current.append(line)
        elif current:
            tables.append(current)
            current = []
    out = []
    for lines in tables:
        out.append("<table>")
        for i, l in enumerate(lines):
            if i == 1:
                continue  # the |---| rule
            # A cell may hold an escaped \| (|error|): split on the others only.
            cells = [html.escape(c.strip().replace("\\|", "|").replace("**", ""))
                     for c in re.split(r"(?<!\\)\|", l.strip().strip("|"))]
            tag = "th" if i == 0 else "td"
            out.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
        out.append("</table>")
    return "\n".join(out)


def camera_frames(eval_dir, per_controller=4):
    """Up to per_controller annotated frames of each controller's run, evenly spread over the run."""
    chosen = []
    for c in ("expert", "snn"):
        frames = sorted((eval_dir / "frames").glob(f"pose*_{c}_step*.png"),
                        key=lambda p: int(p.stem.rsplit("step", 1)[1]))  # numerically: steps may pass 9999
        if len(frames) > per_controller:
            idx = np.linspace(0, len(frames) - 1, per_controller).round().astype(int)
            frames = [frames[i] for i in idx]
        chosen += frames
    return chosen


def embed(path, width=None):
    style = f' style="width:{width}"' if width else ""
    return (f'<figure{style}><img src="data:image/png;base64,{base64.b64encode(path.read_bytes()).decode()}" '
            f'alt="{path.stem}"><figcaption>{path.stem}</figcaption></figure>')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("eval_dir", type=pathlib.Path)
    ap.add_argument("--train-log", type=pathlib.Path)
    ap.add_argument("--pose", type=int, default=0, help="the pose of the single-run figures")
    a = ap.parse_args()
    summary_path = a.eval_dir / "summary.json"
    if not summary_path.exists():
        sys.exit(f"report: {summary_path} not found (run spikeservo evaluate first)")
    summary = json.loads(summary_path.read_text())
    target = np.array(summary["target"])
    band = summary["rate_band"]
    all_runs = {"expert": [], "snn": []}
    for r in summary["runs"]:
        path = a.eval_dir / "runs" / f"pose{r['pose']:03d}_{r['controller']}.csv"
        if not path.exists():
            sys.exit(f"report: {path} is missing")
        all_runs[r["controller"]].append(load_run(path))
    pose = min(a.pose, len(all_runs["expert"]) - 1)
    one = {c: all_runs[c][pose] for c in all_runs if len(all_runs[c]) > pose}
    out = a.eval_dir / "figures"
    out.mkdir(exist_ok=True)
    tracking_from = summary.get("tracking", {}).get("from_step")
    figures = [fig_trajectory(one, target, out, pose), fig_error(all_runs, target, out, tracking_from),
               fig_axes(one, target, out, pose),
               fig_commands(one, out, pose), fig_jerk(one, out, pose), fig_rate(one, band, out, pose),
               fig_random_poses(all_runs, target, out)]
    if a.train_log and a.train_log.exists():
        f = fig_training(a.train_log, out)
        if f:
            figures.append(f)
    md_path = a.eval_dir / "summary.md"
    table = table_html(md_path.read_text()) if md_path.exists() else ""
    imgs = "\n".join(embed(p) for p in figures)
    frames = camera_frames(a.eval_dir)
    frames_html = ("<h2>Onboard camera, pose 0 (red: the ArUco detection, green: its top-left corner, "
                   "cross: the image centre)</h2>\n<div class=frames>" + "\n".join(embed(p, "24%") for p in frames)
                   + "</div>") if frames else "<p>No camera frames were recorded (evaluate --frames 0).</p>"
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>spikeservo evaluation</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}} table{{margin-bottom:1em}} img{{max-width:100%}}
.frames{{display:flex;flex-wrap:wrap;gap:4px}} .frames figure{{margin:0}}</style></head>
<body><h1>spikeservo: SNN against the expert</h1>
<p>{len(all_runs['snn'])} poses × {summary['steps']} steps, seed {summary['seed']}, weights
<code>{html.escape(str(summary.get('weights', '')))}</code>. Success: final error &lt; {summary['success_radius_m']} m
and no crash. Energies per operation: {html.escape(summary['energy_pj']['source'])}.</p>
{table}
{imgs}
{frames_html}
</body></html>
"""
    (a.eval_dir / "report.html").write_text(page)
    print(json.dumps({"report": str(a.eval_dir / "report.html"), "figures": [str(p) for p in figures],
                      "frames": [str(p) for p in frames]}))


if __name__ == "__main__":
    main()
