#!/usr/bin/env python3
"""Behavioural cloning (and DAgger) of the expert into the SNN policy, in PyTorch.

The seed paper's Algorithm 1 in spirit, as the project's learner runs it (docs/training.md): every
episode is flown in `spikeservo.VectorEnv`, the observations and the expert's labels for them are
recorded, and the policy is trained on the episode by backpropagation through time with the
project's loss (docs/snn.md, "Losses"): an axis-weighted MSE to the expert's command after a warm-up
(`training.loss.bc_axis_weights` [1, 6, 3], `warmup_max_steps` 50, `warmup_fraction` 0.3), a jerk
term (`training.loss.jerk_weight` 0.02) and the spike-rate band regulariser
(`training.loss.rate_low` 0.05, `rate_high` 0.18, `rate_weight` 0.01, `rate_penalty` episode), with
the state detached every `training.truncation_steps` = 20 control steps and one Adam update per
episode (`training.optimiser`: lr 1e-4, weight decay 1e-6). Those are the paper's values, the C++
defaults; `--config deploy/config/snn_learner.yaml` trains with the main job's recipe instead.
Without --config the model is the one snn_inference runs (deploy/config/snn_inference.yaml, in the
environment's config directory), so the weights fly there.

Episode plans follow the C++ learner's `curriculum:` and `dagger:` sections (snn_learner.yaml, at
the top level as the learner reads them; services/snn_learner/src/learner_config.cpp
curriculum_steps and src/episode_planner.cpp EpisodePlanner::next):

- Curriculum. Episode i (0-based) of a run of E episodes (--episodes) is N_i control steps long:
  R = ramp_episodes if > 0 else E; f = min(1, i / (R - 1)) if R > 1, else 0 for i = 0 and 1
  after; N_i = round(start_steps + f (end_steps - start_steps)), rounded half away from zero
  (std::lround). The C++ defaults, used without a config or when a config lacks the keys, are the
  paper's 100 -> 600 steps over all episodes (ramp_episodes 0). The ramp spans this run's
  episodes, as `snn_learner --episodes N` (which overrides `episodes`) does; the config's
  `episodes` and `seed` keys are not read (use --episodes and --seed). `--steps N` flies every
  episode N steps; `--curriculum START:END[:RAMP]` sets the three keys.
- DAgger. From episode `dagger.start_episode` (0-based; --dagger-from) on, the torch policy flies
  with probability `dagger.beta` (--dagger): with `mode: episode` (--dagger-mode) one uniform draw
  u per episode, the SNN flying the whole episode if u < beta; with `mode: step` one draw per
  planned step, the SNN flying the steps whose draw is below beta. The draws are made for every
  episode (before start_episode and with beta 0 too), so beta and start_episode change who flies,
  never the episodes. They come from numpy's generator seeded with --seed, not the C++ xoshiro
  stream, so the same config flies different episodes with the SNN than the C++ learner does.
  The expert labels every step either way. Defaults (C++, paper): beta 0, the expert flies.

The environment is created once with the longest planned length (`env:steps`, one for all its
sub-environments) and each episode is ended at its own planned length, reported as `completed`
as physics reports a rollout that ran its num_steps: the same steps and labels as an environment
made with that length, without re-creating environments.

The weights are saved with the project's metadata (and `run.plan`, the plan as the C++ learner
writes it), so `spikeservo-snn replay` reproduces the torch commands and `deploy/up.sh fly-snn
--weights W` flies them when the model is snn_inference's (the default, or a --config whose model
section equals deploy/config/snn_inference.yaml's, as snn_learner.yaml's does).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/train_bc.py --episodes 200 --envs 2 --out bc.safetensors

Deterministic for a --seed: torch's and numpy's generators, the initial weights, the DAgger draws
and the episode seeds (episode e of the run is reset with seed + e) all derive from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import spikeservo_torch as st  # noqa: E402


# --------------------------------------------------------------------------------------------
# The episode plan: curriculum and DAgger, as services/snn_learner plans them


@dataclasses.dataclass
class CurriculumConfig:
    """snn_learner.yaml `curriculum:` (learner_config.hpp CurriculumConfig): the rollout length
    ramps linearly from start_steps to end_steps over the first ramp_episodes (0 = all of them)."""

    start_steps: int = 100  # paper Algorithm 1
    end_steps: int = 600  # paper Algorithm 1 (24 s at 25 Hz)
    ramp_episodes: int = 0

    def steps(self, index: int, episodes: int) -> int:
        """Rollout length of episode `index` (0-based) of a run of `episodes`: the C++
        curriculum_steps(), double arithmetic and std::lround included."""
        ramp = self.ramp_episodes if self.ramp_episodes > 0 else episodes
        f = 0.0 if index == 0 else 1.0  # a one-episode ramp starts and ends at once
        if ramp > 1:
            f = min(1.0, float(index) / float(ramp - 1))
        return _lround(float(self.start_steps) + f * (float(self.end_steps) - float(self.start_steps)))

    def validate(self) -> None:
        if self.start_steps <= 0 or self.end_steps <= 0:
            raise ValueError("curriculum.start_steps and curriculum.end_steps must be > 0")
        if self.ramp_episodes < 0:
            raise ValueError("curriculum.ramp_episodes must be >= 0")


@dataclasses.dataclass
class DaggerConfig:
    """snn_learner.yaml `dagger:` (learner_config.hpp DaggerConfig): from start_episode on the SNN
    flies with probability beta, the whole episode (mode episode) or each step (mode step)."""

    beta: float = 0.0  # 0 = the expert flies every step, as in the paper
    mode: str = "episode"
    start_episode: int = 0

    def validate(self) -> None:
        if not 0.0 <= self.beta <= 1.0:
            raise ValueError(f"dagger.beta must be in [0, 1], got {self.beta}")
        if self.mode not in ("episode", "step"):
            raise ValueError(f"dagger.mode must be episode or step, got {self.mode!r}")
        if self.start_episode < 0:
            raise ValueError("dagger.start_episode must be >= 0")


def _lround(x: float) -> int:
    """std::lround: the nearest integer, halves away from zero (Python's round() goes to even)."""
    r = math.floor(abs(x))
    if abs(x) - r >= 0.5:
        r += 1
    return int(math.copysign(r, x))


def _section(root: Mapping[str, Any], name: str, cls, path: str):
    raw = root.get(name)
    if raw is None:
        return cls()
    if not isinstance(raw, Mapping):
        raise ValueError(f"{path}: {name} must be a mapping")
    out = cls()
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key, value in raw.items():
        if key not in fields:
            raise ValueError(f"{path}: unknown key '{name}.{key}' (allowed here: {', '.join(fields)})")
        default = fields[key].default
        where = f"{path}: {name}.{key}"
        if isinstance(default, str):
            if not isinstance(value, str):
                raise ValueError(f"{where}: expected a string, got {value!r}")
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
                raise ValueError(f"{where}: expected an integer, got {value!r}")
            value = int(value)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{where}: expected a number, got {value!r}")
            value = float(value)
        setattr(out, key, value)
    return out


def load_plan_config(path: Optional[str]) -> Tuple[CurriculumConfig, DaggerConfig]:
    """The `curriculum:` and `dagger:` sections of a learner config (top level, as
    deploy/config/snn_learner.yaml has them); a missing section or key keeps the C++ default.
    None: the defaults."""
    if path is None:
        return CurriculumConfig(), DaggerConfig()
    import yaml  # PyYAML; only needed for config files

    with open(path, "r", encoding="utf-8") as f:
        root = yaml.safe_load(f) or {}
    if not isinstance(root, Mapping):
        root = {}
    curriculum = _section(root, "curriculum", CurriculumConfig, path)
    dagger = _section(root, "dagger", DaggerConfig, path)
    try:
        curriculum.validate()
        dagger.validate()
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return curriculum, dagger


@dataclasses.dataclass
class EpisodePlan:
    index: int  # 0-based position in the run
    steps: int  # planned rollout length (the curriculum)
    schedule: np.ndarray  # bool [steps]: the SNN flies step t where True

    @property
    def snn_steps(self) -> int:
        return int(self.schedule.sum())


def plan_episodes(episodes: int, curriculum: CurriculumConfig, dagger: DaggerConfig,
                  draws: np.random.Generator) -> List[EpisodePlan]:
    """The run's plans in order, as EpisodePlanner::next() makes them: the curriculum's length and
    the DAgger draws (one per episode, or one per planned step in step mode), drawn for every
    episode whatever beta and start_episode are."""
    plans = []
    for i in range(episodes):
        n = curriculum.steps(i, episodes)
        if dagger.mode == "episode":
            snn = bool(draws.random() < dagger.beta and i >= dagger.start_episode)
            schedule = np.full(n, snn, dtype=bool)
        else:
            u = draws.random(n)
            active = i >= dagger.start_episode and dagger.beta > 0.0
            schedule = (u < dagger.beta) & active
        plans.append(EpisodePlan(i, n, schedule))
    return plans


def plan_identity(seed: int, episodes: int, c: CurriculumConfig, d: DaggerConfig) -> str:
    """The plan as the C++ learner's `run.plan` metadata names it (SnnLearner::plan_identity)."""
    return (f"seed {seed}, {episodes} episodes, curriculum {c.start_steps}->{c.end_steps} over {c.ramp_episodes}, "
            f"dagger beta {st._yaml_scalar_text(float(d.beta))} per {d.mode} from {d.start_episode}")  # fmt's shortest form


# --------------------------------------------------------------------------------------------
# Training and rollouts


def train_episode(policy: st.SnnPolicy, optimiser: torch.optim.Optimizer, obs: np.ndarray, labels: np.ndarray,
                  training: st.SnnTrainingConfig) -> Dict[str, float]:
    """One update on one episode: forward over obs [T, 6], the episode loss against labels [T, 3]
    (the expert's commands, m/s), BPTT through the surrogate, one optimiser step. Observations are
    clamped to the camera's range as snn_inference clamps them. Returns the loss terms (before the
    update), the mean spike rate r̄ over the trained steps, T and N_w."""
    obs = np.asarray(obs)
    labels = np.asarray(labels)
    if obs.ndim != 2 or obs.shape[1] != st.OBS_DIM or len(obs) == 0:
        raise ValueError(f"obs must be [T, 6] with T >= 1, got {list(obs.shape)}")
    if labels.shape != (len(obs), st.CMD_DIM):
        raise ValueError(f"labels must be [T, 3] = [{len(obs)}, 3], got {list(labels.shape)}")
    if not np.isfinite(labels).all():
        raise ValueError("labels hold a non-finite value")
    o = torch.from_numpy(st.clamp_observation(obs))
    y = torch.from_numpy(labels.astype(np.float32))
    policy.train()
    optimiser.zero_grad(set_to_none=True)
    out = policy(o, truncation_steps=training.truncation_steps)
    loss = st.episode_loss(out["cmd"], out["rbar"], y, training.loss)
    loss["total"].backward()
    st.schedule_learning_rate(optimiser, training.optimiser)
    optimiser.step()
    return {k: float(v) for k, v in loss.items()}


class Episode:
    """One recorded episode: what the policy saw, what the expert said for it, and how many of its
    steps the torch policy flew."""

    def __init__(self, index: int, snn_flew: bool, planned_steps: int = 0):
        self.index = index
        self.snn_flew = snn_flew  # the SNN flew at least one step
        self.snn_steps = 0
        self.planned_steps = planned_steps
        self.obs: List[np.ndarray] = []
        self.labels: List[np.ndarray] = []
        self.outcome = ""

    def arrays(self) -> Tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.obs, dtype=np.float32), np.asarray(self.labels, dtype=np.float64)

    @property
    def driver(self) -> str:
        """E: the expert flew every step, S: the SNN did, M: both (per-step DAgger)."""
        if self.snn_steps == 0:
            return "E"
        return "S" if self.snn_steps == len(self.obs) else "M"


