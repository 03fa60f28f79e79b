#!/usr/bin/env python3
"""Flies a Python policy through the project's evaluation and prints its metrics.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/evaluate_policy.py --weights bc.safetensors
    PYTHONPATH=build/python /usr/bin/python3 examples/python/evaluate_policy.py --policy mypolicies:hover

`--weights W` flies the torch SNN loaded from W (spikeservo_torch.SnnController: stepped one
control step at a time, its LIF state and leaky output carried from step to step and reset at
each episode start, observations clamped, as snn_inference runs it). `--policy module:function`
(or `path/to/file.py:function`) flies any callable that maps observations [q, dx, dy, s, gx, gy]
to world-frame velocity commands [vx, vy, vz] in m/s; `--policy-factory module:function` names a
function returning a fresh policy, one per environment (for a policy with state; its reset(), if
it has one, is called at each episode start).

`spikeservo.evaluate_policy` flies the held-out poses with the policy and with the expert; the
summary (the JSON of `spikeservo evaluate`'s summary.json, the policy under "snn") is written to
--out and its markdown table printed.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import inspect
import json
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
import spikeservo_torch as st  # noqa: E402


def load_callable(spec: str) -> Callable:
    """'module:function' (importable, or relative to the working directory) or 'file.py:function'."""
    if ":" not in spec:
        raise SystemExit(f"--policy wants module:function, got '{spec}'")
    mod_name, attr = spec.rsplit(":", 1)
    if mod_name.endswith(".py"):
        path = Path(mod_name).resolve()
        s = importlib.util.spec_from_file_location(path.stem, path)
        if s is None or s.loader is None:
            raise SystemExit(f"--policy: cannot load {path}")
        module = importlib.util.module_from_spec(s)
        s.loader.exec_module(module)
    else:
        if "" not in sys.path:
            sys.path.insert(0, "")
        module = importlib.import_module(mod_name)
    obj = module
    for part in attr.split("."):
        obj = getattr(obj, part)
    if not callable(obj):
        raise SystemExit(f"--policy: {spec} is not callable")
    return obj


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description="Evaluate a Python policy on the project's held-out poses.")
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--weights", help="safetensors weights: fly the torch SNN policy")
    which.add_argument("--policy", help="module:function (or file.py:function), any obs -> action callable")
    which.add_argument("--policy-factory", metavar="MODULE:FUNCTION",
                       help="a function returning a fresh policy: one per environment, for a stateful policy")
    ap.add_argument("--poses", type=int, default=50, help="held-out poses (default 50)")
    ap.add_argument("--seed", type=int, default=1000, help="evaluation seed (default 1000, the project's held-out set)")
    ap.add_argument("--steps", type=int, default=600, help="control steps per pose (default 600)")
    ap.add_argument("--envs", type=int, default=2, help="poses flown at once (default 2)")
    ap.add_argument("--config-dir", default=None, help="the environment's config directory")
    ap.add_argument("--out", default="summary.json", help="summary JSON to write (default summary.json)")
    return ap.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    import spikeservo  # PYTHONPATH=build/python

    kwargs = dict(poses=args.poses, seed=args.seed, steps=args.steps, envs=args.envs, config_dir=args.config_dir)
    if args.weights:
        model = st.SnnPolicy.from_safetensors(args.weights)
        what = f"torch SNN from {args.weights}"
        if "policy_factory" in inspect.signature(spikeservo.evaluate_policy).parameters:
            # One controller (one LIF state) per environment, reset by the module at each run's start.
            kwargs["policy_factory"] = lambda: st.SnnController(model)
        else:
            kwargs["policy"] = st.SnnController(model)  # one state per row of a batch
    elif args.policy_factory:
        kwargs["policy_factory"] = load_callable(args.policy_factory)
        what = f"policies from {args.policy_factory}"
    else:
        kwargs["policy"] = load_callable(args.policy)
        what = args.policy
    print(f"evaluate_policy: {what} on {args.poses} poses (seed {args.seed}, {args.steps} steps, {args.envs} envs)",
          flush=True)
    summary = spikeservo.evaluate_policy(**kwargs)
    print(spikeservo.summary_markdown(summary))
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    print(f"evaluate_policy: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
