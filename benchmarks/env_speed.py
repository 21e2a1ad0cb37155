"""Environment steps per second with 64 x 64 RGB-D rendering, single process and vectorised.

    .venv/bin/python benchmarks/env_speed.py [--steps 600] [--repeats 5]

Writes results/env_speed.json and results/env_speed.md. Single-process figures are the median of
`repeats` runs of `steps` random-action steps (resets included); the vectorised figure runs
gymnasium's AsyncVectorEnv with one worker per core. Also times the camera render alone.
"""
import argparse
import json
import os
import platform
import statistics
import time

import gymnasium as gym
import numpy as np

import mmdirector
from mmdirector.sim.scenes import SCENES


def single(name, steps, repeats, seed=0):
    env = mmdirector.make_env(name)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    rates = []
    for _ in range(repeats):
        acts = rng.integers(0, env.action_space.n, steps)
        t = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        rates.append(steps / (time.perf_counter() - t))
    w = env.world
    render = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(100):
            w._state = None
            w.render(env.base_pose, env.q)
        render.append((time.perf_counter() - t) / 100 * 1e3)
    env.close()
    return statistics.median(rates), statistics.median(render)


def vectorised(name, steps, workers):
    env_id = SCENES[name].env_id
    vec = gym.vector.AsyncVectorEnv([lambda: gym.make(env_id)] * workers)
    vec.reset(seed=list(range(workers)))
    rng = np.random.default_rng(0)
    for _ in range(20):  # warm up
        vec.step(rng.integers(0, 32, workers))
    t = time.perf_counter()
    for _ in range(steps // workers):
        vec.step(rng.integers(0, 32, workers))
    rate = (steps // workers) * workers / (time.perf_counter() - t)
    vec.close()
    return rate


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--out", default="results")
    args = ap.parse_args()
    rows = {}
    load_before = os.getloadavg()[0]
    for name in SCENES:
        rate, render_ms = single(name, args.steps, args.repeats)
        vec = vectorised(name, args.steps * 2, args.workers)
        rows[name] = {"steps_per_s_single": round(rate, 1), "render_ms_median": round(render_ms, 3),
                      f"steps_per_s_async_{args.workers}_workers": round(vec, 1)}
        print(name, rows[name], flush=True)
    meta = {"command": "python benchmarks/env_speed.py " + f"--steps {args.steps} --repeats {args.repeats} --workers {args.workers}",
            "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
            "resolution": 64, "target": ">= 500 steps/s per core in empty and obstacle scenes",
            "load_average_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)]}
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "env_speed.json"), "w") as f:
        json.dump({"meta": meta, "results": rows}, f, indent=2)
    with open(os.path.join(args.out, "env_speed.md"), "w") as f:
        f.write(f"# Environment speed\n\n`{meta['command']}` on {meta['machine']}, 64 x 64 RGB-D, random actions. 1-minute load average before / after: {meta['load_average_1min']} (other jobs on the machine slow every figure).\n\n")
        f.write(f"| env | steps/s, 1 process (median of {args.repeats}) | render ms (median) | steps/s, AsyncVectorEnv x{args.workers} |\n|---|---|---|---|\n")
        for n, r in rows.items():
            f.write(f"| {n} | {r['steps_per_s_single']} | {r['render_ms_median']} | {r[f'steps_per_s_async_{args.workers}_workers']} |\n")


if __name__ == "__main__":
    main()