def rollout_batch(venv, first_index: int, count: int, snn_flies: Sequence[Union[bool, np.ndarray]],
                  controller: st.SnnController, seed: int, max_steps: Union[int, Sequence[int]]) -> List[Episode]:
    """Flies one episode in each of the first `count` sub-environments of `venv` (all n are stepped;
    the rest are ignored), from venv.reset(seed=seed).

    snn_flies[k] says who flies episode k: a bool for the whole episode, or a bool array with one
    entry per step (per-step DAgger; at least max_steps[k] long). The expert's action flies a step
    unless the entry is True, then the torch policy does; it is stepped every step of the batch
    once it flies anywhere in it (its state carried, reset at the batch start), as snn_inference
    runs on every State. max_steps is the planned length, one for all or one per episode: an
    episode still running after that many steps is ended there (outcome "completed", as physics
    reports a rollout that ran its num_steps). A sub-environment's episode otherwise ends at its
    first terminated or truncated; with Gymnasium's next_step autoreset its following steps
    belong to the next episode and are ignored (their actions are never non-finite)."""
    limits = [int(max_steps)] * count if np.ndim(max_steps) == 0 else [int(m) for m in max_steps]
    if len(limits) != count or min(limits, default=1) < 1:
        raise ValueError(f"max_steps: one length >= 1 for all or per episode ({count}), got {max_steps!r}")
    schedules = []
    for k in range(count):
        s = np.asarray(snn_flies[k], dtype=bool)
        s = np.full(limits[k], bool(s)) if s.ndim == 0 else s.reshape(-1)
        if len(s) < limits[k]:
            raise ValueError(f"snn_flies[{k}]: a schedule of {len(s)} steps for an episode of {limits[k]}")
        schedules.append(s)
    obs, info = venv.reset(seed=seed)
    n = len(obs)
    if "expert_action" not in info:
        raise KeyError("VectorEnv.reset() info has no 'expert_action': the label of the first observation is needed")
    expert = np.asarray(info["expert_action"], dtype=np.float64)
    controller.reset()
    run_policy = any(s[:m].any() for s, m in zip(schedules, limits))  # else the policy never runs: labels only
    episodes = [Episode(first_index + k, bool(schedules[k][:limits[k]].any()), limits[k]) for k in range(count)]
    done = np.zeros(n, dtype=bool)
    done[count:] = True
    while not done.all():
        action = expert.copy()
        snn = controller(obs) if run_policy else None
        for k in np.flatnonzero(~done):
            ep = episodes[k]
            if snn is not None and schedules[k][len(ep.obs)]:
                action[k] = snn[k]
                ep.snn_steps += 1
            ep.obs.append(np.asarray(obs[k], dtype=np.float32))
            ep.labels.append(expert[k].copy())
        # An ended environment's row is ignored (next_step autoreset), but its terminal label is NaN,
        # which VectorEnv refuses in any row.
        action[done & ~np.isfinite(action).all(axis=1)] = 0.0
        obs, _reward, terminated, truncated, info = venv.step(action)
        expert = np.asarray(info["expert_action"], dtype=np.float64)
        ended = (np.asarray(terminated) | np.asarray(truncated)) & ~done
        outcomes = info.get("outcome")
        for k in np.flatnonzero(ended):
            episodes[k].outcome = str(outcomes[k]) if outcomes is not None else ("terminated" if terminated[k] else "truncated")
        done |= ended
        # The planned length: the environment, made with the longest, runs on; the episode ends here.
        for k in np.flatnonzero(~done[:count]):
            if len(episodes[k].obs) >= limits[k]:
                episodes[k].outcome = "completed"
                done[k] = True
    return episodes


