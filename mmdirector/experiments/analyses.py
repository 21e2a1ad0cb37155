"""`mmdirector analyze NAME`: analyses of evaluation traces, run folders and demonstration datasets
(`mmdirector analyze selection` lives in selection.py, `analyze wm-quality` in wm_quality.py).
The traces analyses read the files that `train` and `eval` write (RUN/eval_traces/*.npz); paired,
failures and far-arm print one JSON line per result, the others the lines of their tables.

  mmdirector analyze paired a=A/eval_traces/eval_00030020.npz b=B/eval_traces/eval_00030020.npz
  mmdirector analyze failures traces=RUN/eval_traces/eval_00030020.npz[,MORE] held=true
  mmdirector analyze far-arm traces=RUN/eval_traces/eval_00030020.npz[,MORE]
  mmdirector analyze first-arm traces=RUN/eval_traces/eval_00030020.npz[,MORE] yaw=true
  mmdirector analyze selection-sequences run=RUN [trace=RUN/eval_traces/eval_00030020.npz] [all=true]
  mmdirector analyze compare out=compare.png runs=RUN_A=label,RUN_B [pool=7500-30000]
  mmdirector analyze approach runs=RUN_A,RUN_B [out=approach.png]
  mmdirector analyze demo-stats root=data/demos          (or handover=DEMO_DIR[,MORE])
"""
from __future__ import annotations

import collections
import glob
import json
import os
from dataclasses import dataclass
from math import comb

import numpy as np

from mmdirector.config import ConfigError, option
from mmdirector.runfolder import run_format


def _load(path: str, key: str) -> dict:
    if not path:
        raise ConfigError(f"option {key!r} is required: an evaluation traces file (RUN/eval_traces/*.npz)")
    try:
        with np.load(path) as f:
            return dict(f)
    except (OSError, ValueError) as e:
        raise ConfigError(f"option {key!r}: {path}: not a readable traces file ({e})") from None


def _run_specs(specs) -> list:
    """[(folder, label)] of a `runs=` option (each RUN or RUN=label; label "" where none is
    given): each a run folder of `mmdirector train` of a format this mmdirector reads, or a
    ConfigError that names it."""
    if not specs:
        raise ConfigError("option 'runs' is required: training run folders, each RUN or RUN=label")
    out = []
    for spec in specs:
        folder, _, label = spec.partition("=")
        if not os.path.isfile(os.path.join(folder, "config.json")):
            raise ConfigError(f"option 'runs': {folder}: no config.json (not a run folder)")
        run_format(folder)  # a folder of a newer format: refused in one line, as by every command
        out.append((folder, label))
    return out


def _save(plt, fig, out: str):
    """Write the figure to option `out` (a PNG) and close it; a ConfigError naming `out` where it
    cannot be written."""
    try:
        fig.savefig(out, dpi=120)
    except OSError as e:
        raise ConfigError(f"option 'out': {out}: cannot write ({e.strerror or e})") from None
    finally:
        plt.close(fig)
    print(f"wrote {out}")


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


# ---------------------------------------------------------------------------- the traces
EPISODE_KEYS = ("episode", "success", "selected", "goal_distance_2d", "base_pose", "collision", "length")


def _need(trace: dict, path: str, key: str, keys=EPISODE_KEYS) -> dict:
    """trace, or a ConfigError naming option `key` and the file where it lacks one of keys."""
    missing = [k for k in keys if k not in trace]
    if missing:
        raise ConfigError(f"option {key!r}: {path}: not an evaluation traces file (no {', '.join(missing)})")
    return trace


def _traces_required(traces: tuple, key: str = "traces"):
    if not traces:
        raise ConfigError(f"option {key!r} is required: evaluation traces files (comma-separated), "
                          "e.g. RUN/eval_traces/eval_00030000.npz")


