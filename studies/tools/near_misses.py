"""How close the hand came in the failed episodes of an evaluation's traces: each failed episode
that selects the arm is replayed in the simulator (same scene, start area and start seed, the
traced actions), and its smallest fingertip-goal distance from the first arm selection on is
binned against the 0.1 m success radius. A failure whose hand ends 0.10-0.12 m from the goal is
a near miss (the world model's 64 px view cannot tell it from a success); one that never comes
within 0.2 m is an arm stage gone wrong. Per episode (--list): the base-goal distance and the yaw
error (against the yaw that aims the arm's plane at the goal) at the first arm selection, the
smallest hand distance, the oracle's shortest arm path from that pose (steps; - where none), the
oracle's path from where the hand came closest (steps left: the arm and base there) and the arm
actions taken and the steps the selector gave the arm; without --list, the failed episodes
counted by steps left. For comparison, the successful
episodes' steps from the first arm selection to the success (median; from the trace alone).

  python studies/tools/near_misses.py [--list] RUN_DIR/eval_traces/eval_00030000.npz [...]

The scene and start area come from RUN_DIR/config.json; a replay that does not start where the
trace does stops with an error naming the file and the episode.
"""
from _args import arguments, bad_input_exits
import collections

import numpy as np

from mmdirector.experiments.runs import episodes, trace_config
from mmdirector.sim import actions
from mmdirector.sim.env import SUCCESS_RADIUS, MMDirectorEnv
from mmdirector.sim.reachability import aim_error

BINS = (SUCCESS_RADIUS, 0.12, 0.15, 0.2, np.inf)  # metres


def load(trace_path: str) -> list:
    """The trace's episodes (experiments.runs.episodes)."""
    with np.load(trace_path) as f:
        return episodes(dict(f))


def replay(trace_path: str, cut: list | None = None) -> list:
    """[dict] per failed episode with an arm selection: episode, distance and yaw_error at the
    first arm selection, min_hand (smallest fingertip-goal distance from then on), plan (oracle
    arm path length or None), left (the oracle's arm path length from the arm and base where the hand
    came closest, or None; left_plan: its actions' names), arm (the arm actions' names, in order), arm_steps (steps with the arm
    selected). cut: the trace's episodes where the caller has loaded them."""
    cfg = trace_config(trace_path)
    env = MMDirectorEnv(cfg["env"], start_area=cfg.get("start_area", "far"), mode="eval",
                        max_steps=cfg.get("eval_length") or None, render_mode=None)
    cut = load(trace_path) if cut is None else cut
    if cut and (cut[0]["seed"] is None or cut[0]["action"] is None):
        raise SystemExit(f"{trace_path}: the trace has no start seeds or actions (an older trace); it cannot be replayed")
    rows = []
    try:
        for i, e in enumerate(cut):
            arm = np.flatnonzero(e["selected"] == actions.ARM)
            if bool(e["success"]) or not len(arm):
                continue
            env.reset(seed=int(e["seed"]))
            if not np.allclose(env.base_pose, e["base_pose"][0], atol=1e-6):
                raise SystemExit(f"{trace_path}: episode {i} starts at {e['base_pose'][0].round(3).tolist()}, its "
                                 f"replay at {env.base_pose.round(3).tolist()} (another scene or start area?)")
            hand, closest, best = [], None, np.inf
            for t, a in enumerate(e["action"]):
                hand.append(env.step(int(a))[4]["ee_goal_distance"])
                if t >= arm[0] and hand[-1] <= best:  # the closest hand from the first arm selection on
                    best, closest = hand[-1], (env.base_pose.copy(), actions.lattice_offset(env.q))
            pose = e["base_pose"][arm[0]]
            plan = env.oracle.plan_arm(pose)
            left = env.oracle.plan_arm(closest[0], start=closest[1])
            rows.append({
                "episode": i, "distance": float(e["goal_distance_2d"][arm[0]]),
                "yaw_error": float(aim_error(pose, env.goal)),
                "min_hand": float(min(hand[arm[0]:])), "plan": None if plan is None else len(plan),
                "left": None if left is None else len(left),
                "left_plan": [] if left is None else [actions.NAMES[a] for a in left],
                "arm": [actions.NAMES[a] for a in e["action"] if actions.GROUP[a] == actions.ARM],
                "arm_steps": len(arm)})
    finally:
        env.close()
    return rows


def successful_arm_stages(cut: list) -> list:
    """Per successful episode of a trace's episodes (load) that selects the arm: the steps from its
    first arm selection to the episode's end (its success), from the trace alone."""
    return [len(e["selected"]) - int(np.flatnonzero(e["selected"] == actions.ARM)[0])
            for e in cut if e["success"] and (e["selected"] == actions.ARM).any()]


def binned(rows) -> list:
    """[(low, high, count)] of the rows' min_hand over BINS."""
    n, _ = np.histogram([r["min_hand"] for r in rows], BINS)
    return [(lo, hi, int(c)) for lo, hi, c in zip(BINS[:-1], BINS[1:], n)]


if __name__ == "__main__":
    args = arguments(__doc__, 1, flags=("--list",))
    for p in (a for a in args if not a.startswith("--")):
        cut = load(p)
        with bad_input_exits():
            rows = replay(p, cut)
        print(f"{p}: {len(rows)} failed episodes with an arm selection")
        for lo, hi, n in binned(rows):
            print(f"  closest hand {lo:.2f}-{hi:.2f} m: {n}")
        left = collections.Counter("none" if r["left"] is None else min(r["left"], 3) for r in rows)
        print("  oracle steps left from the closest hand: " + ", ".join(
            f"{'3+' if k == 3 else k}: {left[k]}" for k in (1, 2, 3, "none") if left[k]))
        won = successful_arm_stages(cut)
        if won:
            print(f"  {len(won)} successful episodes with an arm selection: {np.median(won):g} steps (median) "
                  f"from the first arm selection to the success")
        if "--list" in args:
            for r in rows:
                arm = " ".join(r["arm"][:8]) + (" ..." if len(r["arm"]) > 8 else "")
                print(f"  episode {r['episode']:3d}: first arm at {r['distance']:.3f} m, yaw error {r['yaw_error']:+.2f}, "
                      f"closest hand {r['min_hand']:.3f} m, oracle path {r['plan'] if r['plan'] is not None else '-'}, "
                      f"steps left {r['left'] if r['left'] is not None else '-'}"
                      f"{' (' + ' '.join(r['left_plan'][:3]) + ')' if r['left_plan'] else ''}, "
                      f"{r['arm_steps']} arm steps; {arm}")
