"""Which arm actions the evaluation episodes take: per traces file (RUN=label, its final
evaluation's eval_traces/final_*.npz), the arm actions of the successful and of the failed
episodes by name, and the entropy [nats] of the arm-action histogram (ln 26 = 3.26 if every arm
motion were used alike; 0 if one is); with --demos DIR first, the same for the demonstrations' arm
stages. Usage: python arm_actions.py [--demos DIR] RUN=label ..."""
import glob
import os
import sys
from collections import Counter

import numpy as np

from mmdirector.sim.actions import ARM, GROUP, NAMES


def histogram(trace):
    with np.load(trace) as d:
        episode, action, success = d["episode"], d["action"], d["success"]
    arm = GROUP[action] == ARM
    won = success[episode]
    return Counter(action[arm & won].tolist()), Counter(action[arm & ~won].tolist()), int(success.sum()), len(success)


def entropy(counts):
    n = np.array(list(counts.values()), float)
    if not n.sum():
        return float("nan")
    p = n / n.sum()
    return float(-(p * np.log(p)).sum()) + 0.0  # no "-0.00"


def demo_histogram(folder):
    counts = Counter()
    for path in sorted(glob.glob(os.path.join(folder, "episode_*.npz"))):
        with np.load(path) as d:
            action = d["action"].argmax(-1) if d["action"].ndim > 1 else d["action"]
        counts.update(action[GROUP[action] == ARM].tolist())
    return counts


def main(specs, demos=None):
    print("| run | successes | arm steps (successes / failures) | arm-action entropy [nats] | arm actions of the failed episodes |")
    print("|---|---|---|---|---|")
    if demos:
        c = demo_histogram(demos)
        top = ", ".join(f"{NAMES[a]} {n}" for a, n in c.most_common(4))
        print(f"| the demonstrations ({demos}) | – | {sum(c.values())} (all) | {entropy(c):.2f} | (all of them) {top} |")
    for spec in specs:
        run, _, label = spec.partition("=")
        (trace,) = sorted(glob.glob(os.path.join(run, "eval_traces", "final_*.npz")))[-1:]
        won, lost, s, n = histogram(trace)
        top = ", ".join(f"{NAMES[a]} {c}" for a, c in lost.most_common(4)) or "–"
        print(f"| {label or run} | {s} of {n} | {sum(won.values())} / {sum(lost.values())} | "
              f"{entropy(won + lost):.2f} | {top} |")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[2:], args[1]) if args[:1] == ["--demos"] else main(args)
