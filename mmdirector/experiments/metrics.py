"""The report's numbers, from run folders (runs.RunData): success curves over seeds on a common
step budget, the Table II selection statistics, the failure breakdown and the oracle agreement.
The statistics of a set of trajectories (arm_selection_stats, wilson_interval, agreement) live in
mmdirector/scoring.py, numpy only: the trainer's evaluations use them too.

Everything pools the evaluations read (the final ones, or `mmdirector eval`'s with
evaluation=eval) of a group of runs (one agent in one environment, all its seeds): counts add
up, shares and ratios are taken over the pooled decisions or trajectories, so each value comes
with the count behind it.
"""
from __future__ import annotations

import numpy as np

from mmdirector.scoring import agreement, arm_selection_stats, wilson_interval  # noqa: F401 (the report's too)

# Failed final-evaluation episodes, in this order of precedence (each failure counted once):
FAILURE_KINDS = {
    "arm_failed": "the arm was selected at a reachable pose, but the arm did not reach the goal",
    "wrong_selection": "the arm was selected, but only where the oracle says unreachable",
    "base_failed": "the base never reached a reachable pose (and the arm was never selected)",
    "missed_selection": "the base reached a reachable pose, but the arm was never selected",
}


# ---------------------------------------------------------------------------------- the runs
def distinct_seeds(runs: list):
    """(runs, left out): one run per environment, agent, recipe, start area and seed. Where a seed stands
    twice (a copy, or a partial run beside the finished one) the finished one with the most
    evaluated steps is kept (of equals the first by name); left out: [(run, the run kept)]."""
    kept, left_out = {}, []
    rank = lambda r: (r.final is not None, r.budget)  # noqa: E731
    for r in runs:
        key = (r.env, r.agent, getattr(r, "recipe", None), r.start_area, r.seed)
        if key not in kept:
            kept[key] = r
        elif rank(r) > rank(kept[key]):
            left_out.append((kept[key], r))
            kept[key] = r
        else:
            left_out.append((r, kept[key]))
    chosen = set(map(id, kept.values()))
    return [r for r in runs if id(r) in chosen], left_out


# ------------------------------------------------------------------------------------ curves
def common_budget(runs: list):
    """(the env-step budget the curves end at, a sentence saying so and naming the truncated and
    the left-out runs); (0, reason) when no run has an evaluation. The budget is the smallest
    one evaluated by the finished runs (by all runs while none has finished), so a run that has
    just begun does not cut the others: it is left out of the curves until it gets there."""
    with_evals = [r for r in runs if r.curve]
    if not with_evals:
        return 0, "no evaluations yet"
    finished = [r for r in with_evals if r.final is not None]
    budget = min(r.budget for r in finished or with_evals)
    short = [r for r in with_evals if r.budget < budget]
    drawn = [r for r in with_evals if r.budget >= budget]
    longer = [r for r in drawn if r.budget > budget]
    note = (f"curves end at {budget} environment steps, the smallest budget the finished runs reached, common to "
            f"all {len(drawn)} runs drawn" if finished else
            f"curves end at {budget} environment steps, the smallest budget common to all {len(drawn)} runs "
            f"(none has finished)")
    if longer:
        limits = [r.name for r in drawn if r.budget == budget]
        note += (f"; truncated there: {', '.join(f'{r.name} ({r.budget})' for r in longer)}; "
                 f"the budget is set by {', '.join(limits) if len(limits) <= 3 else f'{len(limits)} runs'}")
    else:
        note += " (none was truncated)"
    if short:
        note += f"; left out, not there yet: {', '.join(f'{r.name} ({r.budget})' for r in short)}"
    return budget, note


def seed_curve(run, budget: int):
    """(steps, success rates) of one run's evaluations up to budget; where two evaluations share a
    step (the last periodic one and the final one) the one with more episodes counts, and of two
    alike the later (a run resumed before the trainer dropped a killed attempt's rows repeats one).
    A run evaluated on both sides of the budget but not at it gets a point there, interpolated
    between its two evaluations around it (not its last value before the budget held flat)."""
    best = {}
    for row in run.curve:
        s = row["env_steps"]
        if s not in best or row.get("episodes", 0) >= best[s].get("episodes", 0):
            best[s] = row
    order = sorted(best)
    steps, values = np.array(order, float), np.array([best[s]["success_rate"] for s in order], float)
    inside = steps <= budget
    if inside.any() and not inside.all() and budget not in best:
        return np.r_[steps[inside], budget], np.r_[values[inside], np.interp(budget, steps, values)]
    return steps[inside], values[inside]


