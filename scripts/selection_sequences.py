"""Per-episode embodiment selections of a final evaluation, as one line of characters per episode.

  A  arm selected            b  base selected where the oracle says the goal is reachable
  .  base selected, goal not reachable from the base pose

Reads a run's eval_traces/final_<steps>.npz (written by `mmdirector train`), or the traces file
given with --trace=FILE (e.g. one of `mmdirector eval`'s eval_traces/eval_<steps>.npz), prints the
lines of the failed episodes (all with --all) and a summary of the failures by the shape of their
arm stage: never selected, one arm step then back to the base, or a longer arm stage that did not
reach the goal. Per shape (and for the successes) it also prints the first arm action and the
base-goal distance at the first arm selection: an arm worker that plays one motion whatever the
distance shows there.

  python scripts/selection_sequences.py runs/empty_mmdirector_cpu_assisted_s0 [--all] [--trace=FILE]
"""
from _args import arguments
import collections
import os
import sys

import numpy as np

from mmdirector.experiments.runs import episodes, load_run
from mmdirector.sim import actions as action_table


def sequences(eps: list) -> list:
    """[(episode, success, line)] from the episodes of a trace (experiments.runs.episodes)."""
    return [(e, ep["success"], "".join("A" if s == 1 else ("b" if r else ".") for s, r in zip(ep["selected"], ep["reachable"])))
            for e, ep in enumerate(eps)]


def arm_runs(line: str) -> list:
    """Lengths of the maximal runs of 'A'."""
    return [len(r) for r in line.replace("b", ".").split(".") if r]


def shape(ok: bool, line: str) -> str:
    runs = arm_runs(line)
    return ("success" if ok else "arm never selected" if not runs else
            "one arm step, then the base" if max(runs) == 1 else "longer arm stage, goal not reached")


def first_arm_summary(eps: list) -> dict:
    """{shape: (episodes, Counter of first arm action names, median base-goal distance at the first
    arm selection)} over the episodes that select the arm."""
    groups = collections.defaultdict(list)
    for ep, (_, ok, line) in zip(eps, sequences(eps)):
        arm = np.flatnonzero(ep["selected"] == 1)
        if len(arm) and ep["action"] is not None:
            groups[shape(ok, line)].append((action_table.NAMES[int(ep["action"][arm[0]])], float(ep["goal_distance_2d"][arm[0]])))
    return {k: (len(v), collections.Counter(a for a, _ in v), float(np.median([d for _, d in v])))
            for k, v in groups.items()}


def no_arm_summary(eps: list, last: int = 30) -> dict | None:
    """Over the failed episodes that never select the arm: how many pass the goal (closest
    base-goal distance under 1 m, final one over 4 m), the range of the closest distances, and
    the Counter of base actions over their last `last` steps. None without such episodes."""
    failed = [ep for ep in eps if not ep["success"] and not (ep["selected"] == 1).any() and ep["action"] is not None]
    if not failed:
        return None
    closest = np.array([float(ep["goal_distance_2d"].min()) for ep in failed])
    final = np.array([float(ep["goal_distance_2d"][-1]) for ep in failed])
    passed = (closest < 1.0) & (final > 4.0)
    return {"episodes": len(failed), "passed_the_goal": int(passed.sum()),
            "closest": (float(closest.min()), float(closest.max())),
            "final_of_passed": (float(final[passed].min()), float(final[passed].max())) if passed.any() else None,
            "last_actions": collections.Counter(action_table.NAMES[int(a)] for ep in failed for a in ep["action"][-last:])}


def main(run: str, show_all: bool = False, trace_file: str | None = None):
    data = load_run(run, run)
    if data is None:
        sys.exit(f"{run}: no config.json: not a run folder of `mmdirector train`")
    if trace_file:
        if not os.path.exists(trace_file):
            sys.exit(f"{trace_file}: no such traces file")
        with np.load(trace_file) as f:
            trace = dict(f)
    elif data.trace is None:
        sys.exit(f"{run}: no eval_traces/final_*.npz (finish the training run, or pass --trace=FILE)")
    else:
        trace, trace_file = data.trace, data.trace_file
    eps = episodes(trace)
    seqs = sequences(eps)
    print(f"{os.path.relpath(trace_file)}: {len(seqs)} episodes, {sum(s for _, s, _ in seqs)} successful")
    summary = {"arm never selected": 0, "one arm step, then the base": 0, "longer arm stage, goal not reached": 0}
    for e, ok, line in seqs:
        if show_all or not ok:
            print(f"{e:3d} {'success' if ok else 'failed '} {len(line):3d} {line}")
        if not ok:
            summary[shape(ok, line)] += 1
    print("failed episodes:", ", ".join(f"{k}: {v}" for k, v in summary.items()))
    for k, (n, firsts, dist) in sorted(first_arm_summary(eps).items()):
        print(f"first arm selection, {k} ({n} episodes): base-goal distance median {dist:.2f} m; first arm action "
              + ", ".join(f"{a} {c}" for a, c in firsts.most_common()))
    no_arm = no_arm_summary(eps)
    if no_arm:
        print(f"arm never selected ({no_arm['episodes']} episodes): {no_arm['passed_the_goal']} drive past the goal "
              "(closest < 1 m, final > 4 m" + (", final {:.2f}-{:.2f} m".format(*no_arm["final_of_passed"]) if no_arm["final_of_passed"] else "")
              + f"); closest base-goal distance "
              f"{no_arm['closest'][0]:.2f}-{no_arm['closest'][1]:.2f} m; last 30 actions "
              + ", ".join(f"{a} {c}" for a, c in no_arm["last_actions"].most_common(5)))
    ok_runs = [max(arm_runs(line)) for _, ok, line in seqs if ok and arm_runs(line)]
    if ok_runs:
        print(f"successful episodes: longest arm stage median {int(np.median(ok_runs))} steps (min {min(ok_runs)}, max {max(ok_runs)})")


if __name__ == "__main__":
    argv = arguments(__doc__, 1, 1, flags=("--all", "--trace="))
    run = next(a for a in argv if not a.startswith("--"))
    traces = [a.split("=", 1)[1] for a in argv if a.startswith("--trace=")]
    main(run, "--all" in argv, traces[0] if traces else None)
