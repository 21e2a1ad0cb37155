"""Success-rate curves of several training runs on one plot (e.g. one option changed).

  python scripts/compare_runs.py [--pool=FROM-TO] out.png RUN_DIR[=label] RUN_DIR[=label] ...

Reads each run's eval.jsonl (its own evaluations: after pre-training, periodic, final) with
mmdirector.experiments.runs; the final evaluation is drawn as a larger marker with its episode
count. Prints one line per run: its evaluations as steps:success. With --pool=FROM-TO, also each
run's periodic evaluations from env step FROM to TO (both included) pooled: successes of episodes
(for comparing runs that did not all reach their final evaluation).
"""
from _args import arguments, integer

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mmdirector.experiments.runs import load_run  # noqa: E402


def pooled(curve, lo: int, hi: int) -> tuple[int, int, int]:
    """(successes, episodes, evaluations) of the periodic evaluations with lo <= env step <= hi."""
    rows = [r for r in curve if r.get("tag") == "periodic" and lo <= r["env_steps"] <= hi]
    return (sum(round(r["success_rate"] * r["episodes"]) for r in rows), sum(r["episodes"] for r in rows),
            len(rows))


def main(out, specs, pool=None):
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
        if pool:
            k, n, m = pooled(run.curve, *pool)
            print(f"  periodic evaluations at steps {pool[0]}-{pool[1]}: {k} of {n} episodes succeed"
                  f" ({m} evaluations)")
    ax.set(xlabel="environment steps", ylabel="evaluation success rate", ylim=(-0.03, 1.03))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    args = arguments(__doc__, 2, flags=("--pool=",))
    pool = next((a.split("=", 1)[1] for a in args if a.startswith("--pool=")), None)
    if pool is not None:
        lo, sep, hi = pool.partition("-")
        if not sep:
            raise SystemExit(f"--pool: expected FROM-TO (env steps), got {pool!r}")
        pool = (integer(lo, "--pool FROM"), integer(hi, "--pool TO"))
    specs = [a for a in args if not a.startswith("--")]
    main(specs[0], specs[1:], pool)