# ------------------------------------------------------------------------------- far-arm
def far_selections(trace: dict) -> dict:
    """The arm selections that Table II's near shares do not count (2-D base-goal distance >=
    NEAR_GOAL_M, 0.8 m) in a trace: how many, at which distances, how many of them the oracle calls
    reachable (a far selection the oracle accepts is the 0.8 m rule's miss, not the selector's),
    the far arm stages' starts, and (where the trace has episodes) the pooled near share within the
    successful and within the failed episodes, with the number of arm selections."""
    from mmdirector.experiments.metrics import arm_selection_stats
    from mmdirector.experiments.runs import episodes
    from mmdirector.paper import NEAR_GOAL_M
    from mmdirector.sim.actions import ARM
    arm = trace["selected"] == ARM
    dist, reachable = trace["goal_distance_2d"], trace["reachable"].astype(bool)
    has_episodes = "episode" in trace and "success" in trace
    episode = trace["episode"] if "episode" in trace else np.zeros(len(arm), int)
    far = arm & (dist >= NEAR_GOAL_M)
    out = {"arm_selections": int(arm.sum()), "far": int(far.sum()), "far_oracle_reachable": int((far & reachable).sum())}
    if far.any():
        out["far_distance_m"] = {"min": round(float(dist[far].min()), 3), "median": round(float(np.median(dist[far])), 3),
                                 "max": round(float(dist[far].max()), 3)}
    # arm stages that start far: one long stage held out of reach counts once here, every step above
    prev_arm = np.r_[False, arm[:-1] & (episode[:-1] == episode[1:])]
    out["far_stage_starts"] = int((far & ~prev_arm).sum())
    if has_episodes:  # the pooled near share within the successful and within the failed episodes
        cut = episodes(trace)
        for name, want in (("successful", True), ("failed", False)):
            stats = arm_selection_stats([e for e in cut if e["success"] == want], NEAR_GOAL_M)
            n = stats["arm_selections"]
            out[f"near_share_{name}"] = (round(stats["arm_near_share"], 3) if n else None, n)
    return out


@dataclass(frozen=True)
class FarArmOptions:
    traces: tuple[str, ...] = option((), "evaluation traces files (comma-separated), each counted on its own")


def far_arm_command(opts: FarArmOptions) -> int:
    _traces_required(opts.traces)
    for path in opts.traces:
        trace = _need(_load(path, "traces"), path, "traces", ("selected", "goal_distance_2d", "reachable"))
        print(json.dumps({"traces": os.path.relpath(path), **far_selections(trace)}))
    return 0


# ----------------------------------------------------------------------------- first-arm
FIRST_ARM_BINS = (0.0, 0.5, 0.6, 0.7, 0.8, np.inf)  # metres; the paper's near rule is < 0.8 m
YAW_LIMIT = 0.15  # [rad] the expert's demos end within 0.11 rad of the aim (`analyze demo-stats handover=`)


def by_first_arm_distance(cut: list) -> list:
    """[(low, high, episodes, successes)] per bin of the first arm selection's 2-D distance, over
    the episodes (experiments.runs.episodes) that select the arm; the last row (nan, nan, n, s)
    counts those that never do."""
    from mmdirector.sim.actions import ARM
    first = [np.flatnonzero(e["selected"] == ARM)[:1] for e in cut]
    won = np.array([bool(e["success"]) for e in cut], bool)
    some = np.array([len(i) > 0 for i in first], bool)
    dist = np.array([float(e["goal_distance_2d"][i[0]]) for e, i in zip(cut, first) if len(i)])
    n, _ = np.histogram(dist, FIRST_ARM_BINS)
    s, _ = np.histogram(dist[won[some]], FIRST_ARM_BINS)
    rows = [(lo, hi, int(a), int(b)) for lo, hi, a, b in zip(FIRST_ARM_BINS[:-1], FIRST_ARM_BINS[1:], n, s)]
    never = (int((~some).sum()), int((won & ~some).sum()))
    return rows + [(float("nan"), float("nan"), *never)]


