"""Success-rate curves of several training runs on one plot (e.g. one option changed).

  python scripts/compare_runs.py out.png RUN_DIR[=label] RUN_DIR[=label] ...

Reads each run's eval.jsonl (its own evaluations: after pre-training, periodic, final) with
mmdirector.experiments.runs; the final evaluation is drawn as a larger marker with its episode
count. Prints one line per run: its evaluations as steps:success.
"""
from _args import arguments

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mmdirector.experiments.runs import load_run  # noqa: E402


def main(out, specs):
    fig, ax = plt.subplots(figsize=(7, 4))
    for spec in specs:
        folder, _, label = spec.partition("=")
        run = load_run(folder, folder)
        if run is None:
            raise SystemExit(f"{folder}: no config.json (not a run folder)")
        rows = [r for r in run.curve if r.get("tag") != "final"]
        final = [r for r in run.curve if r.get("tag") == "final"]
        line, = ax.plot([r["env_steps"] for r in rows], [r["success_rate"] for r in rows], "-o", ms=3,
                        label=label or folder)
        for r in final:
            ax.plot(r["env_steps"], r["success_rate"], "s", ms=8, color=line.get_color())
            ax.annotate(f"{r['success_rate']:.2f} ({r['episodes']} eps)", (r["env_steps"], r["success_rate"]),
                        textcoords="offset points", xytext=(-60, 8), fontsize=8, color=line.get_color())
        print(f"{label or folder}: " + " ".join(f"{r['env_steps']}:{r['success_rate']:.2f}" for r in run.curve))
    ax.set(xlabel="environment steps", ylabel="evaluation success rate", ylim=(-0.03, 1.03))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    args = arguments(__doc__, 2)
    main(args[0], args[1:])
