#!/usr/bin/env python3
"""Checks that the PyTorch policy (spikeservo_torch.py) computes what the C++ core computes.

For each case it writes a weights file and an observation CSV, runs
`spikeservo-snn replay --weights W --obs O.csv --out R.csv` and compares R.csv with the torch
forward pass: the spike count of every control step must be equal, every command within 1e-4 m/s.
With targets it also compares the episode loss (`--targets`) and the gradient of every parameter
(`--grad-out`) with torch autograd through the surrogate.

Cases: torch-initialised policies for the default model, the paper's memoryless readout and a
two-stage leaky output at odd layer sizes; the C++-initialised `spikeservo-snn init` weights; and,
when the repository has it, a weights file the C++ learner wrote, replayed on the observations
snn_inference received in flight, also compared with what snn_inference answered then.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/check_replay.py [--snn build/bin/spikeservo-snn]

Prints one line per case and a one-line verdict; exits 1 if any check fails.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import spikeservo_torch as st  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RECORDED = ROOT / "services" / "snn_core" / "test" / "data" / "onboard"
CMD_TOL = 1e-4  # m/s
GRAD_TOL = 1e-3  # max |g_torch - g_c++| / max |g_c++| per tensor
LOSS_TOL = 1e-5  # relative


def servo_observations(rng: np.random.Generator, steps: int) -> np.ndarray:
    """Observations like the camera's on an approach: q, s in [0, 1], dx, dy, gx, gy in [-1, 1];
    image offsets relaxing towards the centre while the marker grows, noise, and marker losses (q = 0
    with the features held and decaying, as the camera holds them; and an episode start before the
    marker is first seen, all zero). float32, [steps, 6]."""
    o = np.zeros((steps, 6), dtype=np.float64)
    dx, dy = rng.uniform(-0.7, 0.7, size=2)
    s0, s1 = rng.uniform(0.02, 0.06), rng.uniform(0.2, 0.45)
    tau = rng.uniform(60, 200)
    lost = np.zeros(steps, dtype=bool)
    lost[: int(rng.integers(0, 6))] = True  # not yet detected at the start
    for _ in range(max(1, steps // 120)):
        a = int(rng.integers(10, max(11, steps - 10)))
        lost[a : a + int(rng.integers(5, 40))] = True
    held = np.zeros(5)
    prev = np.array([dx, dy])
    seen = False
    for t in range(steps):
        k = np.exp(-t / tau)
        cur = np.array([dx, dy]) * k + rng.normal(0.0, 0.004, size=2) + 0.05 * np.sin([t / 17.0, t / 23.0]) * k
        s = s1 + (s0 - s1) * k + rng.normal(0.0, 0.002)
        g = np.clip(12.0 * (cur - prev) + rng.normal(0.0, 0.01, size=2), -1, 1)
        prev = cur
        feat = np.array([cur[0], cur[1], s, g[0], g[1]])
        if lost[t]:
            held = held * 0.95 if seen else np.zeros(5)
            o[t] = [0.0, *held[:2], held[2], *held[3:]]
        else:
            seen = True
            held = feat
            o[t] = [1.0, *feat[:2], feat[2], *feat[3:]]
    o = np.clip(o, st.OBS_LO, st.OBS_HI)
    return o.astype(np.float32)


def expert_labels(obs: np.ndarray) -> np.ndarray:
    """A smooth stand-in for the expert's command (only for the loss and gradient comparison)."""
    q, dx, dy, s = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3]
    v = np.stack([0.3 * np.tanh(3.0 * (0.3 - s)) * q, 0.3 * np.tanh(2.0 * dx), -0.2 * np.tanh(2.0 * dy)], axis=1)
    return v.astype(np.float32)


def exact_text(x: np.float32) -> str:
    """A float32 as the exact decimal of its double widening: the reader's parse-in-double-then-round
    gets the same float32 back with no double-rounding question."""
    return repr(float(x))


def write_csv(path: Path, header: List[str], rows: np.ndarray) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(exact_text(v) for v in r) + "\n")