def mean_curve(runs: list, budget: int) -> dict | None:
    """Mean and spread (min..max) over the runs (seeds) that reach the budget, on the union of
    their evaluation steps, each run linearly interpolated there: {"steps", "mean", "lo", "hi"
    (S,), "seeds": int}."""
    curves = [c for c in (seed_curve(r, budget) for r in runs if r.budget >= budget) if len(c[0])]
    if not curves:
        return None
    grid = np.unique(np.concatenate([s for s, _ in curves]))  # (S,)
    values = np.stack([np.interp(grid, s, v) for s, v in curves])  # (seeds, S)
    return {"steps": grid, "mean": values.mean(0), "lo": values.min(0), "hi": values.max(0), "seeds": len(curves)}


# ----------------------------------------------------------------------------------- Table II
def _pooled(runs: list) -> list:
    return [e for r in runs for e in r.trace_episodes]


def selection_stats(runs: list, near: float) -> dict:
    """Table II over the pooled evaluation trajectories of runs (arm_selection_stats:
    the near share averaged over trajectories as the paper, and pooled over arm selections; the
    first-arm ratio), with the success rate and the counts behind them."""
    eps = _pooled(runs)
    wins = int(sum(bool(e["success"]) for e in eps))
    return {"runs": sum(r.trace is not None for r in runs), "trajectories": len(eps),
            "success_rate": wins / len(eps) if eps else float("nan"), "success_ci95": wilson_interval(wins, len(eps)),
            **arm_selection_stats(eps, near)}


def arm_poses(runs: list, successful: bool = True):
    """(n, 3) base poses of the arm selections in the evaluations read (successful episodes only
    by default, as in the paper's figure), and the number of trajectories they come from."""
    eps = [e for e in _pooled(runs) if e["success"] or not successful]
    poses = [e["base_pose"][e["selected"] == 1] for e in eps]
    return (np.concatenate(poses) if poses else np.zeros((0, 3))), len(eps)


# ------------------------------------------------------------------------- failures and oracle
def failure_kind(e: dict) -> str:
    arm, reach = e["selected"] == 1, e["reachable"]
    if (arm & reach).any():
        return "arm_failed"
    if arm.any():
        return "wrong_selection"
    return "missed_selection" if reach.any() else "base_failed"


def failure_breakdown(runs: list) -> dict:
    """Counts of the failed evaluation episodes per FAILURE_KINDS (oracle flags of the traces),
    with "episodes", "failures" and "collisions" (failed episodes that ended in a collision)."""
    eps = [e for e in _pooled(runs) if e["reachable"] is not None]
    failed = [e for e in eps if not e["success"]]
    out = {"episodes": len(eps), "failures": len(failed), "collisions": sum(e["collision"] for e in failed)}
    kinds = [failure_kind(e) for e in failed]
    return out | {k: kinds.count(k) for k in FAILURE_KINDS}


def first_arm_distances(runs: list) -> dict:
    """The 2-D base-goal distance at each pooled evaluation episode's first arm selection,
    {"success": [...], "failure": [...]} (episodes that never select the arm are left out):
    where an agent hands over to the arm, and whether that worked."""
    out = {"success": [], "failure": []}
    for e in _pooled(runs):
        arm = np.flatnonzero(e["selected"] == 1)
        if len(arm):
            out["success" if e["success"] else "failure"].append(float(e["goal_distance_2d"][arm[0]]))
    return out


def distance_curve(distance, values: dict, width: float = 0.1) -> dict:
    """Means of per-decision values in bins of the base-goal 2-D distance [m] of width `width`
    (the first bin starts at 0; bins without a decision are left out): distance (N,), values
    {name: (N,) numbers or bools} -> {"lo", "hi", "decisions", name...}, each a list over the
    bins (K,)."""
    distance = np.asarray(distance, float).ravel()
    if width <= 0:
        raise ValueError(f"distance_curve: bin width must be > 0, got {width}")
    index = np.floor(distance / width + 1e-9).astype(np.int64)  # 0.7 m is in [0.7, 0.8), not [0.6, 0.7)
    bins = np.unique(index)
    out = {"lo": [round(float(b * width), 6) for b in bins], "hi": [round(float((b + 1) * width), 6) for b in bins],
           "decisions": [int((index == b).sum()) for b in bins]}
    for name, v in values.items():
        v = np.asarray(v, float).ravel()
        out[name] = [float(v[index == b].mean()) for b in bins]
    return out


def oracle_agreement(runs: list) -> dict:
    """Precision and recall of "arm selected" against the oracle's reachability over the pooled
    final-evaluation decisions, with the counts behind them (agreement)."""
    eps = [e for e in _pooled(runs) if e["reachable"] is not None]
    if not eps:
        return agreement(np.zeros(0, bool), np.zeros(0, bool))
    return agreement(np.concatenate([e["selected"] == 1 for e in eps]), np.concatenate([e["reachable"] for e in eps]))
