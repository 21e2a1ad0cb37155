"""The arm selections that Table II's near shares do not count (2-D base-goal distance >= 0.8 m)
in a traces file: how many, at which distances, and how many of them the oracle calls reachable
(a far selection the oracle accepts is the 0.8 m rule's miss, not the selector's), and the pooled
near share within the successful and within the failed episodes (with the number of arm selections).

  python scripts/far_arm_selections.py RUN_DIR/eval_traces/eval_00030005.npz [...]
"""
from _args import arguments

import numpy as np

from mmdirector.paper import NEAR_GOAL_M
from mmdirector.experiments.runs import episodes
from mmdirector.sim.actions import ARM
from mmdirector.experiments.metrics import arm_selection_stats


def far_selections(path: str) -> dict:
    with np.load(path) as f:
        trace = dict(f)
    arm = trace["selected"] == ARM
    dist, reachable = trace["goal_distance_2d"], trace["reachable"].astype(bool)
    has_episodes = "episode" in trace and "success" in trace
    episode = trace["episode"] if "episode" in trace else np.zeros(len(arm), int)
    far = arm & (dist >= NEAR_GOAL_M)
    out = {"arm_selections": int(arm.sum()), "far": int(far.sum()), "far_oracle_reachable": int((far & reachable).sum())}
    if far.any():
        out["far_distance_m"] = {"min": round(float(dist[far].min()), 3), "median": round(float(np.median(dist[far])), 3),
                                 "max": round(float(dist[far].max()), 3)}
    # arm stages that start far: one long stage held out of reach counts once here, every step above
    prev_arm = np.r_[False, arm[:-1] & (episode[:-1] == episode[1:])]
    out["far_stage_starts"] = int((far & ~prev_arm).sum())
    if has_episodes:  # the pooled near share within the successful and within the failed episodes
        cut = episodes(trace)
        for name, want in (("successful", True), ("failed", False)):
            stats = arm_selection_stats([e for e in cut if e["success"] == want], NEAR_GOAL_M)
            n = stats["arm_selections"]
            out[f"near_share_{name}"] = (round(stats["arm_near_share"], 3) if n else None, n)
    return out


if __name__ == "__main__":
    for p in arguments(__doc__, 1):
        print(p, far_selections(p))
