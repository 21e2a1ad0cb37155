"""Per-episode embodiment selections of a final evaluation, as one line of characters per episode.

  A  arm selected            b  base selected where the oracle says the goal is reachable
  .  base selected, goal not reachable from the base pose

Reads a run's eval_traces/final_<steps>.npz (written by `mmdirector train` and `mmdirector eval`),
prints the lines of the failed episodes (all with --all) and a summary of the failures by the
shape of their arm stage: never selected, one arm step then back to the base, or a longer arm
stage that did not reach the goal.

  python scripts/selection_sequences.py runs/empty_mmdirector_cpu_s0 [--all]
"""
import os
import sys

import numpy as np

from mmdirector.experiments.runs import episodes, load_run


def sequences(trace: dict) -> list:
    """[(episode, success, line)] from a trace's per-decision arrays."""
    return [(e, ep["success"], "".join("A" if s == 1 else ("b" if r else ".") for s, r in zip(ep["selected"], ep["reachable"])))
            for e, ep in enumerate(episodes(trace))]


def arm_runs(line: str) -> list:
    """Lengths of the maximal runs of 'A'."""
    return [len(r) for r in line.replace("b", ".").split(".") if r]


def main(run: str, show_all: bool = False):
    data = load_run(run, run)
    if data is None or data.trace is None:
        sys.exit(f"{run}: no config.json or no eval_traces/final_*.npz (run `mmdirector eval` or finish the training run)")
    seqs = sequences(data.trace)
    print(f"{os.path.relpath(data.trace_file)}: {len(seqs)} episodes, {sum(s for _, s, _ in seqs)} successful")
    summary = {"arm never selected": 0, "one arm step, then the base": 0, "longer arm stage, goal not reached": 0}
    for e, ok, line in seqs:
        if show_all or not ok:
            print(f"{e:3d} {'success' if ok else 'failed '} {len(line):3d} {line}")
        if not ok:
            runs = arm_runs(line)
            key = ("arm never selected" if not runs else
                   "one arm step, then the base" if max(runs) == 1 else "longer arm stage, goal not reached")
            summary[key] += 1
    print("failed episodes:", ", ".join(f"{k}: {v}" for k, v in summary.items()))
    ok_runs = [max(arm_runs(line)) for _, ok, line in seqs if ok and arm_runs(line)]
    if ok_runs:
        print(f"successful episodes: longest arm stage median {int(np.median(ok_runs))} steps (min {min(ok_runs)}, max {max(ok_runs)})")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        sys.exit(__doc__)
    main(args[0], "--all" in sys.argv)
