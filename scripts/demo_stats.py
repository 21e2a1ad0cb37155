"""The README's demonstration table from the datasets' metadata.json files.

    python scripts/demo_stats.py data/demos            # one row per <env>/metadata.json below it

Prints a markdown table: demos (rejected attempts), base and arm stage lengths min/mean/max,
goal-in-view fraction, and the generation time with the workers it used.
"""
from _args import arguments
import json
import os
import sys

from mmdirector.sim.scenes import SCENES


def main(root):
    rows = []
    for env in SCENES:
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


if __name__ == "__main__":
    main(arguments(__doc__, 1, 1)[0])