def make_vector_env(spikeservo, n: int, threads, camera: bool, seed: int, config_dir, steps: int):
    """spikeservo.VectorEnv(n, threads, camera, seed, config_dir, steps). A module whose VectorEnv
    takes the episode length as an override instead (set=["env:steps=N"]) gets it that way."""
    params = inspect.signature(spikeservo.VectorEnv).parameters
    kw = dict(threads=threads, camera=camera, seed=seed, config_dir=config_dir)
    if "steps" in params:
        kw["steps"] = steps
    elif "set" in params:
        kw["set"] = [f"env:steps={steps}"]
    return spikeservo.VectorEnv(n, **kw)


# --------------------------------------------------------------------------------------------
# Command line


def _parse_curriculum(text: str) -> CurriculumConfig:
    parts = text.split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        vals = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:END or START:END:RAMP (integers), got {text!r}") from None
    c = CurriculumConfig(*vals)
    try:
        c.validate()
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return c


def inference_config(config_dir: Optional[str]) -> Path:
    """snn_inference.yaml of the config directory the environment uses (VectorEnv's default:
    $SPIKESERVO_CONFIG_DIR, else the repository's deploy/config)."""
    root = config_dir or os.environ.get("SPIKESERVO_CONFIG_DIR") or Path(__file__).resolve().parents[2] / "deploy" / "config"
    return Path(root) / "snn_inference.yaml"


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description="Behavioural cloning / DAgger of the expert into the torch SNN policy.")
    ap.add_argument("--episodes", type=int, default=100,
                    help="episodes to fly and train on (default 100); the curriculum ramps over them unless "
                         "ramp_episodes is set, as snn_learner --episodes")
    ap.add_argument("--envs", type=int, default=2, help="sub-environments flown at once: one episode batch (default 2)")
    ap.add_argument("--config", default=None,
                    help="YAML with the SNN's model and training sections (top level or under snn:) and the learner's "
                         "curriculum: and dagger: sections (top level), e.g. deploy/config/snn_learner.yaml; "
                         "default: snn_inference's model (its config in the environment's config directory) and "
                         "the paper's training values, the C++ defaults")
    ap.add_argument("--steps", type=int, default=None, metavar="N",
                    help="fly every episode N control steps (a flat curriculum N:N); default: the curriculum")
    ap.add_argument("--curriculum", type=_parse_curriculum, default=None, metavar="START:END[:RAMP]",
                    help="rollout lengths from START to END steps over the first RAMP episodes (0 or absent: all); "
                         "default: the config's curriculum, else 100:600 (paper, C++ default)")
    ap.add_argument("--dagger", type=float, default=None, metavar="BETA",
                    help="probability that the torch policy flies (dagger.beta; default: the config's, else 0: the "
                         "expert always flies)")
    ap.add_argument("--dagger-from", type=int, default=None, metavar="EPISODE",
                    help="first episode, 0-based, at which the policy may fly (dagger.start_episode; default: the "
                         "config's, else 0)")
    ap.add_argument("--dagger-mode", choices=("episode", "step"), default=None,
                    help="one draw per episode or per step (dagger.mode; default: the config's, else episode)")
    ap.add_argument("--seed", type=int, default=1, help="initial weights, DAgger draws, episode seeds (default 1)")
    ap.add_argument("--out", default="bc.safetensors", help="weights file to write (default bc.safetensors)")
    ap.add_argument("--lr", type=float, default=None, help="Adam learning rate (default training.optimiser.lr, 1e-4)")
    ap.add_argument("--epochs", type=int, default=1,
                    help="updates per recorded episode, passes over each batch (default 1: Algorithm 1's one per episode)")
    ap.add_argument("--init", default=None, metavar="W", help="start from these weights instead of a seeded init")
    ap.add_argument("--config-dir", default=None, help="the environment's config directory (VectorEnv config_dir)")
    ap.add_argument("--threads", type=int, default=None, help="VectorEnv threads (default: the module's)")
    args = ap.parse_args(argv)
    if args.episodes < 1 or args.envs < 1 or args.epochs < 1 or (args.steps is not None and args.steps < 1):
        ap.error("--episodes, --envs, --steps and --epochs must be at least 1")
    if args.steps is not None and args.curriculum is not None:
        ap.error("--steps N is the curriculum N:N; give one of --steps and --curriculum")
    if args.dagger is not None and not 0.0 <= args.dagger <= 1.0:
        ap.error("--dagger takes a probability in [0, 1]")
    if args.dagger_from is not None and args.dagger_from < 0:
        ap.error("--dagger-from takes an episode index >= 0")
    return args


