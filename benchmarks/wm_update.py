"""Time of one world-model update per preset, and its achieved GFLOP/s against this machine's
matmul rate measured in the same run.

    .venv/bin/python benchmarks/wm_update.py [--presets tiny,cpu,paper] [--repeats 7] [--amp]
        [--set cpu:resolution=32,cnn_depth=24 ...] [--out results/wm_update]

For each preset: a random batch of the preset's shape (B x T, images at its resolution), two
warm-up updates, then the median of `repeats` timed updates (`train_step`: forward, backward,
clipping, AdamW). FLOPs of one update come from torch.utils.flop_counter.FlopCounterMode
(matmuls and convolutions, forward + backward). The floor is the update's FLOPs at the measured
peak matmul rate (fp32, or bf16 with --amp); "x floor" says how many times slower the update is.
Other processes on the machine inflate the times: the load average is recorded with the figures.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import time

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from mmdirector.data.replay import to_torch
from mmdirector.sim import actions
from mmdirector.worldmodel.model import WorldModel
from mmdirector.worldmodel.networks import param_count
from mmdirector.worldmodel.presets import PRESETS


def matmul_rate(dtype, n=2048, repeats=10) -> float:
    """Median GFLOP/s of an n x n matmul."""
    a, b = torch.randn(n, n, dtype=dtype), torch.randn(n, n, dtype=dtype)
    for _ in range(3):
        a @ b
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t)
    return 2 * n ** 3 / statistics.median(times) / 1e9


def random_batch(cfg, num_rays=0, seed=0) -> dict:
    rng = np.random.default_rng(seed)
    B, T, R, A = cfg.batch_size, cfg.seq_len, cfg.resolution, actions.NUM_ACTIONS
    is_first = np.zeros((B, T), bool)
    is_first[:, 0] = True
    return to_torch({
        "image": rng.integers(0, 256, (B, T, R, R, 3), dtype=np.uint8),
        "depth": rng.integers(0, 256, (B, T, R, R, 1), dtype=np.uint8),
        "proprio": rng.uniform(-1, 1, (B, T, 3 + A)).astype(np.float32),
        "rays": rng.uniform(0, 1, (B, T, num_rays)).astype(np.float32),
        "action": np.eye(A, dtype=np.float32)[rng.integers(0, A, (B, T))], "is_first": is_first,
        "reward": (rng.random((B, T)) < 0.02).astype(np.float32), "collision": np.zeros((B, T), np.float32)})


def measure(name, cfg, repeats, num_rays=32) -> dict:
    torch.manual_seed(0)
    wm = WorldModel(cfg, num_rays=num_rays)
    batch = random_batch(cfg, num_rays)
    for _ in range(2):
        wm.train_step(batch)
    with FlopCounterMode(display=False) as counter:
        wm.train_step(batch)
    flops = counter.get_total_flops()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        wm.train_step(batch)
        times.append(time.perf_counter() - t)
    med = statistics.median(times)
    return {"preset": name, "params_M": round(param_count(wm) / 1e6, 3), "batch": [cfg.batch_size, cfg.seq_len],
            "resolution": cfg.resolution, "deter": cfg.deter, "stoch": [cfg.stoch, cfg.classes],
            "hidden": cfg.hidden, "cnn_depth": cfg.cnn_depth, "amp": cfg.amp,
            "update_s_median": round(med, 4), "update_s_min": round(min(times), 4), "repeats": repeats,
            "gflop_per_update": round(flops / 1e9, 2), "achieved_gflops": round(flops / med / 1e9, 1)}


def parse_set(items) -> dict:
    """['cpu:resolution=32,cnn_depth=24'] -> {'cpu': {'resolution': 32, 'cnn_depth': 24}}."""
    out = {}
    for item in items or []:
        name, _, assignments = item.partition(":")
        cfg = PRESETS[name.split("@")[0]]
        for pair in assignments.split(","):
            k, v = pair.split("=")
            tp = type(getattr(cfg, k))
            out.setdefault(name, {})[k] = (v.lower() in ("1", "true")) if tp is bool else tp(v)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", default="tiny,cpu,paper")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--paper-repeats", type=int, default=3, help="repeats for the (slow) paper preset")
    ap.add_argument("--amp", action="store_true", help="also time each preset with bf16 autocast")
    ap.add_argument("--set", nargs="*", help="variants NAME[@tag]:key=value,... of a preset")
    ap.add_argument("--out", default="results/wm_update")
    args = ap.parse_args()
    load0 = os.getloadavg()
    rates = {"fp32": round(matmul_rate(torch.float32), 1), "bf16": round(matmul_rate(torch.bfloat16), 1)}
    print(f"matmul GFLOP/s: {rates}")
    variants = [(n, PRESETS[n]) for n in args.presets.split(",") if n]
    variants += [(n, dataclasses.replace(PRESETS[n.split('@')[0]], **kw)) for n, kw in parse_set(args.set).items()]
    rows = []
    for name, cfg in variants:
        for amp in ([False, True] if args.amp else [False]):
            c = dataclasses.replace(cfg, amp=amp)
            row = measure(name, c, args.paper_repeats if name == "paper" else args.repeats)
            floor = row["gflop_per_update"] / rates["bf16" if amp else "fp32"]
            row["floor_s"] = round(floor, 4)
            row["x_floor"] = round(row["update_s_median"] / floor, 1)
            row["share_of_peak"] = round(floor / row["update_s_median"], 3)
            rows.append(row)
            print(json.dumps(row))
    result = {"machine": {"cpu": _cpu_name(), "threads": torch.get_num_threads(), "torch": torch.__version__,
                          "python": platform.python_version(), "loadavg_start": load0,
                          "loadavg_end": os.getloadavg()},
              "matmul_gflops_2048": rates, "updates": rows,
              "command": "python benchmarks/wm_update.py " + " ".join(_argv())}
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out + ".json", "w") as f:
        json.dump(result, f, indent=2)
    with open(args.out + ".md", "w") as f:
        f.write(_markdown(result))
    print(f"wrote {args.out}.json and {args.out}.md")


def _markdown(r) -> str:
    m = r["machine"]
    lines = ["# World-model update time", "",
             f"`{r['command']}` on {m['cpu']}, {m['threads']} threads, torch {m['torch']}; "
             f"load average {m['loadavg_start'][0]:.2f} at the start, {m['loadavg_end'][0]:.2f} at the end "
             f"(other processes inflate the times).", "",
             f"Peak matmul (2048 x 2048, median): fp32 {r['matmul_gflops_2048']['fp32']} GFLOP/s, "
             f"bf16 {r['matmul_gflops_2048']['bf16']} GFLOP/s. Floor = FLOPs / peak rate of the update's dtype.", "",
             "| preset | params (M) | B x T | res | deter | stoch | amp | update s (median) | GFLOP/update | "
             "achieved GFLOP/s | floor s | x floor |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for u in r["updates"]:
        lines.append(f"| {u['preset']} | {u['params_M']} | {u['batch'][0]} x {u['batch'][1]} | {u['resolution']} | "
                     f"{u['deter']} | {u['stoch'][0]} x {u['stoch'][1]} | {'bf16' if u['amp'] else 'fp32'} | "
                     f"{u['update_s_median']} | {u['gflop_per_update']} | {u['achieved_gflops']} | "
                     f"{u['floor_s']} | {u['x_floor']} |")
    return "\n".join(lines) + "\n"


def _cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _argv():
    import sys
    return sys.argv[1:]


if __name__ == "__main__":
    main()