def by_first_arm_yaw(cut: list, goal, limit: float = YAW_LIMIT) -> dict:
    """{"off": (episodes, successes), "on": (episodes, successes)} over the episodes that select the
    arm: |aim_error| at the first arm selection above limit ("off") or not, against goal (the
    scene's: get_scene(trace_config(path)["env"]).goal)."""
    from mmdirector.sim.actions import ARM
    from mmdirector.sim.reachability import aim_error
    first = [(e, np.flatnonzero(e["selected"] == ARM)) for e in cut]
    err = np.array([abs(aim_error(e["base_pose"][i[0]], goal)) for e, i in first if len(i)])
    won = np.array([e["success"] for e, i in first if len(i)], bool)
    off = err > limit
    return {"off": (int(off.sum()), int((won & off).sum())), "on": (int((~off).sum()), int((won & ~off).sum()))}


@dataclass(frozen=True)
class FirstArmOptions:
    traces: tuple[str, ...] = option((), "evaluation traces files (comma-separated), each on its own")
    yaw: bool = option(False, f"also the first arm selections with the base turned over {YAW_LIMIT} rad from aiming "
                              "the arm's plane at the goal (the scene from RUN/config.json beside eval_traces/)")


def first_arm_command(opts: FirstArmOptions) -> int:
    from mmdirector.experiments.runs import episodes, trace_config
    from mmdirector.sim.scenes import get_scene
    _traces_required(opts.traces)
    for path in opts.traces:
        cut = episodes(_need(_load(path, "traces"), path, "traces"))  # read once for both tables
        print(path)
        for lo, hi, n, s in by_first_arm_distance(cut):
            where = "no arm selection" if np.isnan(lo) else f"first arm at {lo:.1f}-{hi:.1f} m"
            print(f"  {where}: {n} episodes, {s} successful" + (f" ({s / n:.2f})" if n else ""))
        if opts.yaw:
            y = by_first_arm_yaw(cut, get_scene(trace_config(path)["env"]).goal)
            print(f"  first arm with |yaw error| > {YAW_LIMIT} rad: {y['off'][0]} episodes, {y['off'][1]} successful; "
                  f"<= {YAW_LIMIT} rad: {y['on'][0]}, {y['on'][1]} successful")
    return 0


# ------------------------------------------------------------------- selection-sequences
FAILURE_SHAPES = ("arm never selected", "one arm step, then the base", "longer arm stage, goal not reached")


def sequences(eps: list) -> list:
    """[(episode, success, line)] from the episodes of a trace (experiments.runs.episodes): per
    decision A (arm selected), b (base selected where the oracle says the goal is reachable) or .
    (base selected, goal not reachable from the base pose)."""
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
    from mmdirector.sim import actions as action_table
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
    from mmdirector.sim import actions as action_table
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


def selection_sequences(trace: dict, trace_file: str, show_all: bool = False):
    """Prints the lines (sequences) of the failed episodes of a trace (all with show_all), the
    failures by the shape of their arm stage, per shape the first arm action and the base-goal
    distance at the first arm selection, the failures that never select the arm, and the
    successful episodes' longest arm stages."""
    from mmdirector.experiments.runs import episodes
    eps = episodes(trace)
    seqs = sequences(eps)
    print(f"{os.path.relpath(trace_file)}: {len(seqs)} episodes, {sum(s for _, s, _ in seqs)} successful")
    summary = dict.fromkeys(FAILURE_SHAPES, 0)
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


@dataclass(frozen=True)
class SelectionSequencesOptions:
    run: str = option("", "run folder of `mmdirector train`: its final evaluation's traces (eval_traces/final_*.npz)")
    trace: str = option("", "this traces file instead (e.g. RUN/eval_traces/eval_<steps>.npz of `mmdirector eval`)")
    all: bool = option(False, "the lines of every episode, not only of the failed ones")


