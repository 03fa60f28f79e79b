"""Flies an action file (header vx,vy,vz; row k answers State(k)) through spikeservo.VisualServoEnv
and writes every State as `spikeservo episode --record` does, one JSON line each: the Python side of
tests/python_env_test.cpp."""

import argparse
import csv
import json

import numpy as np
import spikeservo

KEYS = ("episode_id", "step", "sim_time_s", "p_W", "v_W", "q_WB", "omega_B", "applied_v_W", "active_source",
        "crashed", "out_of_bounds", "watchdog")


def line(info, terminal):
    out = {}
    for k in KEYS:
        v = info[k]
        out[k] = v.tolist() if isinstance(v, np.ndarray) else v
    out["terminal"] = terminal
    return json.dumps(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--actions", required=True)
    ap.add_argument("--record", required=True)
    a = ap.parse_args()
    with open(a.actions, newline="") as f:
        rows = [[float(x) for x in (r["vx"], r["vy"], r["vz"])] for r in csv.DictReader(f)]
    env = spikeservo.VisualServoEnv(seed=a.seed, set=[f"env:steps={a.steps}"])
    _, info = env.reset()
    with open(a.record, "w") as out:
        out.write(line(info, False) + "\n")
        for k in range(a.steps):
            _, _, terminated, truncated, info = env.step(np.array(rows[k]))
            out.write(line(info, terminated or truncated) + "\n")
            if terminated or truncated:
                break
    env.close()


if __name__ == "__main__":
    main()
