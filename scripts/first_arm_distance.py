"""Success by the base-goal distance at the first arm selection, in a traces file: where the
selector hands over to the arm, and how often the arm stage begun there reaches the goal (an arm
worker that fails from the rim of the reachable disc shows in the outer bins). With --yaw, also
the episodes whose first arm selection has the base turned more than 0.15 rad from the yaw that
aims the arm's plane at the goal (the scene's goal, from RUN_DIR/config.json), and their successes.

  python scripts/first_arm_distance.py [--yaw] RUN_DIR/eval_traces/eval_00030000.npz [...]
"""
from _args import arguments, bad_input_exits

import numpy as np

from mmdirector.experiments.runs import episodes, trace_config
from mmdirector.sim.actions import ARM
from mmdirector.sim.reachability import aim_error
from mmdirector.sim.scenes import get_scene

BINS = (0.0, 0.5, 0.6, 0.7, 0.8, np.inf)  # metres; the paper's near rule is < 0.8 m
YAW_LIMIT = 0.15  # [rad] the expert's demos end within 0.11 rad of the aim (scripts/demo_stats.py --handover)


def load(path: str) -> list:
    """The trace's episodes (experiments.runs.episodes)."""
    with np.load(path) as f:
        return episodes(dict(f))


def by_first_arm_distance(path: str, cut: list | None = None) -> list:
    """[(low, high, episodes, successes)] per bin of the first arm selection's 2-D distance, over
    the episodes that select the arm; the last row (nan, nan, n, s) counts those that never do."""
    cut = load(path) if cut is None else cut
    first = [np.flatnonzero(e["selected"] == ARM)[:1] for e in cut]
    won = np.array([bool(e["success"]) for e in cut], bool)
    some = np.array([len(i) > 0 for i in first], bool)
    dist = np.array([float(e["goal_distance_2d"][i[0]]) for e, i in zip(cut, first) if len(i)])
    n, _ = np.histogram(dist, BINS)
    s, _ = np.histogram(dist[won[some]], BINS)
    rows = [(lo, hi, int(a), int(b)) for lo, hi, a, b in zip(BINS[:-1], BINS[1:], n, s)]
    never = (int((~some).sum()), int((won & ~some).sum()))
    return rows + [(float("nan"), float("nan"), *never)]


def by_first_arm_yaw(path: str, limit: float = YAW_LIMIT, cut: list | None = None) -> dict:
    """{"off": (episodes, successes), "on": (episodes, successes)} over the episodes that select the
    arm: |aim_error| at the first arm selection above limit ("off") or not, against the goal of the
    run's scene (trace_config)."""
    goal = get_scene(trace_config(path)["env"]).goal
    cut = load(path) if cut is None else cut
    first = [(e, np.flatnonzero(e["selected"] == ARM)) for e in cut]
    err = np.array([abs(aim_error(e["base_pose"][i[0]], goal)) for e, i in first if len(i)])
    won = np.array([e["success"] for e, i in first if len(i)], bool)
    off = err > limit
    return {"off": (int(off.sum()), int((won & off).sum())), "on": (int((~off).sum()), int((won & ~off).sum()))}


if __name__ == "__main__":
    args = arguments(__doc__, 1, flags=("--yaw",))
    for p in (a for a in args if not a.startswith("--")):
        print(p)
        cut = load(p)  # read once for both tables
        for lo, hi, n, s in by_first_arm_distance(p, cut):
            where = "no arm selection" if np.isnan(lo) else f"first arm at {lo:.1f}-{hi:.1f} m"
            print(f"  {where}: {n} episodes, {s} successful" + (f" ({s / n:.2f})" if n else ""))
        if "--yaw" in args:
            with bad_input_exits():
                y = by_first_arm_yaw(p, cut=cut)
            print(f"  first arm with |yaw error| > {YAW_LIMIT} rad: {y['off'][0]} episodes, {y['off'][1]} successful; "
                  f"<= {YAW_LIMIT} rad: {y['on'][0]}, {y['on'][1]} successful")
