"""The README's demonstration table from the datasets' metadata.json files.

    python scripts/demo_stats.py data/demos            # one row per <env>/metadata.json below it (scene files too)
    python scripts/demo_stats.py --handover DEMO_DIR [...]

Prints a markdown table: demos (rejected attempts), base and arm stage lengths min/mean/max,
goal-in-view fraction, and the generation time with the workers it used. With --handover, per
demo folder (episode_*.npz beside its metadata.json): where the expert hands over to the arm, the
base-goal distance at the first arm step (range, median, how many beyond 0.6 and 0.7 m), the
largest yaw error there against the yaw that aims the arm's plane at the goal, and how often the
expert takes each arm action.
"""
from _args import arguments
import collections
import glob
import json
import os
import sys

import numpy as np

from mmdirector.sim import actions
from mmdirector.sim.reachability import aim_error
from mmdirector.sim.scenes import SCENES, get_scene


def main(root):
    rows = []
    own = sorted(d for d in os.listdir(root) if d not in SCENES and os.path.isfile(os.path.join(root, d, "metadata.json")))
    for env in [*SCENES, *own]:  # the built-in scenes in their order, then any scene of one's own
        path = os.path.join(root, env, "metadata.json")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            m = json.load(f)
        s = m["stage_lengths"]
        span = lambda k: f"{s[k]['min']} / {s[k]['mean']:.1f} / {s[k]['max']}"
        rows.append(f"| {env} | {m['episodes']} ({m['rejected_attempts']}) | {span('base')} | {span('arm')} "
                    f"| {m['goal_in_view_fraction']:.2f} | {m['seconds']:.1f} s, {m['options']['workers']} worker(s) |")
    if not rows:
        sys.exit(f"demo_stats: no <env>/metadata.json under {root!r}")
    print("| env | demos (rejected attempts) | base steps min/mean/max | arm steps min/mean/max | goal in view | time |")
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))


def handover(folder: str) -> dict:
    """{"distance": array, "yaw_error": array} (|radians|) at each demo's first arm step, and
    "arm_actions": Counter of the arm actions' names over the demos (the expert's own steps: those
    an `expert` key marks false are left out); the goal is that of the scene its metadata.json
    names."""
    path = os.path.join(folder, "metadata.json")
    try:
        with open(path) as f:
            meta = json.load(f)
        goal = np.asarray(get_scene(meta.get("scene_file", meta["environment"])).goal)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"demo_stats: {path}: no readable metadata with a known 'environment' ({e!r})")
    files = sorted(glob.glob(os.path.join(folder, "episode_*.npz")))
    if not files:
        sys.exit(f"demo_stats: no episode_*.npz in {folder!r}")
    dist, yaw, arm = [], [], collections.Counter()
    for name in files:
        with np.load(name) as z:
            a = z["action"].argmax(-1)
            own = z["expert"] if "expert" in z.files else np.ones(len(a), bool)
            i = int(np.argmax(actions.GROUP[a] == actions.ARM))
            pose = z["priv_base_pose"][i]
        arm.update(actions.NAMES[k] for k in a[i:][own[i:] & (actions.GROUP[a[i:]] == actions.ARM)])
        dist.append(float(np.hypot(*(pose[:2] - goal[:2]))))
        yaw.append(abs(float(aim_error(pose, goal))))
    return {"distance": np.array(dist), "yaw_error": np.array(yaw), "arm_actions": arm}


if __name__ == "__main__":
    handover_form = "--handover" in sys.argv[1:]
    args = arguments(__doc__, 1, None if handover_form else 1, flags=("--handover",))
    folders = [a for a in args if not a.startswith("--")]
    if not handover_form:
        main(folders[0])  # one dataset root
    else:
        for d in folders:
            h = handover(d)
            dist = h["distance"]
            print(f"{d}: {len(dist)} demos hand over at {dist.min():.2f}-{dist.max():.2f} m (median {np.median(dist):.2f}; "
                  f"{(dist > 0.6).sum()} beyond 0.6 m, {(dist > 0.7).sum()} beyond 0.7 m), "
                  f"|yaw error| at most {h['yaw_error'].max():.3f} rad")
            print("  arm actions: " + ", ".join(f"{n} {c}" for n, c in h["arm_actions"].most_common()))