def selection_sequences_command(opts: SelectionSequencesOptions) -> int:
    from mmdirector.experiments.runs import load_run
    if not opts.run and not opts.trace:
        raise ConfigError("option 'run' is required (or 'trace'): a run folder of `mmdirector train`")
    data = load_run(opts.run, opts.run) if opts.run else None
    if opts.run and data is None:
        raise ConfigError(f"option 'run': {opts.run}: no readable config.json: not a run folder of `mmdirector train`")
    if opts.trace:
        trace, trace_file = _load(opts.trace, "trace"), opts.trace
    elif data.trace is None:
        raise ConfigError(f"option 'run': {opts.run}: no eval_traces/final_*.npz (finish the training run, or "
                          "give trace=FILE)")
    else:
        trace, trace_file = data.trace, data.trace_file
    selection_sequences(_need(trace, trace_file, "trace" if opts.trace else "run", EPISODE_KEYS + ("reachable",)),
                        trace_file, opts.all)
    return 0


# ------------------------------------------------------------------------------- compare
def pooled(curve, lo: int, hi: int) -> tuple[int, int, int]:
    """(successes, episodes, evaluations) of the periodic evaluations with lo <= env step <= hi."""
    rows = [r for r in curve if r.get("tag") == "periodic" and lo <= r["env_steps"] <= hi]
    return (sum(round(r["success_rate"] * r["episodes"]) for r in rows), sum(r["episodes"] for r in rows),
            len(rows))


def compare_runs(out: str, specs, pool: tuple[int, int] | None = None):
    """Success-rate curves of several training runs (specs: RUN or RUN=label) on one plot, out (a
    PNG): each run's eval.jsonl (its own evaluations: after pre-training, periodic, final), the
    final evaluation drawn as a larger marker with its episode count. Prints one line per run: its
    evaluations as steps:success; with pool=(FROM, TO), also each run's periodic evaluations from
    env step FROM to TO (both included) pooled: successes of episodes."""
    from mmdirector.experiments.plots import pyplot
    from mmdirector.experiments.runs import load_run
    runs = []
    for folder, label in _run_specs(specs):
        run = load_run(folder, folder)
        if run is None:
            raise ConfigError(f"option 'runs': {folder}: config.json is not readable")
        runs.append((folder, label, run))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for folder, label, run in runs:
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
    _save(plt, fig, out)


@dataclass(frozen=True)
class CompareOptions:
    out: str = option("", "the figure to write (PNG), e.g. compare.png", file=True)
    runs: tuple[str, ...] = option((), "training run folders (comma-separated), each RUN or RUN=label")
    pool: str = option("", "FROM-TO: also each run's periodic evaluations from env step FROM to TO (both included) "
                           "pooled (for runs that did not all reach their final evaluation)")


def _pool(text: str) -> tuple[int, int] | None:
    if not text:
        return None
    lo, sep, hi = text.partition("-")
    try:
        if sep:
            return int(lo), int(hi)
    except ValueError:
        pass
    raise ConfigError(f"option 'pool': expected FROM-TO (env steps, whole numbers), got {text!r}")


def compare_command(opts: CompareOptions) -> int:
    if not opts.out:
        raise ConfigError("option 'out' is required: the figure to write, e.g. out=compare.png")
    compare_runs(opts.out, opts.runs, _pool(opts.pool))
    return 0


# ------------------------------------------------------------------------------ approach
def approach(trace: dict, near: float) -> dict:
    """How near the base came to the goal in each episode of a trace: the median and least of the
    episodes' closest 2-D base-goal distances, the episodes whose base came within `near` m, the
    episodes with a pose the oracle calls reachable (None where the trace has no oracle labels) and
    the successes, each out of "episodes"."""
    from mmdirector.experiments.runs import episodes
    eps = episodes(trace)
    closest = np.array([float(e["goal_distance_2d"].min()) if len(e["goal_distance_2d"]) else np.inf for e in eps])
    labelled = all(e["reachable"] is not None for e in eps)
    return {"episodes": len(eps), "closest_median": float(np.median(closest)) if len(eps) else float("nan"),
            "closest_min": float(closest.min()) if len(eps) else float("nan"),
            "near": int((closest < near).sum()),
            "reachable": int(sum(bool(e["reachable"].any()) for e in eps)) if labelled else None,
            "success": int(sum(e["success"] for e in eps))}


