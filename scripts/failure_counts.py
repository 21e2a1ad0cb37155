"""The paper's failure breakdown (mmdirector.experiments.metrics.failure_kind) for any traces file,
e.g. one 200-episode evaluation that `mmdirector eval` writes (`mmdirector report
evaluation=eval` gives the same counts pooled per agent).

  python scripts/failure_counts.py [--held] RUN_DIR/eval_traces/eval_00030020.npz [...]

--held adds held_after_arm: the failed episodes without a collision that selected the arm and
then played base_hold at every step after their last arm step (the greedy policy's absorbing
state, docs/behavior.md#sampling-in-evaluation-beheval_sample-ours), and the steps so held; and the
arm held in place: arm_hold_share, the share of arm_hold among all arm steps, and arm_stalled, the
failed episodes without a collision whose arm stage (10 arm steps or more) is mostly arm_hold
(over 80 %): the arm selected, then not moved.
"""
from _args import arguments
import collections

import numpy as np

from mmdirector.experiments.metrics import failure_kind
from mmdirector.experiments.runs import episodes
from mmdirector.sim.actions import ARM, ARM_HOLD, BASE_HOLD


def held_after_arm(e: dict) -> int:
    """Steps of base_hold after the last arm step of a failed, collision-free episode that ends
    holding (0 if it does not)."""
    arm = np.flatnonzero(e["selected"] == ARM)
    if e["success"] or e["collision"] or not len(arm):
        return 0
    tail = e["action"][arm[-1] + 1:]
    return len(tail) if len(tail) and np.all(tail == BASE_HOLD) else 0


def arm_stalled(e: dict, least: int = 10, share: float = 0.8) -> bool:
    """A failed, collision-free episode whose `least` or more arm steps are over `share` arm_hold."""
    arm = e["action"][e["selected"] == ARM]
    if e["success"] or e["collision"] or len(arm) < least:
        return False
    return bool(np.mean(arm == ARM_HOLD) > share)


def counts(path: str, held: bool = False) -> dict:
    with np.load(path) as f:
        eps = episodes(dict(f))
    kinds = collections.Counter(failure_kind(e) for e in eps if not e["success"])
    out = {"episodes": len(eps), "successes": sum(e["success"] for e in eps), **kinds}
    if held:
        steps = [held_after_arm(e) for e in eps]
        out["held_after_arm"] = sum(s > 0 for s in steps)
        out["held_steps"] = sum(steps)
        arm = np.concatenate([e["action"][e["selected"] == ARM] for e in eps])
        out["arm_hold_share"] = round(float(np.mean(arm == ARM_HOLD)), 3) if len(arm) else None
        out["arm_stalled"] = sum(arm_stalled(e) for e in eps)
    return out


if __name__ == "__main__":
    args = arguments(__doc__, 1, flags=("--held",))
    held = "--held" in args
    for p in (a for a in args if a != "--held"):
        print(p, counts(p, held))
