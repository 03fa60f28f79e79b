"""Environment steps/s from Python, against the same environments stepped from C++ (env_bench) in
the same run: one VisualServoEnv and VectorEnv(2), VectorEnv(4), each with and without the camera.
The difference per step is what Python and the binding cost.

    PYTHONPATH=build/python /usr/bin/python3 services/python/bench/env_bench.py [--seconds 3] [--cpp build/bin/env_bench]
"""

import argparse
import json
import os
import subprocess
import time

import numpy as np

import spikeservo

CONTROL_HZ = 25.0


def actions(n, k):
    # env_bench's actions, so both fly the same trajectories (the camera's cost depends on the view)
    return (0.2 * np.sin(0.01 * k + np.arange(3 * n))).reshape(n, 3)


def python_rate(n, camera, seconds):
    if n == 1:
        env = spikeservo.VisualServoEnv(camera=camera, seed=1)
        env.reset()
        step = lambda a: env.step(a[0])  # noqa: E731
    else:
        env = spikeservo.VectorEnv(n, camera=camera, seed=1)
        env.reset()
        step = env.step
    table = [actions(n, k) for k in range(100000)]
    done = 0
    k = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(50):
            out = step(table[k % 100000])
            k += 1
            if n == 1 and (out[2] or out[3]):
                env.reset()
        done += 50
    elapsed = time.perf_counter() - t0
    env.close()
    return done * n / elapsed


def cpp_rates(binary, seconds):
    if not os.path.exists(binary):
        return {}
    out = subprocess.run([binary, "--benchmark_format=json", f"--benchmark_min_time={seconds}"], check=True,
                         capture_output=True, text=True).stdout
    rates = {}
    for b in json.loads(out)["benchmarks"]:
        parts = dict(p.split(":") for p in b["name"].split("/")[1:] if ":" in p)
        rates[(int(parts["envs"]), parts["camera"] == "1")] = b["env_steps_per_s"]
    return rates


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--cpp", default=os.path.join(os.environ.get("SPIKESERVO_BUILD_DIR", "build"), "bin", "env_bench"))
    a = ap.parse_args()
    cpp = cpp_rates(a.cpp, a.seconds)
    print("| environments | camera | Python env steps/s | × real time | C++ env steps/s | Python cost per env step |")
    print("|---|---|---|---|---|---|")
    for camera in (False, True):
        for n in (1, 2, 4):
            py = python_rate(n, camera, a.seconds)
            c = cpp.get((n, camera))
            extra = f"{1e6 * (1 / py - 1 / c):+.1f} µs" if c else "—"
            name = "VisualServoEnv" if n == 1 else f"VectorEnv({n})"
            print(f"| {name} | {'yes' if camera else 'no'} | {py:,.0f} | {py / CONTROL_HZ:,.0f} | "
                  f"{c:,.0f} | {extra} |" if c else f"| {name} | {'yes' if camera else 'no'} | {py:,.0f} | "
                  f"{py / CONTROL_HZ:,.0f} | — | — |", flush=True)


if __name__ == "__main__":
    main()