def resolve_plan(args: argparse.Namespace) -> Tuple[CurriculumConfig, DaggerConfig]:
    """The config's curriculum and DAgger (or the C++ defaults), with the command line's overrides."""
    curriculum, dagger = load_plan_config(args.config)
    if args.steps is not None:
        curriculum = CurriculumConfig(args.steps, args.steps, 0)
    elif args.curriculum is not None:
        curriculum = args.curriculum
    if args.dagger is not None:
        dagger.beta = args.dagger
    if args.dagger_from is not None:
        dagger.start_episode = args.dagger_from
    if args.dagger_mode is not None:
        dagger.mode = args.dagger_mode
    curriculum.validate()
    dagger.validate()
    return curriculum, dagger


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    import spikeservo  # PYTHONPATH=build/python

    model_cfg, training = st.load_config(args.config)
    if args.config is None:  # the model the environment's snn_inference runs, so the weights fly there
        model_cfg, _ = st.load_config(str(inference_config(args.config_dir)))
    curriculum, dagger = resolve_plan(args)
    if args.lr is not None:
        training.optimiser.lr = args.lr
        try:
            training.optimiser.validate()  # --lr below a decaying config's lr_final is refused
        except ValueError as e:
            raise SystemExit(f"train_bc.py: --lr {args.lr:g}: {e}") from None
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    torch.set_num_threads(1)  # deterministic and light; the environment uses the other core
    if args.init:
        policy = st.SnnPolicy.from_safetensors(args.init, expected=model_cfg if args.config else None)
    else:
        policy = st.SnnPolicy(model_cfg)
    optimiser = st.make_optimiser(policy, training.optimiser)
    controller = st.SnnController(policy)
    plans = plan_episodes(args.episodes, curriculum, dagger, np.random.default_rng(args.seed))
    longest = max(p.steps for p in plans)

    venv = make_vector_env(spikeservo, args.envs, threads=args.threads, camera=True, seed=args.seed,
                           config_dir=args.config_dir, steps=longest)
    batches = (args.episodes + args.envs - 1) // args.envs
    trained = 0
    t_start = time.monotonic()
    ramp = curriculum.ramp_episodes or args.episodes
    opt_cfg = training.optimiser
    lr_decay = (f" (to {opt_cfg.lr_final:g} on a half cosine over updates {opt_cfg.lr_decay_start_episode}-"
                f"{opt_cfg.lr_decay_start_episode + opt_cfg.lr_decay_episodes})" if opt_cfg.lr_decay_episodes else "")
    print(f"train_bc: {args.episodes} episodes in {batches} batches of {args.envs}, curriculum "
          f"{curriculum.start_steps} -> {curriculum.end_steps} steps over {ramp} episodes "
          f"({sum(p.steps for p in plans)} control steps), DAgger beta {dagger.beta:g} per {dagger.mode} from episode "
          f"{dagger.start_episode}, seed {args.seed}, lr {training.optimiser.lr:g}{lr_decay}, epochs {args.epochs}, "
          f"loss bc {training.loss.bc_weight:g} jerk {training.loss.jerk_weight:g} rate {training.loss.rate_weight:g} "
          f"in [{training.loss.rate_low:g}, {training.loss.rate_high:g}] ({training.loss.rate_penalty})", flush=True)
    for b in range(batches):
        t0 = time.monotonic()
        first = b * args.envs
        batch = plans[first:first + args.envs]
        count = len(batch)
        policy.eval()
        episodes = rollout_batch(venv, first, count, [p.schedule for p in batch], controller, seed=args.seed + first,
                                 max_steps=[p.steps for p in batch])
        losses: List[Dict[str, float]] = []
        for epoch in range(args.epochs):
            losses = []
            for ep in episodes:
                obs, labels = ep.arrays()
                if len(obs) == 0:
                    continue
                losses.append(train_episode(policy, optimiser, obs, labels, training))
        trained += len(losses)
        mean = {k: float(np.mean([l[k] for l in losses])) for k in ("total", "bc", "jerk", "rate", "rbar")} if losses else {}
        lengths = "+".join(str(len(e.obs)) for e in episodes)
        planned = "+".join(str(p.steps) for p in batch)
        if planned != lengths:
            lengths += f" of {planned}"
        who = "".join(e.driver for e in episodes)
        outcomes = ",".join(e.outcome or "?" for e in episodes)
        print(f"batch {b + 1}/{batches}: episodes {first + 1}-{first + count} flown by {who}, steps {lengths}, "
              f"loss {mean.get('total', float('nan')):.5g} (bc {mean.get('bc', float('nan')):.4g}, "
              f"jerk {mean.get('jerk', float('nan')):.3g}, rate {mean.get('rate', float('nan')):.3g}), "
              f"rbar {mean.get('rbar', float('nan')):.3f}, {outcomes}, {time.monotonic() - t0:.1f} s", flush=True)
    close = getattr(venv, "close", None)
    if callable(close):
        close()
    st.save_safetensors(policy, args.out, metadata={"run.episodes_trained": str(trained),
                                                   "run.plan": plan_identity(args.seed, args.episodes, curriculum, dagger),
                                                   "run.trainer": "examples/python/train_bc.py"})
    print(f"train_bc: wrote {args.out} after {trained} episode updates in {time.monotonic() - t_start:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
