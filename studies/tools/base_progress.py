"""Does the base approach the goal at all? For a run folder: how many of its training episodes
(the replay's episodes/) ever got the task reward, and, per evaluation traces file, the median
2-D base-goal distance at the start, at the closest point and at the end of the episodes, and
how many episodes ever stood at a pose the oracle calls reachable.

  python studies/tools/base_progress.py RUN_DIR [RUN_DIR/eval_traces/final_00030020.npz ...]
"""
from _args import arguments
import os

import numpy as np

from mmdirector.data.episodes import EpisodeError, list_episodes
from mmdirector.experiments.runs import episodes


def training_successes(run: str) -> dict:
    try:
        files = list_episodes(os.path.join(run, "episodes"))
    except EpisodeError as e:
        raise SystemExit(f"{run}: no training episodes ({e})") from None
    rewarded = 0
    for path in files:
        with np.load(path) as f:
            rewarded += bool((f["reward"] > 0.5).any())
    return {"training_episodes": len(files), "with_task_reward": rewarded}


def distances(path: str) -> dict:
    with np.load(path) as f:
        eps = episodes(dict(f))
    d = [np.asarray(e["goal_distance_2d"], float) for e in eps]
    return {"episodes": len(eps),
            "start_m": round(float(np.median([x[0] for x in d])), 2),
            "closest_m": round(float(np.median([x.min() for x in d])), 2),
            "end_m": round(float(np.median([x[-1] for x in d])), 2),
            "reached_reachable_pose": int(sum(e["reachable"] is not None and bool(e["reachable"].any()) for e in eps))}


if __name__ == "__main__":
    args = arguments(__doc__, 1)
    print(args[0], training_successes(args[0]))
    for p in args[1:]:
        print(p, distances(p))