def approach_curve(run: str, near: float) -> list:
    """[{"tag", "env_steps", **approach}] for each evaluation traces file of a run folder
    (RUN/eval_traces/<tag>_<env steps>.npz), in the order of their steps (then tags)."""
    rows = []
    for path in glob.glob(os.path.join(run, "eval_traces", "*.npz")):
        tag, _, steps = os.path.basename(path)[:-4].rpartition("_")
        if not steps.isdigit():
            continue
        trace = _need(_load(path, "runs"), path, "runs")
        rows.append({"tag": tag, "env_steps": int(steps), **approach(trace, near)})
    return sorted(rows, key=lambda r: (r["env_steps"], r["tag"] != "pretrained", r["tag"]))


@dataclass(frozen=True)
class ApproachOptions:
    runs: tuple[str, ...] = option((), "training run folders (comma-separated), each RUN or RUN=label")
    out: str = option("", "also a figure (PNG) of the closest approach over training; empty = none", file=True)
    near: float = option(0.8, "the distance [m] counted as near the goal (the paper's 0.8 m)")


def approach_command(opts: ApproachOptions) -> int:
    """Over each run's evaluations: how near its base comes to the goal (the base policy's part of
    a failure to reach). One table line per evaluation; with out=, a figure of the median closest
    distance and the share of episodes near the goal against environment steps."""
    curves = []
    for folder, label in _run_specs(opts.runs):
        rows = approach_curve(folder, opts.near)
        if not rows:
            raise ConfigError(f"option 'runs': {folder}: no evaluation traces (eval_traces/*.npz)")
        curves.append((label or folder, rows))
        print(f"{label or folder} ({folder}):\n")  # a markdown table per run
        print(f"| evaluation | env steps | episodes | closest base-goal distance, median (least) [m] | "
              f"within {opts.near} m | with an oracle-reachable pose | successes |\n|---|---|---|---|---|---|---|")
        for r in rows:
            reach = "–" if r["reachable"] is None else r["reachable"]
            print(f"| {r['tag']} | {r['env_steps']} | {r['episodes']} | {r['closest_median']:.2f} "
                  f"({r['closest_min']:.2f}) | {r['near']} | {reach} | {r['success']} |")
        print()
    if opts.out:
        from mmdirector.experiments.plots import pyplot
        plt = pyplot()
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
        for label, rows in curves:
            x = [r["env_steps"] for r in rows]
            line, = top.plot(x, [r["closest_median"] for r in rows], "-o", ms=3, label=label)
            top.fill_between(x, [r["closest_min"] for r in rows], [r["closest_median"] for r in rows],
                             color=line.get_color(), alpha=0.15)
            bottom.plot(x, [r["near"] / max(r["episodes"], 1) for r in rows], "-o", ms=3, color=line.get_color())
        top.axhline(opts.near, color="grey", ls="--", lw=0.8)
        top.set(ylabel="closest base-goal distance [m]\n(median; band down to the least)", ylim=(0, None))
        bottom.set(xlabel="environment steps", ylabel=f"episodes within {opts.near} m", ylim=(-0.03, 1.03))
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
        top.legend(fontsize=8)
        fig.tight_layout()
        _save(plt, fig, opts.out)
    return 0


# ---------------------------------------------------------------------------- demo-stats
def demo_table(root: str) -> list:
    """The README's demonstration table (markdown lines) from the metadata.json of each dataset
    folder below root (root/<env>/metadata.json; the built-in scenes in their order, then any scene
    of one's own): demos (rejected attempts), base and arm stage lengths min/mean/max, goal-in-view
    fraction, and the generation time with the workers it used."""
    from mmdirector.sim.scenes import SCENES
    if not os.path.isdir(root):
        raise ConfigError(f"option 'root': {root}: no such folder")
    rows = []
    own = sorted(d for d in os.listdir(root) if d not in SCENES and os.path.isfile(os.path.join(root, d, "metadata.json")))
    for env in [*SCENES, *own]:  # the built-in scenes in their order, then any scene of one's own
        path = os.path.join(root, env, "metadata.json")
        if not os.path.exists(path):
            continue
        try:
            with open(path) as f:
                m = json.load(f)
            s = m["stage_lengths"]
            span = lambda k: f"{s[k]['min']} / {s[k]['mean']:.1f} / {s[k]['max']}"
            rows.append(f"| {env} | {m['episodes']} ({m['rejected_attempts']}) | {span('base')} | {span('arm')} "
                        f"| {m['goal_in_view_fraction']:.2f} | {m['seconds']:.1f} s, {m['options']['workers']} worker(s) |")
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ConfigError(f"option 'root': {path}: not a dataset's metadata ({e!r})") from None
    if not rows:
        raise ConfigError(f"option 'root': no <env>/metadata.json under {root!r}")
    return ["| env | demos (rejected attempts) | base steps min/mean/max | arm steps min/mean/max | goal in view | time |",
            "| --- | --- | --- | --- | --- | --- |", *rows]


