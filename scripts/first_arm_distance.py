"""Success by the base-goal distance at the first arm selection, in a traces file: where the
selector hands over to the arm, and how often the arm stage begun there reaches the goal (an arm
worker that fails from the rim of the reachable disc shows in the outer bins).

  python scripts/first_arm_distance.py RUN_DIR/eval_traces/eval_00030000.npz [...]
"""
from _args import arguments

import numpy as np

from mmdirector.experiments.runs import episodes
from mmdirector.sim.actions import ARM

BINS = (0.0, 0.5, 0.6, 0.7, 0.8, np.inf)  # metres; the paper's near rule is < 0.8 m


def by_first_arm_distance(path: str) -> list:
    """[(low, high, episodes, successes)] per bin of the first arm selection's 2-D distance, over
    the episodes that select the arm; the last row (nan, nan, n, s) counts those that never do."""
    with np.load(path) as f:
        cut = episodes(dict(f))
    first = [np.flatnonzero(e["selected"] == ARM)[:1] for e in cut]
    won = np.array([bool(e["success"]) for e in cut], bool)
    some = np.array([len(i) > 0 for i in first], bool)
    dist = np.array([float(e["goal_distance_2d"][i[0]]) for e, i in zip(cut, first) if len(i)])
    n, _ = np.histogram(dist, BINS)
    s, _ = np.histogram(dist[won[some]], BINS)
    rows = [(lo, hi, int(a), int(b)) for lo, hi, a, b in zip(BINS[:-1], BINS[1:], n, s)]
    never = (int((~some).sum()), int((won & ~some).sum()))
    return rows + [(float("nan"), float("nan"), *never)]


if __name__ == "__main__":
    for p in arguments(__doc__, 1):
        print(p)
        for lo, hi, n, s in by_first_arm_distance(p):
            where = "no arm selection" if np.isnan(lo) else f"first arm at {lo:.1f}-{hi:.1f} m"
            print(f"  {where}: {n} episodes, {s} successful" + (f" ({s / n:.2f})" if n else ""))
