"""The evidence and seed-spread scripts on small made-up evaluations whose answers are known."""
import json
import math
import pathlib
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
REPORT = HERE.parent
CONFIG = REPORT.parent / "config"
COLUMNS = ("step,t_s,px,py,pz,vx,vy,vz,active,watchdog,expert_vx,expert_vy,expert_vz,snn_vx,snn_vy,snn_vz,"
           "q,dx,dy,s,gx,gy,visible,rate,spikes")
TARGET = (2.0, 0.0, 0.8)  # deploy/config/world.yaml task.target_W


def write_run(path, xs, visible, snn_vx, expert_vx):
    rows = [COLUMNS]
    for k, (x, seen, sv, ev) in enumerate(zip(xs, visible, snn_vx, expert_vx)):
        q = 1 if seen else 0
        rows.append(f"{k},{0.04 * k},{x},0,{TARGET[2]},0,0,0,snn,0,{ev},0,0,{sv},0,0,{q},0,0,{0.5 if seen else 0.1},0,0,"
                    f"{q},0.1,10")
    path.write_text("\n".join(rows) + "\n")


def make_eval(root, runs):
    """runs: (controller, outcome, success, xs, visible, snn_vx, expert_vx) per run, pose i."""
    (root / "runs").mkdir(parents=True)
    summary = {"runs": []}
    for i, (controller, outcome, success, *cols) in enumerate(runs):
        write_run(root / "runs" / f"pose{i:03d}_{controller}.csv", *cols)
        summary["runs"].append({"pose": i, "controller": controller, "outcome": outcome, "success": success})
    (root / "summary.json").write_text(json.dumps(summary))
    return root


def test_paper_evidence_counts_board_contacts_lost_steps_and_the_lost_marker_command(tmp_path):
    n = 10
    near = [TARGET[0] - 0.01] * n  # 1 cm short of p*
    run_in = [TARGET[0] - 0.3 + 0.05 * k for k in range(n)]  # ends at 2.15 m: at the board (contact 2.14)
    ev = make_eval(tmp_path / "ev", [
        ("expert", "completed", True, near, [True] * n, [0.0] * n, [0.0] * n),
        ("snn", "crashed", False, run_in, [True] * 5 + [False] * 5, [0.2] * n, [0.1] * 5 + [-0.1] * 5),
    ])
    log = tmp_path / "train_log.jsonl"
    def episode(trained, completed, lost, snn_steps):  # a train_log.jsonl line: 100 steps planned
        return json.dumps({"trained": trained, "num_steps": 100, "steps_completed": completed,
                           "marker_lost_fraction": lost, "snn_steps": snn_steps}) + "\n"
    # the SNN-flown episode crashed after 80 steps: its samples are the 80 that flew
    log.write_text(episode(True, 100, 0.0, 0) + episode(True, 80, 0.25, 40) + episode(False, 100, 1.0, 0))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(REPORT / "paper_evidence.py"), "--eval", f"made up={ev}",
                        "--train-log", f"run={log}", "--config", str(CONFIG), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    md = (out / "paper_evidence.md").read_text()
    assert (out / "paper_evidence_observation.png").stat().st_size > 1000
    assert (out / "paper_evidence_approach.png").stat().st_size > 1000
    # 1: the SNN run crashed at the board, lost the marker on half its steps
    assert "| made up | snn | 0.0 % | 1 of 1 | 0 | 0 |" in md
    assert "| 50.0 % |" in md
    assert "| made up | expert | 100.0 % | 0 of 1 |" in md
    # 3b: within 50 cm of p*, lost-marker steps: SNN +0.2 against the label -0.1
    lost_rows = [line for line in md.splitlines() if line.startswith("| made up | lost |")]
    assert len(lost_rows) == 1
    cells = [c.strip() for c in lost_rows[0].split("|")]
    assert cells[5:8] == ["+0.200", "-0.100", "+0.300"]
    # 5: lost samples only from trained episodes, of the steps that flew: 20 of 180, all in the SNN-flown one
    assert "| run | 2 | 180 | 20 (11.1 %) | 1: 0 | 1: 20 |" in md


def test_paper_evidence_leaves_out_a_run_that_recorded_no_step(tmp_path):
    n = 10
    ev = make_eval(tmp_path / "ev", [
        ("expert", "completed", True, [TARGET[0]] * n, [True] * n, [0.0] * n, [0.0] * n),
        ("snn", "aborted", False, [], [], [], []),
    ])
    r = subprocess.run([sys.executable, str(REPORT / "paper_evidence.py"), "--eval", f"e={ev}", "--config", str(CONFIG),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "out" / "paper_evidence.md").read_text()
    assert "(1 runs recorded no step and are left out.)" in md
    assert "| e | snn |" not in md


def test_paper_evidence_refuses_a_directory_that_is_not_an_evaluation(tmp_path):
    r = subprocess.run([sys.executable, str(REPORT / "paper_evidence.py"), "--eval", f"x={tmp_path}"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "no summary.json" in r.stderr


def summary(x_median_m, jerk_snn, success=1.0):
    axis = {a: {"median": m} for a, m in zip("xyz", (x_median_m, 0.01, 0.02))}
    return {"snn": {"final_error_abs_m": axis, "success_rate": success, "time_to_radius_s": {"n": 1, "median": 12.0},
                    "jerk_mean_mps": {"mean": jerk_snn}, "rate_in_band_fraction": {"mean": 0.97}},
            "expert": {"jerk_mean_mps": {"mean": 0.001}},
            "tracking": {"max_excess_m": 0.1, "max_ratio": 5.0},
            "targets": [{"met": True}, {"met": False}]}


def run_dir(root, status, s=None):
    root.mkdir(parents=True)
    (root / "status").write_text(status + "\n")
    if s is not None:
        (root / "eval").mkdir()
        (root / "eval" / "summary.json").write_text(json.dumps(s))
    return root


def test_seed_spread_averages_the_finished_seeds_and_lists_a_failed_one_apart(tmp_path):
    a = run_dir(tmp_path / "a", "done", summary(0.02, 0.004))
    b = run_dir(tmp_path / "b", "done", summary(0.04, 0.006))
    c = run_dir(tmp_path / "c", "failed: training (no such key)")
    r = subprocess.run([sys.executable, str(REPORT / "seed_spread.py"), str(tmp_path / "t"), "--recipe", "r",
                        f"1={a}", f"2={b}", f"3={c}"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    j = json.loads((tmp_path / "t.json").read_text())
    st = j["recipes"][0]["stats"]
    assert j["recipes"][0]["finished"] == 2
    assert st["median_error_x_cm"]["mean"] == pytest.approx(3.0)
    assert st["median_error_x_cm"]["sd"] == pytest.approx(math.sqrt(2.0))  # (2 - 3)^2 + (4 - 3)^2 over n - 1
    assert st["jerk_ratio"]["mean"] == pytest.approx(5.0)
    md = (tmp_path / "t.md").read_text()
    assert "| r | 2 of 3 |" in md
    assert "not averaged: seed 3: failed: training (no such key)" in md
    assert "| 1/2, 1/2 |" in md


def test_seed_spread_refuses_an_argument_that_is_not_seed_equals_dir(tmp_path):
    r = subprocess.run([sys.executable, str(REPORT / "seed_spread.py"), str(tmp_path / "t"), "--recipe", "r", "x"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "is not SEED=RUN_DIR" in r.stderr
