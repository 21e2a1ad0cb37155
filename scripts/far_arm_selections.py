"""The arm selections that Table II's near share does not count (2-D base-goal distance >= 0.8 m)
in a traces file: how many, at which distances, and how many of them the oracle calls reachable
(a far selection the oracle accepts is the 0.8 m rule's miss, not the selector's).

  python scripts/far_arm_selections.py RUN_DIR/eval_traces/eval_00030005.npz [...]
"""
import sys

import numpy as np

from mmdirector.experiments.paper import NEAR_GOAL_M
from mmdirector.sim.actions import ARM


def far_selections(path: str) -> dict:
    with np.load(path) as f:
        arm = f["selected"] == ARM
        dist, reachable = f["goal_distance_2d"], f["reachable"].astype(bool)
    far = arm & (dist >= NEAR_GOAL_M)
    out = {"arm_selections": int(arm.sum()), "far": int(far.sum()), "far_oracle_reachable": int((far & reachable).sum())}
    if far.any():
        out["far_distance_m"] = {"min": round(float(dist[far].min()), 3), "median": round(float(np.median(dist[far])), 3),
                                 "max": round(float(dist[far].max()), 3)}
    return out


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(p, far_selections(p))
