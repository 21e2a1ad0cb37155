"""Reading train run folders for reports (plain JSON and npz; no torch, no simulator).

A run folder is any folder holding config.json (found at any depth below the report's folder,
never inside another run). What a report reads from it:

  config.json                       env, agent, seed, start_area, steps
  eval.jsonl                        one row per evaluation (env_steps, tag, episodes, success_rate, ...)
  final_eval.json                   present once the run finished
  eval_traces/final_<steps>.npz     per decision: episode, base_pose (n, 3), selected, goal_distance_2d,
                                    reachable; per episode: success, collision, length
  eval_latest.json, eval_traces/eval_<steps>.npz
                                    the latest `mmdirector eval` (more episodes, other start poses);
                                    read in place of the final evaluation with evaluation="eval"
  reachability_map.npz              the oracle's map (xs, ys, free, reachable, path_reachable)
"""
from __future__ import annotations

import functools
import glob
import json
import os
import shutil
from dataclasses import dataclass, field

import numpy as np

from mmdirector.config import ConfigError, loads_metrics
from mmdirector.logger import CURVE_TAGS  # the training run's own evaluations (not `mmdirector eval`)
from mmdirector.sim.scenes import is_scene_file, scene_name
from mmdirector.train.configuration import infer_recipe
from mmdirector.runfolder import run_format

SKIP_DIRS = {"report", "demos", "episodes", "eval_traces"}
# What `export_runs` copies of a run folder: what a report reads, what a sweep needs to skip the
# finished run, and the small outputs (options, curves, figures); never checkpoints or episodes.
EXPORT_FILES = ("run.json", "config.json", "behavior.json", "worldmodel.json", "eval.jsonl", "final_eval.json", "eval_latest.json",
                "metrics.jsonl", "episode_lengths.json", "random_policy.json", "reachability_map.npz", "scene.json")
EVALUATIONS = ("final", "eval")  # which evaluation a report reads: the training run's final one, or `mmdirector eval`'s
EXPORT_ROOT_FILES = ("sweep.json", "status.json")


@dataclass
class RunData:
    name: str                 # the folder relative to the report's root
    folder: str
    config: dict
    evals: list               # rows of eval.jsonl in file order
    final: dict | None        # final_eval.json (present once the run finished)
    trace: dict | None        # the traces of the evaluation read (arrays)
    trace_file: str | None
    rmap: dict | None = field(default=None, repr=False)
    result: dict | None = None  # the metrics of the evaluation read: final_eval.json or eval_latest.json
    evaluation: str = "final"   # which one: "final" or "eval"
    behavior: dict | None = None  # behavior.json: the resolved behaviour options
    problems: list = field(default_factory=list)  # what could not be read, and what was left out for it
    final_corrupt: bool = False  # final_eval.json is there but unreadable (not "unfinished")

    @property
    def recipe(self) -> str:
        """train's recipe= (the loss terms); for a folder made before it existed, inferred from
        behavior.json (train/configuration.py infer_recipe)."""
        return self.config.get("recipe") or infer_recipe(self.behavior)

    @property
    def env(self) -> str:
        """The scene's short name (a scene file's "name"), for grouping, titles and file names."""
        return scene_name(self.scene)

    @property
    def scene(self) -> str:
        """What get_scene takes for the run: a scene's name or id, or a scene file (the run's own
        copy, scene.json, where `mmdirector train` wrote one)."""
        env = self.config.get("env", "?")
        copy = os.path.join(self.folder, "scene.json")
        return copy if is_scene_file(env) and os.path.isfile(copy) else env

    @property
    def agent(self) -> str:
        return self.config.get("agent", "?")

    @property
    def seed(self) -> int:
        return self.config.get("seed", 0)

    @property
    def start_area(self) -> str:
        return self.config.get("start_area", "far")

    @property
    def curve(self) -> list:
        """The eval.jsonl rows of the run's own evaluations."""
        return [r for r in self.evals if r.get("tag", "periodic") in CURVE_TAGS]

    @property
    def budget(self) -> int:
        """The environment steps its evaluations reach."""
        return max((r["env_steps"] for r in self.curve), default=0)

    @functools.cached_property
    def trace_episodes(self) -> list:
        """episodes(trace), cut once for all of a report's sections; [] without a trace."""
        return episodes(self.trace) if self.trace is not None else []


def _json(path, metrics=False):
    """The JSON of path, or None where it is missing or unreadable; metrics: null read as NaN (a
    metrics file; config files keep their nulls)."""
    return _read_json(path, metrics)[0]


def _read_json(path, metrics=False):
    """(the JSON of path or None, why it could not be read: None where it could or is missing)."""
    try:
        with open(path) as f:
            return (loads_metrics(f.read()) if metrics else json.load(f)), None
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError) as e:
        return None, f"{type(e).__name__}: {e}"


