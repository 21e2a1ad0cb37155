"""Where the time of one training iteration goes: world-model update, imagination (the shared
rollout that also gives predictive reachability), policy updates, and environment + acting.

    .venv/bin/python benchmarks/train_iteration.py [--preset cpu] [--threads 2] [--repeats 5] [--starts 0] [--amp]

Uses synthetic replay batches of the preset's shape (random uint8 images; the cost does not depend
on the pixel values) and a real environment for the acting loop. Writes
results/train_iteration_<preset>[_amp].json and .md: medians over `repeats`, plus one iteration's cost at
the run's default train_ratio (updates per environment step).
"""
import argparse
import dataclasses
import json
import os
import statistics
import time

import numpy as np
import torch

import mmdirector
from mmdirector.agent import Agent
from mmdirector.behavior.config import BehaviorConfig
from mmdirector.data.replay import to_torch
from mmdirector.experiments.tables import count
from mmdirector.sim import actions
from mmdirector.train.configuration import BEHAVIOR_PRESETS
from mmdirector.train.options import TrainOptions
from mmdirector.worldmodel.presets import resolve


def synthetic_batch(cfg, num_rays, rng):
    B, T, R = cfg.batch_size, cfg.seq_len, cfg.resolution
    act = np.eye(actions.NUM_ACTIONS, dtype=np.float32)[rng.integers(0, actions.NUM_ACTIONS, (B, T))]
    first = np.zeros((B, T), bool)
    first[:, 0] = True
    return {"image": rng.integers(0, 255, (B, T, R, R, 3), dtype=np.uint8),
            "depth": rng.integers(0, 255, (B, T, R, R, 1), dtype=np.uint8),
            "proprio": rng.standard_normal((B, T, 3 + actions.NUM_ACTIONS)).astype(np.float32),
            "rays": rng.random((B, T, num_rays)).astype(np.float32), "action": act,
            "reward": (rng.random((B, T)) < 0.05).astype(np.float32), "collision": np.zeros((B, T), np.float32),
            "is_first": first, "is_last": np.zeros((B, T), bool), "is_terminal": np.zeros((B, T), bool),
            "mask": np.zeros((B, T, 2), np.float32), "is_demo": np.ones((B, T), bool)}


def timed(fn, repeats):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--starts", type=int, default=-1, help="imagination starts; -1 = the preset's default")
    ap.add_argument("--env", default="empty")
    ap.add_argument("--amp", action="store_true", help="bf16 autocast (the preset's amp=true; train.wm.amp=true)")
    ap.add_argument("--out", default="results")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    cfg = dataclasses.replace(resolve(args.preset), amp=args.amp)
    beh = dataclasses.replace(BehaviorConfig(), **BEHAVIOR_PRESETS[args.preset])
    if args.starts >= 0:
        beh = dataclasses.replace(beh, starts=args.starts)
    env = mmdirector.make_env(args.env, resolution=cfg.resolution)
    agent = Agent(cfg, beh, env.num_rays)
    batch = to_torch(synthetic_batch(cfg, env.num_rays, rng))
    agent.wm.train_step(batch)  # warm-up
    post = {}

    def wm_update():
        post["s"] = agent.wm.train_step(batch)[1]

    t_wm = timed(wm_update, args.repeats)
    start = {k: v.flatten(0, 1) for k, v in post["s"].items()}
    if beh.starts:
        start = {k: v[: beh.starts] for k, v in start.items()}
    t_imag = timed(lambda: agent.beh.imagine(agent.wm, start), args.repeats)
    t_beh = timed(lambda: agent.beh.train_step(agent.wm, start), args.repeats)
    obs, _ = env.reset(seed=0)
    carry = None

    def act_and_step():
        nonlocal obs, carry
        a, carry, _ = agent.act(obs, carry, carry is None, greedy=False)
        obs = env.step(a)[0]

    t_step = timed(lambda: [act_and_step() for _ in range(50)], args.repeats) / 50
    t_env = timed(lambda: [env.step(int(rng.integers(32))) for _ in range(50)], args.repeats) / 50
    ratio = TrainOptions().train_ratio
    per_step_updates = ratio / (cfg.batch_size * cfg.seq_len)
    update = t_wm + t_beh
    rows = {
        "world_model_update_s": t_wm,
        "imagination_rollout_s (gives predictive reachability)": t_imag,
        "policy_updates_s (excl. imagination)": t_beh - t_imag,
        "behaviour_total_s": t_beh,
        "update_total_s": update,
        "env_step_s": t_env,
        "act_plus_env_step_s": t_step,
        "agent_act_s": t_step - t_env,
    }
    per_env_step = t_step + per_step_updates * update
    meta = {"command": f"python benchmarks/train_iteration.py --preset {args.preset} --threads {args.threads} "
                       f"--repeats {args.repeats} --starts {args.starts}" + (" --amp" if args.amp else ""),
            "preset": args.preset, "amp": args.amp, "threads": args.threads, "imagination_starts": int(start["deter"].shape[0]),
            "batch": [cfg.batch_size, cfg.seq_len], "train_ratio": ratio, "updates_per_env_step": per_step_updates,
            "seconds_per_env_step_at_train_ratio": per_env_step,
            "env_steps_per_hour_at_train_ratio": 3600 / per_env_step}
    os.makedirs(args.out, exist_ok=True)
    base = os.path.join(args.out, f"train_iteration_{args.preset}" + ("_amp" if args.amp else ""))
    with open(base + ".json", "w") as f:
        json.dump({"meta": meta, "median_seconds": rows}, f, indent=2)
    with open(base + ".md", "w") as f:
        f.write(f"# One training iteration, preset `{args.preset}`\n\n`{meta['command']}`\n\n")
        f.write(f"Imagination starts {meta['imagination_starts']}, batch {cfg.batch_size} x {cfg.seq_len}, "
                f"{count(args.threads, 'thread')}, {'bf16 autocast' if args.amp else 'fp32'}. Medians of {args.repeats} repeats.\n\n| part | seconds | share of an update |\n|---|---|---|\n")
        for k, v in rows.items():
            f.write(f"| {k} | {v:.4f} | {v / update:.0%} |\n")
        f.write(f"\nAt train_ratio {ratio}: {per_step_updates:.4f} updates per environment step, "
                f"{per_env_step:.3f} s per environment step, about {3600 / per_env_step:.0f} environment steps per hour.\n")
    print(json.dumps({"meta": meta, "median_seconds": rows}, indent=2))


if __name__ == "__main__":
    main()
