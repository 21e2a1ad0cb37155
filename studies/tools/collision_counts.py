"""Which embodiment's actions the online collisions of a training run come from: per quarter of
the run's episodes (in file order, i.e. training order), the collision steps whose action was a
base action and those whose action was an arm action.

  python studies/tools/collision_counts.py runs/sweep_oarm30k/obstacle_arm_mmdirector_s0
"""
from _args import arguments, integer
import glob
import os

import numpy as np

from mmdirector.sim import actions as A


def counts(run, parts=4):
    """[(base, arm)] collision steps per part of the run's episodes, in training order."""
    files = sorted(glob.glob(os.path.join(run, "episodes", "*.npz")))
    if not files:
        raise SystemExit(f"{run}: no episodes/*.npz")
    per = []
    for f in files:
        with np.load(f) as d:
            hit = d["collision"] > 0.5  # collision[t] comes with action[t], the step that caused it
            base = A.GROUP[d["action"].argmax(-1)] == A.BASE
        per.append((int((hit & base).sum()), int((hit & ~base).sum())))
    return [tuple(int(x) for x in chunk.sum(0)) for chunk in np.array_split(np.array(per), parts)]


def main(run, parts=4):
    rows = counts(run, parts)
    base, arm = (sum(r[i] for r in rows) for i in (0, 1))
    print(f"{run}: collision steps with a base action {base}, with an arm action {arm}")
    for i, (b, a) in enumerate(rows):
        print(f"  part {i + 1} of {parts} of the episodes: base {b}, arm {a}")
    return rows


if __name__ == "__main__":
    args = arguments(__doc__, 1, 2)
    main(args[0], integer(args[1], "episodes") if len(args) > 1 else 4)
