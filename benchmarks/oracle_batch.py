"""The ground-truth oracle over an evaluation's decisions: one pose at a time (`ik`, what
`reachable` did before it called `reachable_many`) against reachable_many.

    .venv/bin/python benchmarks/oracle_batch.py [--poses 2000] [--repeats 3]

`mmdirector eval` asks the oracle about every decision of every episode (about 19000 for 200
ObstacleBase episodes) to score the selection against it. This times both methods on the first
`poses` base poses of a committed evaluation trace (ObstacleBase, MMDirector seed 0: the real
mix of far, rim and near poses), checks that their answers agree, and writes
results/oracle_batch.json and results/oracle_batch.md (medians over `repeats`).
"""
import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

import mmdirector

TRACE = "studies/sweep_obase30k/runs/obstacle_base_mmdirector_s0/eval_traces/eval_00030000.npz"


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    trace = np.load(TRACE)
    poses = trace["base_pose"][: a.poses].astype(np.float64)
    env = mmdirector.make_env("obstacle_base").unwrapped
    tol = env.oracle.tolerance  # one pose at a time: ik() checks every solution in tolerance
    t_single, single = timed(lambda: np.array([len(e) > 0 and e[0] <= tol for _, e in map(env.oracle.ik, poses)]),
                             a.repeats)
    t_many, many = timed(lambda: env.reachable_many(poses), a.repeats)
    if not (single == many).all():
        raise SystemExit("reachable_many disagrees with ik: not a benchmark, a bug")
    res = {"poses": len(poses), "reachable_poses": int(single.sum()), "repeats": a.repeats,
           "single_pose_s": t_single, "reachable_many_s": t_many, "speedup": t_single / t_many,
           "trace": TRACE, "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}
    os.makedirs("results", exist_ok=True)
    with open("results/oracle_batch.json", "w") as f:
        json.dump(res, f, indent=1)
    with open("results/oracle_batch.md", "w") as f:
        f.write("# The oracle over an evaluation's decisions\n\n"
                f"`.venv/bin/python benchmarks/oracle_batch.py --poses {a.poses} --repeats {a.repeats}`; "
                f"{res['machine']}; medians of {a.repeats}. The first {len(poses)} base poses of `{TRACE}` "
                f"({res['reachable_poses']} of them reachable); both methods give the same answers.\n\n"
                "| method | seconds | ms per pose |\n|---|---|---|\n"
                f"| one pose at a time (`ik`, the former `reachable`) | {t_single:.2f} | {1e3 * t_single / len(poses):.2f} |\n"
                f"| `reachable_many` | {t_many:.2f} | {1e3 * t_many / len(poses):.2f} |\n\n"
                f"Speed-up {res['speedup']:.1f}x.\n")
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