def _jsonl(path, bad=None):
    """The rows of a JSON-lines file (null as NaN); a line that cannot be read (cut by a kill) is
    left out, and its line number appended to the list `bad` where given."""
    rows = []
    try:
        with open(path) as f:
            for number, line in enumerate(f, 1):
                line = line.strip()
                if line:
                    try:
                        row = loads_metrics(line)
                    except ValueError:
                        row = None
                    if isinstance(row, dict):
                        rows.append(row)
                    elif bad is not None:
                        bad.append(number)
    except OSError:
        pass
    return rows


def _npz(path):
    try:
        with np.load(path) as d:
            return {k: d[k] for k in d.files}
    except (OSError, ValueError):
        return None


def final_trace_file(folder: str, final: dict | None = None) -> str | None:
    """The traces of the final evaluation final_eval.json (`final`) summarises, those of its
    step; without one (an unfinished run), or where that file is missing, the final traces
    with the most environment steps. (A finished run trained on to a larger budget and killed
    before its new final_eval.json holds newer traces that the old summary does not describe.)"""
    d = os.path.join(folder, "eval_traces")
    if not os.path.isdir(d):
        return None
    if isinstance(final, dict) and isinstance(final.get("env_steps"), int):
        path = os.path.join(d, f"final_{final['env_steps']:08d}.npz")
        if os.path.isfile(path):
            return path
    files = sorted(f for f in os.listdir(d) if f.startswith("final_") and f.endswith(".npz"))
    return os.path.join(d, files[-1]) if files else None


def latest_eval(folder: str, at_least: int = 0, tag: str = "eval"):
    """The latest `mmdirector eval` of a run under a tag: (<tag>_latest.json, its traces' path), or
    None where either is missing or it evaluated fewer than `at_least` environment steps (an
    earlier checkpoint than the final evaluation's)."""
    latest = _json(os.path.join(folder, f"{tag}_latest.json"), metrics=True)
    if not isinstance(latest, dict) or not isinstance(latest.get("env_steps"), int) or latest["env_steps"] < at_least:
        return None
    path = os.path.join(folder, "eval_traces", f"{tag}_{latest['env_steps']:08d}.npz")
    return (latest, path) if os.path.isfile(path) else None


def load_run(root: str, folder: str, evaluation: str = "final", skipped: list | None = None) -> RunData | None:
    """One run folder. evaluation="eval" reads a finished run's latest `mmdirector eval` in place
    of its final evaluation where it has one of the same checkpoint or a later one (the final one
    otherwise; RunData.evaluation says). None where its config.json cannot be read (with the
    folder and why appended to `skipped` where given); what else could not be read is in
    RunData.problems."""
    name = os.path.relpath(folder, root)
    try:
        run_format(folder)
    except ConfigError as e:
        if skipped is not None:
            skipped.append((name, str(e).replace(folder + os.sep, "")))
        return None
    cfg, why = _read_json(os.path.join(folder, "config.json"))
    if not isinstance(cfg, dict):
        if skipped is not None:
            skipped.append((name, f"config.json unreadable ({why or 'not a JSON object'})"))
        return None
    problems = []
    final, why = _read_json(os.path.join(folder, "final_eval.json"), metrics=True)
    corrupt = why is not None or (final is not None and not isinstance(final, dict))
    if corrupt:
        problems.append(f"final_eval.json is corrupt ({why or 'not a JSON object'}): shown without a final "
                        f"evaluation (curves only)")
        final = None
    result, trace_file, used = final, final_trace_file(folder, final), "final"
    if isinstance(final, dict) and trace_file is None:
        problems.append("final_eval.json has no traces in eval_traces/: no tables, maps or failures from it")
    if evaluation == "eval" and isinstance(final, dict):
        _, why = _read_json(os.path.join(folder, "eval_latest.json"), metrics=True)
        if why:
            problems.append(f"eval_latest.json is corrupt ({why}): the final evaluation read instead")
    latest = latest_eval(folder, final.get("env_steps", 0)) if evaluation == "eval" and isinstance(final, dict) else None
    if latest:
        (result, trace_file), used = latest, "eval"
    bad = []
    evals = _jsonl(os.path.join(folder, "eval.jsonl"), bad)
    if bad:
        problems.append(f"eval.jsonl: {len(bad)} unreadable line{'s' if len(bad) > 1 else ''} left out "
                        f"(line{'s' if len(bad) > 1 else ''} {', '.join(map(str, bad[:5]))}{', ...' if len(bad) > 5 else ''})")
    trace = _npz(trace_file) if trace_file else None
    if trace_file and trace is None:
        problems.append(f"{os.path.relpath(trace_file, folder)} is unreadable: no tables, maps or failures from it")
    behavior, why = _read_json(os.path.join(folder, "behavior.json"))
    if why:
        problems.append(f"behavior.json is unreadable ({why})")
    return RunData(name=name, folder=folder, config=cfg, evals=evals, final=final, trace=trace, trace_file=trace_file,
                   rmap=_npz(os.path.join(folder, "reachability_map.npz")), result=result, evaluation=used,
                   behavior=behavior, problems=problems, final_corrupt=corrupt)