def read_csv(path: Path) -> Dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def run_replay(snn: str, weights: Path, obs_csv: Path, out_csv: Path, targets: Optional[Path] = None,
               grad_out: Optional[Path] = None, config: Optional[Path] = None) -> Optional[dict]:
    cmd = [snn, "replay", "--weights", str(weights), "--obs", str(obs_csv), "--out", str(out_csv)]
    if targets is not None:
        cmd += ["--targets", str(targets)]
    if grad_out is not None:
        cmd += ["--grad-out", str(grad_out)]
    if config is not None:
        cmd += ["--config", str(config)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
    if targets is None:
        return None
    return json.loads(p.stderr.strip().splitlines()[-1])


def write_config(path: Path, model: st.SnnModelConfig, training: st.SnnTrainingConfig) -> None:
    """A `spikeservo-snn --config` file: the model section must equal the weights' own."""
    import dataclasses

    import yaml

    def plain(d):
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}

    doc = {
        "model": plain(dataclasses.asdict(model)),
        "training": {
            "truncation_steps": training.truncation_steps,
            "loss": plain(dataclasses.asdict(training.loss)),
            "optimiser": plain(dataclasses.asdict(training.optimiser)),
        },
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


class Case:
    def __init__(self, name: str):
        self.name = name
        self.ok = True
        self.notes: List[str] = []
        self.max_cmd = 0.0
        self.steps = 0
        self.spike_mismatch = 0

    def fail(self, msg: str) -> None:
        self.ok = False
        self.notes.append(msg)


def compare_forward(case: Case, policy: st.SnnPolicy, obs: np.ndarray, replay: Dict[str, np.ndarray],
                    label: str = "replay") -> Dict[str, torch.Tensor]:
    with torch.no_grad():
        out = policy(torch.from_numpy(obs))
    spikes = out["spikes"].numpy().astype(np.int64)
    cmd = out["cmd"].numpy().astype(np.float64)
    theirs_spikes = replay["spikes"].astype(np.int64)
    theirs_cmd = np.stack([replay["vx"], replay["vy"], replay["vz"]], axis=1)
    if len(theirs_spikes) != len(spikes):
        case.fail(f"{label}: {len(theirs_spikes)} rows for {len(spikes)} observations")
        return out
    bad = np.flatnonzero(spikes != theirs_spikes)
    case.spike_mismatch += len(bad)
    if len(bad):
        t = bad[0]
        case.fail(f"{label}: spike counts differ in {len(bad)} steps (first t={t}: torch {spikes[t]} vs {theirs_spikes[t]})")
    diff = float(np.max(np.abs(cmd - theirs_cmd)))
    case.max_cmd = max(case.max_cmd, diff)
    case.steps += len(spikes)
    if diff > CMD_TOL:
        case.fail(f"{label}: max |command difference| {diff:.3g} > {CMD_TOL}")
    return out


def compare_gradient(case: Case, policy: st.SnnPolicy, obs: np.ndarray, targets: np.ndarray,
                     training: st.SnnTrainingConfig, theirs_loss: dict, grad_file: Path) -> None:
    policy.zero_grad()
    out = policy(torch.from_numpy(obs), truncation_steps=training.truncation_steps)
    loss = st.episode_loss(out["cmd"], out["rbar"], torch.from_numpy(targets), training.loss)
    loss["total"].backward()
    for k_ours, k_theirs in (("total", "loss.total"), ("bc", "loss.bc"), ("jerk", "loss.jerk"), ("rate", "loss.rate"),
                             ("rbar", "rbar")):
        a, b = float(loss[k_ours]), float(theirs_loss[k_theirs])
        if abs(a - b) > LOSS_TOL * max(abs(b), 1e-6):
            case.fail(f"loss {k_ours}: torch {a:.9g} vs C++ {b:.9g}")
    theirs = st.load_safetensors(str(grad_file))
    worst = 0.0
    for name, p in policy.named_parameters():
        g, h = p.grad.detach().double(), theirs[name].double()
        scale = float(h.abs().max())
        rel = float((g - h).abs().max()) / scale if scale > 0 else float(g.abs().max())
        worst = max(worst, rel)
        if rel > GRAD_TOL:
            case.fail(f"gradient {name}: max difference {rel:.3g} of its largest entry")
    case.notes.append(f"loss {float(loss['total']):.6g} = C++'s, gradient max rel. diff {worst:.2g}")
    case.grad_rel = worst  # type: ignore[attr-defined]


def torch_case(name: str, tmp: Path, snn: str, model: st.SnnModelConfig, seed: int, steps: int,
               training: Optional[st.SnnTrainingConfig] = None, episodes: int = 2) -> Case:
    case = Case(name)
    torch.manual_seed(seed)
    policy = st.SnnPolicy(model)
    w = tmp / f"{name}.safetensors"
    st.save_safetensors(policy, str(w))
    cfg_file = None
    if training is not None:
        cfg_file = tmp / f"{name}.yaml"
        write_config(cfg_file, model, training)
    rng = np.random.default_rng(seed)
    for e in range(episodes):
        obs = servo_observations(rng, steps)
        o_csv, r_csv = tmp / f"{name}_{e}_O.csv", tmp / f"{name}_{e}_R.csv"
        write_csv(o_csv, ["q", "dx", "dy", "s", "gx", "gy"], obs)
        if e == 0:
            y = expert_labels(obs)
            y_csv, g_file = tmp / f"{name}_Y.csv", tmp / f"{name}_G.safetensors"
            write_csv(y_csv, ["vx", "vy", "vz"], y)
            theirs_loss = run_replay(snn, w, o_csv, r_csv, y_csv, g_file, cfg_file)
            compare_forward(case, policy, obs, read_csv(r_csv))
            compare_gradient(case, policy, obs, y, training or st.SnnTrainingConfig(), theirs_loss, g_file)
        else:
            run_replay(snn, w, o_csv, r_csv)
            compare_forward(case, policy, obs, read_csv(r_csv))
    return case


def cpp_init_case(tmp: Path, snn: str, seed: int, steps: int) -> Case:
    case = Case("cpp-init")
    w = tmp / "cpp_init.safetensors"
    subprocess.run([snn, "init", "--seed", str(seed), "--out", str(w)], check=True)
    policy = st.SnnPolicy.from_safetensors(str(w))
    obs = servo_observations(np.random.default_rng(seed + 7), steps)
    o_csv, r_csv = tmp / "cpp_init_O.csv", tmp / "cpp_init_R.csv"
    write_csv(o_csv, ["q", "dx", "dy", "s", "gx", "gy"], obs)
    run_replay(snn, w, o_csv, r_csv)
    compare_forward(case, policy, obs, read_csv(r_csv))
    # Saving what was loaded gives the C++ file back byte for byte.
    again = tmp / "cpp_init_again.safetensors"
    st.save_safetensors(policy, str(again))
    if again.read_bytes() != w.read_bytes():
        case.fail("torch's save of the loaded C++ weights is not byte-identical to the C++ file")
    else:
        case.notes.append("re-saved byte-identical")
    return case


def recorded_case(tmp: Path, snn: str) -> Optional[Case]:
    w, o_csv, flown = RECORDED / "eval_weights.safetensors", RECORDED / "eval_obs.csv", RECORDED / "eval_flown.csv"
    if not (w.exists() and o_csv.exists()):
        return None
    case = Case("learner-weights")
    policy = st.SnnPolicy.from_safetensors(str(w))
    rec = read_csv(o_csv)
    obs = np.stack([rec[k] for k in ("q", "dx", "dy", "s", "gx", "gy")], axis=1).astype(np.float32)
    r_csv = tmp / "recorded_R.csv"
    run_replay(snn, w, o_csv, r_csv)
    compare_forward(case, policy, obs, read_csv(r_csv))
    if flown.exists():
        # What snn_inference answered in flight (it clamps each observation; these are in range).
        compare_forward(case, policy, st.clamp_observation(obs), read_csv(flown), label="snn_inference in flight")
        case.notes.append(f"also = snn_inference's {len(obs)} recorded answers")
    again = tmp / "recorded_again.safetensors"
    st.save_safetensors(policy, str(again))
    if again.read_bytes() != w.read_bytes():
        case.fail("torch's save of the learner's weights is not byte-identical to the file")
    return case


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--snn", default=str(ROOT / "build" / "bin" / "spikeservo-snn"),
                    help="the spikeservo-snn binary (default: build/bin/spikeservo-snn of the project)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=300, help="control steps per synthetic episode")
    ap.add_argument("--keep", metavar="DIR", help="write the files into DIR and keep them")
    args = ap.parse_args(argv)
    if not os.access(args.snn, os.X_OK):
        print(f"check_replay: FAIL: {args.snn} is not an executable (build the project, or pass --snn)")
        return 1
    torch.set_num_threads(1)

    with tempfile.TemporaryDirectory(prefix="check-replay-") as scratch:
        tmp = Path(args.keep) if args.keep else Path(scratch)
        tmp.mkdir(parents=True, exist_ok=True)
        paper = st.SnnModelConfig(output_decay=0.0)
        odd = st.SnnModelConfig(proj_hidden=21, neurons=37, internal_steps=5, v_th=0.25, v_leak=0.02, v_reset=-0.05,
                                output_decay=0.7, output_stages=2, v_max_mps=(0.3, 0.4, 0.2), prime_steps=7)
        recipe = st.SnnTrainingConfig()  # the main job's loss (deploy/config/snn_learner.yaml)
        recipe.loss.rate_high, recipe.loss.rate_penalty = 0.15, "step"
        recipe.loss.jerk_weight, recipe.loss.rate_weight = 2.0, 1.0
        cases = [
            torch_case("default", tmp, args.snn, st.SnnModelConfig(), args.seed, args.steps),
            torch_case("paper-readout", tmp, args.snn, paper, args.seed + 1, args.steps),
            torch_case("two-stages-odd-sizes", tmp, args.snn, odd, args.seed + 2, args.steps, training=recipe),
            cpp_init_case(tmp, args.snn, args.seed + 3, args.steps),
        ]
        rec = recorded_case(tmp, args.snn)
        if rec is not None:
            cases.append(rec)

    for c in cases:
        status = "ok  " if c.ok else "FAIL"
        print(f"  {status} {c.name:22s} {c.steps:5d} steps, spikes equal: {'yes' if c.spike_mismatch == 0 else 'NO'}, "
              f"max |dcmd| {c.max_cmd:.2g} m/s" + ("; " + "; ".join(c.notes) if c.notes else ""))
    ok = all(c.ok for c in cases)
    steps = sum(c.steps for c in cases)
    worst = max(c.max_cmd for c in cases)
    grads = [getattr(c, "grad_rel") for c in cases if hasattr(c, "grad_rel")]
    verdict = "PASS" if ok else "FAIL"
    print(f"check_replay: {verdict}: {len(cases)} cases, {steps} control steps vs {args.snn}: spike counts "
          f"{'equal in every step' if all(c.spike_mismatch == 0 for c in cases) else 'DIFFER'}, max command difference "
          f"{worst:.2g} m/s (tolerance {CMD_TOL:g})" + (f", gradients within {max(grads):.2g} (relative)" if grads else ""))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