def handover(folder: str) -> dict:
    """{"distance": array, "yaw_error": array} (|radians|) at each demo's first arm step, and
    "arm_actions": Counter of the arm actions' names over the demos (the expert's own steps: those
    an `expert` key marks false are left out); the goal is that of the scene its metadata.json
    names."""
    from mmdirector.sim import actions
    from mmdirector.sim.reachability import aim_error
    from mmdirector.sim.scenes import get_scene
    path = os.path.join(folder, "metadata.json")
    try:
        with open(path) as f:
            meta = json.load(f)
        goal = np.asarray(get_scene(meta.get("scene_file", meta["environment"])).goal)
    except (OSError, ValueError, KeyError, AttributeError) as e:
        raise ConfigError(f"option 'handover': {path}: no readable metadata with a known 'environment' ({e!r})") from None
    files = sorted(glob.glob(os.path.join(folder, "episode_*.npz")))
    if not files:
        raise ConfigError(f"option 'handover': no episode_*.npz in {folder!r}")
    dist, yaw, arm = [], [], collections.Counter()
    for name in files:
        try:
            with np.load(name) as z:
                a = z["action"].argmax(-1)
                own = z["expert"] if "expert" in z.files else np.ones(len(a), bool)
                i = int(np.argmax(actions.GROUP[a] == actions.ARM))
                pose = z["priv_base_pose"][i]
        except (OSError, ValueError, KeyError) as e:
            raise ConfigError(f"option 'handover': {name}: not a readable demonstration ({e!r})") from None
        arm.update(actions.NAMES[k] for k in a[i:][own[i:] & (actions.GROUP[a[i:]] == actions.ARM)])
        dist.append(float(np.hypot(*(pose[:2] - goal[:2]))))
        yaw.append(abs(float(aim_error(pose, goal))))
    return {"distance": np.array(dist), "yaw_error": np.array(yaw), "arm_actions": arm}


@dataclass(frozen=True)
class DemoStatsOptions:
    root: str = option("", "a folder of datasets (ROOT/<env>/metadata.json): the README's table, one row per dataset")
    handover: tuple[str, ...] = option((), "dataset folders (comma-separated; episode_*.npz beside metadata.json): "
                                           "where the expert hands over to the arm, and its arm actions")


def demo_stats_command(opts: DemoStatsOptions) -> int:
    if not opts.root and not opts.handover:
        raise ConfigError("option 'root' or option 'handover' is required: e.g. root=data/demos, or "
                          "handover=data/demos/obstacle_base")
    if opts.root:
        print("\n".join(demo_table(opts.root)))
    for d in opts.handover:
        h = handover(d)
        dist = h["distance"]
        print(f"{d}: {len(dist)} demos hand over at {dist.min():.2f}-{dist.max():.2f} m (median {np.median(dist):.2f}; "
              f"{(dist > 0.6).sum()} beyond 0.6 m, {(dist > 0.7).sum()} beyond 0.7 m), "
              f"|yaw error| at most {h['yaw_error'].max():.3f} rad")
        print("  arm actions: " + ", ".join(f"{n} {c}" for n, c in h["arm_actions"].most_common()))
    return 0