def load_runs(root: str, evaluation: str = "final", skipped: list | None = None) -> list:
    """Every run folder below root, sorted by name (evaluation: see load_run); the folders whose
    config.json cannot be read are appended to `skipped` as (name, why), where given."""
    if evaluation not in EVALUATIONS:
        raise ConfigError(f"option 'evaluation': {evaluation!r}; valid: {', '.join(EVALUATIONS)}")
    runs, seen = [], set()
    for here, dirs, files in os.walk(root, followlinks=True):  # a folder of links to run folders works too
        real = os.path.realpath(here)
        if real in seen:  # a link back up the tree
            dirs[:] = []
            continue
        seen.add(real)
        if "config.json" in files:  # the root itself may be one run folder
            run = load_run(root, here, evaluation, skipped)
            if run is not None:
                runs.append(run)
            dirs[:] = []  # nothing below a run folder is another run
            continue
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
    if skipped is not None:
        skipped.sort()
    return sorted(runs, key=lambda r: r.name)


def episodes(trace: dict) -> list:
    """Per-episode views of a trace: [{"selected", "goal_distance_2d", "reachable", "base_pose",
    "action", "success", "collision", "length", "seed"}] (the per-decision arrays cut by the episode
    index; "reachable", "action" and "seed" None where the trace has none)."""
    out = []
    idx = trace["episode"]
    for i in range(len(trace["success"])):
        at = idx == i
        out.append({"selected": trace["selected"][at], "goal_distance_2d": trace["goal_distance_2d"][at],
                    "reachable": trace["reachable"][at].astype(bool) if "reachable" in trace else None,
                    "base_pose": trace["base_pose"][at], "success": bool(trace["success"][i]),
                    "action": trace["action"][at] if "action" in trace else None,
                    "collision": bool(trace["collision"][i]), "length": int(trace["length"][i]),
                    "seed": int(trace["seed"][i]) if "seed" in trace else None})
    return out


def trace_config(trace_path: str) -> dict:
    """The config.json of the run folder a trace file lies in (RUN/eval_traces/<name>.npz): the
    scene and start area its episodes were played in. ConfigError naming the path where it is
    missing or unreadable."""
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(trace_path))), "config.json")
    cfg = _json(path)
    if not isinstance(cfg, dict) or "env" not in cfg:
        raise ConfigError(f"{trace_path}: no readable {path} with an 'env' beside its eval_traces/ "
                          "(the scene and start area come from it)")
    return cfg


def export_runs(root: str, dest: str, light: bool = False, runs: list | None = None) -> list:
    """Copy the small files of every run folder below root (EXPORT_FILES, its PNG figures, the
    final evaluation's traces and those of the latest `mmdirector eval` under each tag, with its
    <tag>_latest.json) into dest, same layout, plus the sweep's sweep.json / status.json.
    `mmdirector report dir=<dest>` gives the same report, and copying dest into a sweep folder lets
    a rerun of the sweep skip these runs (they hold final_eval.json). light: without the figures,
    metrics.jsonl and the sweep's files (what a report reads, a tenth of the size). runs: root's runs
    where the caller has loaded them already. Returns the copied paths."""
    copied = []

    def copy(src, rel):
        out = os.path.join(dest, rel)
        os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
        shutil.copy2(src, out)
        copied.append(out)

    for name in () if light else EXPORT_ROOT_FILES:
        if os.path.isfile(os.path.join(root, name)):
            copy(os.path.join(root, name), name)
    for run in load_runs(root) if runs is None else runs:
        rel = os.path.relpath(run.folder, root)
        for name in EXPORT_FILES:
            if os.path.isfile(os.path.join(run.folder, name)) and not (light and name == "metrics.jsonl"):
                copy(os.path.join(run.folder, name), os.path.join(rel, name))
        for png in [] if light else sorted(glob.glob(os.path.join(run.folder, "*.png"))):
            copy(png, os.path.join(rel, os.path.basename(png)))
        if run.trace_file:
            copy(run.trace_file, os.path.join(rel, "eval_traces", os.path.basename(run.trace_file)))
        for summary in sorted(glob.glob(os.path.join(run.folder, "*_latest.json"))):  # eval, sampled, imagined, ...
            tag = os.path.basename(summary)[: -len("_latest.json")]
            latest = latest_eval(run.folder, tag=tag)
            if latest:
                if tag != "eval":  # eval_latest.json is one of EXPORT_FILES
                    copy(summary, os.path.join(rel, os.path.basename(summary)))
                copy(latest[1], os.path.join(rel, "eval_traces", os.path.basename(latest[1])))
    return copied
