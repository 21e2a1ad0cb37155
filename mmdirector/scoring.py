"""Selection scores against the oracle, numpy only: shared by the trainer's evaluations
(train/episodes.py), `mmdirector analyze selection` and the reports (experiments/metrics.py).
Episodes are per-decision arrays: "selected" (1 = arm), "goal_distance_2d" [m], "length"."""
from __future__ import annotations

import numpy as np

from mmdirector.paper import NEAR_GOAL_M


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple:
    """Wilson score interval (95 % for z = 1.96) of a success rate from n Bernoulli episodes:
    50 episodes at 0.74 give about (0.60, 0.84), so targets like 0.8 need a few hundred."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))


def arm_selection_stats(trajectories: list, near: float = NEAR_GOAL_M) -> dict:
    """Table II's arm-selection numbers over trajectories, each {"selected", "goal_distance_2d"}
    (per decision) and "length".

    arm_near_mean: each trajectory's share of arm selections with a base-goal 2-D distance below
    `near` (the paper's 0.8 m), averaged over the first_arm_trajectories that select the arm: our
    reading of the paper's "average proportion of arm selection near the goal" (its brackets, printed
    in the first-arm-ratio column, count the trajectories it averages over).
    arm_near_share: the same share pooled over all arm_selections (arm_near of them near), so a
    trajectory that holds the arm far from the goal for many steps weighs by its steps.
    first_arm_ratio: the first arm selection's index over the trajectory length, averaged over
    the same trajectories."""
    nan = float("nan")
    arm = [np.asarray(t["selected"]) == 1 for t in trajectories]
    near_ = [np.asarray(t["goal_distance_2d"]) < near for t in trajectories]
    used = [i for i, a in enumerate(arm) if a.any()]
    n_arm = int(sum(a.sum() for a in arm))
    n_near = int(sum((a & d).sum() for a, d in zip(arm, near_)))
    ratios = [int(np.argmax(arm[i])) / trajectories[i]["length"] for i in used]
    return {"arm_selections": n_arm, "arm_near": n_near, "arm_near_share": n_near / n_arm if n_arm else nan,
            "arm_near_mean": float(np.mean([near_[i][arm[i]].mean() for i in used])) if used else nan,
            "first_arm_ratio": float(np.mean(ratios)) if ratios else nan, "first_arm_trajectories": len(ratios)}


def agreement(arm, reachable) -> dict:
    """Precision and recall of "arm selected" against an oracle's labels, per decision: arm (N,)
    and reachable (N,) bool. precision = both / arm_selections, recall = both / reachable (nan
    where the count under it is 0), with the counts behind them (decisions, arm_selections,
    reachable, both)."""
    arm, reach = np.asarray(arm, bool).ravel(), np.asarray(reachable, bool).ravel()
    if arm.shape != reach.shape:
        raise ValueError(f"agreement: {arm.size} selections against {reach.size} oracle labels")
    both, n_arm, n_reach = int((arm & reach).sum()), int(arm.sum()), int(reach.sum())
    return {"decisions": int(arm.size), "arm_selections": n_arm, "reachable": n_reach, "both": both,
            "precision": both / n_arm if n_arm else float("nan"), "recall": both / n_reach if n_reach else float("nan")}
