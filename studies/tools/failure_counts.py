"""The paper's failure breakdown (mmdirector.experiments.metrics.failure_kind) for any traces file
(the same as `mmdirector analyze failures traces=... held=true`),
e.g. one 200-episode evaluation that `mmdirector eval` writes (`mmdirector report
evaluation=eval` gives the same counts pooled per agent).

  python studies/tools/failure_counts.py [--held] RUN_DIR/eval_traces/eval_00030020.npz [...]

--held adds held_after_arm: the failed episodes without a collision that selected the arm and
then played base_hold at every step after their last arm step (the greedy policy's absorbing
state, docs/behavior.md#sampling-in-evaluation-beheval_sample-ours), and the steps so held; and the
arm held in place: arm_hold_share, the share of arm_hold among all arm steps, and arm_stalled, the
failed episodes without a collision whose arm stage (10 arm steps or more) is mostly arm_hold
(over 80 %): the arm selected, then not moved.
"""
from _args import arguments

import numpy as np

from mmdirector.experiments.analyses import arm_stalled, failure_counts, held_after_arm  # noqa: F401 (the scripts' imports)


def counts(path: str, held: bool = False) -> dict:
    with np.load(path) as f:
        return failure_counts(dict(f), held)


if __name__ == "__main__":
    args = arguments(__doc__, 1, flags=("--held",))
    held = "--held" in args
    for p in (a for a in args if a != "--held"):
        print(p, counts(p, held))
