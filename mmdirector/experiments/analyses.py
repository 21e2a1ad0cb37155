"""`mmdirector analyze NAME`: analyses of evaluation traces (`mmdirector analyze selection` lives in
selection.py). Each reads the traces files that `train` and `eval` write (RUN/eval_traces/*.npz)
and prints one JSON line per result.

  mmdirector analyze paired a=A/eval_traces/eval_00030020.npz b=B/eval_traces/eval_00030020.npz
  mmdirector analyze failures traces=RUN/eval_traces/eval_00030020.npz[,MORE] held=true
"""
from __future__ import annotations

import collections
import json
import os
from dataclasses import dataclass
from math import comb

import numpy as np

from mmdirector.config import ConfigError, option


def _load(path: str, key: str) -> dict:
    if not path:
        raise ConfigError(f"option {key!r} is required: an evaluation traces file (RUN/eval_traces/*.npz)")
    try:
        with np.load(path) as f:
            return dict(f)
    except (OSError, ValueError) as e:
        raise ConfigError(f"option {key!r}: {path}: not a readable traces file ({e})") from None


# --------------------------------------------------------------------------------- paired
def sign_test(a_only: int, b_only: int) -> float:
    """Two-sided exact binomial sign test: the chance of a split at least this uneven."""
    n, k = a_only + b_only, min(a_only, b_only)
    if n == 0:
        return 1.0
    return min(1.0, 2 * sum(comb(n, i) for i in range(k + 1)) / 2 ** n)


def paired(a: dict, b: dict, names=("a", "b")) -> dict:
    """Two evaluations on the same start poses (traces with equal episode seeds; the longer one is
    cut to the shorter one's first episodes, as `mmdirector eval` draws its first N start poses
    alike whatever the episode count): each success rate, the episodes only A or only B solved, and
    the two-sided exact sign test over those."""
    n = min(a["seed"].size, b["seed"].size)
    if (a["seed"][:n] != b["seed"][:n]).any():
        raise ConfigError(f"{names[0]} and {names[1]}: the episode seeds differ; not the same start poses")
    sa, sb = a["success"][:n].astype(bool), b["success"][:n].astype(bool)
    out = {"episodes": int(sa.size), "success_a": float(sa.mean()), "success_b": float(sb.mean()),
           "a_only": int((sa & ~sb).sum()), "b_only": int((sb & ~sa).sum())}
    out["sign_test_p"] = round(sign_test(out["a_only"], out["b_only"]), 4)
    return out


@dataclass(frozen=True)
class PairedOptions:
    a: str = option("", "traces file of evaluation A (RUN/eval_traces/<tag>_<steps>.npz)")
    b: str = option("", "traces file of evaluation B, on the same start poses")


def paired_command(opts: PairedOptions) -> int:
    print(json.dumps(paired(_load(opts.a, "a"), _load(opts.b, "b"), (opts.a, opts.b))))
    return 0


# ------------------------------------------------------------------------------- failures
def held_after_arm(e: dict) -> int:
    """Steps of base_hold after the last arm step of a failed, collision-free episode that ends
    holding (0 if it does not)."""
    from mmdirector.sim.actions import ARM, BASE_HOLD
    arm = np.flatnonzero(e["selected"] == ARM)
    if e["success"] or e["collision"] or not len(arm):
        return 0
    tail = e["action"][arm[-1] + 1:]
    return len(tail) if len(tail) and np.all(tail == BASE_HOLD) else 0


def arm_stalled(e: dict, least: int = 10, share: float = 0.8) -> bool:
    """A failed, collision-free episode whose `least` or more arm steps are over `share` arm_hold."""
    from mmdirector.sim.actions import ARM, ARM_HOLD
    arm = e["action"][e["selected"] == ARM]
    if e["success"] or e["collision"] or len(arm) < least:
        return False
    return bool(np.mean(arm == ARM_HOLD) > share)


def failure_counts(trace: dict, held: bool = False) -> dict:
    """The paper's failure breakdown (metrics.failure_kind) of one traces file; with held, also
    held_after_arm (failed episodes that end holding the base after their arm stage, and the steps
    so held), arm_hold_share (arm_hold among all arm steps) and arm_stalled (failed episodes whose
    arm stage of 10 or more steps is over 80 % arm_hold)."""
    from mmdirector.experiments.metrics import failure_kind
    from mmdirector.experiments.runs import episodes
    from mmdirector.sim.actions import ARM, ARM_HOLD
    eps = episodes(trace)
    kinds = collections.Counter(failure_kind(e) for e in eps if not e["success"])
    out = {"episodes": len(eps), "successes": sum(e["success"] for e in eps), **kinds}
    if held:
        if any(e["action"] is None for e in eps):
            raise ConfigError("option 'held': these traces hold no actions (made before actions were traced)")
        steps = [held_after_arm(e) for e in eps]
        out["held_after_arm"] = sum(s > 0 for s in steps)
        out["held_steps"] = sum(steps)
        arm = np.concatenate([e["action"][e["selected"] == ARM] for e in eps])
        out["arm_hold_share"] = round(float(np.mean(arm == ARM_HOLD)), 3) if len(arm) else None
        out["arm_stalled"] = sum(arm_stalled(e) for e in eps)
    return out


@dataclass(frozen=True)
class FailuresOptions:
    traces: tuple[str, ...] = option((), "evaluation traces files (comma-separated), each counted on its own")
    held: bool = option(False, "also the held base after an arm stage and the stalled arm (docs/analysis.md)")


def failures_command(opts: FailuresOptions) -> int:
    if not opts.traces:
        raise ConfigError("option 'traces' is required: evaluation traces files, e.g. RUN/eval_traces/final_00030000.npz")
    for path in opts.traces:
        print(json.dumps({"traces": os.path.relpath(path), **failure_counts(_load(path, "traces"), opts.held)}))
    return 0
