"""How the manager and the worker train, from each run's metrics.jsonl (the training scalars that
`mmdirector train` logs): the manager's and the worker's policy entropy and the worker's goal
reward (cosine_max between the imagined state and the manager's subgoal) and the spread of the
manager's advantage, at a few budgets.
Writes policy_metrics.md beside this file, or the file given as --out FILE. Usage:
python policy_metrics.py [--out FILE] RUN=label ..."""
import json
import os
import sys

KEYS = [("train/manager/entropy", "manager entropy [nats]"), ("train/worker/entropy", "worker entropy [nats]"),
        ("train/worker/goal_reward", "worker goal reward"),
        # the worker's critics' normalised shares of its advantage (studies/worker_goal_signal)
        ("train/worker/goal_advantage_std", "worker goal advantage std"),
        ("train/worker/task_advantage_std", "worker task advantage std"),
        # the spread of the manager's advantage (each critic's part normalised by its return scale):
        # how much the subgoal it draws changes the imagined return it is trained on
        ("train/manager/advantage_std", "manager advantage std"),
        ("train/manager/task_advantage_std", "manager task advantage std"),
        # beh.entropy_target > 0 (Director's adaptive entropy): the scales it has reached
        ("train/manager/entropy_scale", "manager entropy scale (adaptive)"),
        ("train/worker/entropy_scale", "worker entropy scale (adaptive)")]
AT = (5000, 10000, 30000, 100000)
MAX_MANAGER = 8 * 2.0794415  # an 8 x 8 categorical subgoal code: 8 ln 8 nats at most


def series(run):
    rows = []
    with open(os.path.join(run, "metrics.jsonl")) as f:
        for line in f:
            r = json.loads(line)
            if "train/updates" in r:
                rows.append(r)
    return rows


def near(rows, step):
    """The mean of each key over the training rows logged within 2500 steps before `step`."""
    got = [r for r in rows if step - 2500 < r["step"] <= step]
    if not got:
        return None
    have = {k: [r[k] for r in got if k in r] for k, _ in KEYS}
    return {k: sum(v) / len(v) if v else None for k, v in have.items()}


def fmt(x):
    return f"{x:.1e}" if 0 < abs(x) < 0.01 else f"{x:.2f}"  # an adaptive scale may sink to 1e-5


def main(specs, path=None):
    path = path or os.path.join(os.path.dirname(os.path.abspath(__file__)), "policy_metrics.md")
    given = " ".join((["--out", sys.argv[2]] if sys.argv[1:2] == ["--out"] else []) + list(specs))
    out = ["# How the manager and the worker train", "",
           f"`python studies/paper_claim/policy_metrics.py {given}`", "",
           f"Means of the logged training scalars over the 2500 environment steps up to each budget. The manager "
           f"draws an 8 x 8 categorical subgoal code: its entropy is at most {MAX_MANAGER:.1f} nats (uniform).", "",
           "| run | scalar | " + " | ".join(f"{s // 1000}k steps" for s in AT) + " |",
           "|---|---|" + "---|" * len(AT)]
    for spec in specs:
        run, _, label = spec.partition("=")
        rows = series(run)
        for k, name in KEYS:
            cells = [near(rows, s) for s in AT]
            cells = ["–" if v is None or v[k] is None else fmt(v[k]) for v in cells]
            if any(c != "–" for c in cells):  # DreamerV2 has no manager
                out.append(f"| {label or run} | {name} | " + " | ".join(cells) + " |")
    text = "\n".join(out) + "\n"
    with open(path, "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--out"]:
        main(args[2:], args[1])
    else:
        main(args)
