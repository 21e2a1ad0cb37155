"""`mmdirector reproduce`: the paper's comparison as one declared grid, run by `mmdirector sweep`,
with its canonical results written to results/paper/.

  mmdirector reproduce                                   # every cell of GRID (days on 2 cores)
  mmdirector reproduce envs=empty seeds=0 parallel=2     # a part of it; rerunning resumes / skips
  mmdirector reproduce ... ray_address=HOST:6379 num_cpus=2   # the same cells as Ray tasks
  mmdirector reproduce collect=true                      # only (re)write results/paper/ from the runs

The grid (GRID): environments x agents x recipes x seeds at one budget, the paper's main start
area. The runs go to `runs=` (default runs/reproduce/, a sweep folder: `mmdirector sweep`'s
resume, skip and retry rules hold); after the sweep, `mmdirector report` of that folder gives
results/paper/ (only small files: table2.md / .csv, runs.csv, one success-curve figure per
environment and recipe, and cells.md / cells.json: which cells of the grid have finished runs,
how many seeds, at what budget and from which code version). With `selection=true` each finished
run's `mmdirector analyze selection` (selection at fixed base poses) is made where missing and
summarised too; summary.md is the table the README shows (`readme=README.md` writes it there,
between the README_BEGIN and README_END markers).

results/paper/runs/ keeps each run's small files (what the report reads, and its selection.json;
no checkpoints, episodes or figures), and collect reads the runs there together with those of
`runs=` (a run of the same name in `runs=` replaces its copy). So results/paper/ is rebuilt from
the repository alone on a new machine, where `runs=` is empty, and a cell run there adds to it;
a run whose finished copy is kept there is not trained again (delete the copy to rerun it).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass

from mmdirector import config
from mmdirector.config import ConfigError, option
from mmdirector.runfolder import code_version, code_versions, saved_amp

# The paper's comparison (Table II and the success curves): every cell this project declares.
GRID = {"envs": ("empty", "obstacle_base", "obstacle_arm", "room"),
        "agents": ("mmdirector", "director", "dreamerv2"),
        "recipes": ("paper", "assisted"),
        "seeds": (0, 1, 2),
        "steps": 30000,  # the paper trains 2M environment steps; 30000 is what 2 cores manage in about an hour a run
        "preset": "cpu"}
RESULT_FILES = ("table2.md", "table2.csv", "runs.csv")
ARCHIVE = "runs"  # results/paper/runs/<run>/: the small files of every run the results come from
SELECTION_JSON = os.path.join("analysis", "selection", "selection.json")


@dataclass(frozen=True)
class ReproduceOptions:
    envs: tuple[str, ...] = option(GRID["envs"], "environments of the grid to run (a subset of GRID's)")
    agents: tuple[str, ...] = option(GRID["agents"], "agents of the grid to run")
    recipes: tuple[str, ...] = option(GRID["recipes"], "recipes of the grid to run")
    seeds: tuple[int, ...] = option(GRID["seeds"], "seeds of the grid to run")
    steps: int = option(GRID["steps"], "environment steps of every run (the grid's budget)")
    preset: str = option(GRID["preset"], "size preset of every run")
    runs: str = option("runs/reproduce", "the sweep folder of the runs (resumed, finished runs skipped)")
    results: str = option("results/paper", "where the canonical results go (small files only; each run's in its runs/, "
                                           "which collect reads with the runs of runs=)")
    parallel: int = option(1, "local runs at once (one torch thread each when 2)")
    ray_address: str = option("", "Ray cluster address; empty = local processes")
    num_cpus: float = option(1.0, "Ray: CPUs per run")
    num_gpus: float = option(0.0, "Ray: GPUs per run")
    collect: bool = option(False, "run nothing: only write results/ from the runs already there (in runs= and in "
                                  "<results>/runs/)")
    selection: bool = option(False, "also make each finished run's `analyze selection` where missing (minutes a run); "
                                    "without it, those already made are summarised")
    readme: str = option("", "a README whose block between the README_BEGIN and README_END markers becomes "
                             "summary.md (the project's own: README.md); empty = none")
    dry_run: bool = option(False, "print the runs and their commands, run nothing")

    def validate(self):
        for name in ("envs", "agents", "recipes", "seeds"):
            extra = [v for v in getattr(self, name) if v not in GRID[name]]
            if extra:
                raise ConfigError(f"option {name!r}: {', '.join(map(str, extra))} not in the declared grid "
                                  f"({', '.join(map(str, GRID[name]))}); use `mmdirector sweep` for other runs")
        if self.steps < 1:
            raise ConfigError(f"option 'steps' must be >= 1, got {self.steps}")


def sweep_options(opts: ReproduceOptions):
    from mmdirector.experiments.sweep import SweepOptions
    args = {"agents": ",".join(opts.agents), "envs": ",".join(opts.envs), "seeds": ",".join(map(str, opts.seeds)),
            "recipes": ",".join(opts.recipes), "preset": opts.preset, "out": opts.runs, "parallel": str(opts.parallel),
            "ray_address": opts.ray_address, "num_cpus": str(opts.num_cpus), "num_gpus": str(opts.num_gpus),
            "protocol": "false", "dry_run": str(opts.dry_run).lower(), "train.steps": str(opts.steps)}
    return config.override(SweepOptions(), args)


def cells(runs: list) -> list:
    """One row per cell of the whole GRID: (env, agent, recipe, finished seeds, their budget, the
    code versions that trained them, from each run's run.json; runs from before it recorded them
    count as "unrecorded")."""
    from mmdirector.sim.scenes import scene_name
    done = {}
    for r in runs:
        if r.final is not None and r.start_area == "far":
            done.setdefault((r.env, r.agent, r.recipe), []).append(
                (r.seed, r.final.get("env_steps"), code_versions(r.folder)))
    rows = []
    for env in GRID["envs"]:
        for agent in GRID["agents"]:
            for recipe in GRID["recipes"]:
                got = sorted(done.get((scene_name(env), agent, recipe), []))
                rows.append({"env": env, "agent": agent, "recipe": recipe, "seeds": [s for s, _, _ in got],
                             "env_steps": sorted({n for _, n, _ in got}),
                             "code": list(dict.fromkeys(v for _, _, vs in got for v in vs))})
    return rows


README_BEGIN = "<!-- results/paper/summary.md: written by `mmdirector reproduce collect=true readme=README.md` -->"
README_END = "<!-- end of results/paper/summary.md -->"


def selection_scores(runs: list, compute: bool) -> dict:
    """{run folder: its selection.json} for the finished runs whose `analyze selection` (default
    paths) is there for their present checkpoint, or is made now where compute."""
    from mmdirector.experiments.selection import AnalyzeOptions, analyze_run, reusable
    out = {}
    for r in runs:
        if r.final is None:
            continue
        opts = AnalyzeOptions(run=r.folder)
        found, _ = reusable(r.folder, opts)
        if found is None and compute:
            found = analyze_run(r.folder, opts, os.path.join(r.folder, "analysis", "selection"))
        if found is not None:
            out[r.folder] = found
    return out


def archive_runs(root: str, local: list, selections: dict, archive: str) -> None:
    """Copy the small files of root's runs (`local`, loaded) into archive/<run>/, each replacing its
    older copy, with the run's selection.json where `selections` has it for its present checkpoint.
    An unfinished run does not replace a finished copy (a rerun that failed keeps the old result)."""
    from mmdirector.experiments.runs import export_runs
    with tempfile.TemporaryDirectory(dir=os.path.dirname(os.path.abspath(archive))) as tmp:
        export_runs(root, tmp, light=True, runs=local)
        for r in local:
            rel = os.path.relpath(r.folder, root)
            dest = os.path.join(archive, rel)
            if r.final is None and os.path.isfile(os.path.join(dest, "final_eval.json")):
                continue
            if r.folder in selections:
                out = os.path.join(tmp, rel, SELECTION_JSON)
                os.makedirs(os.path.dirname(out), exist_ok=True)
                shutil.copyfile(os.path.join(r.folder, SELECTION_JSON), out)
            if os.path.isdir(dest):
                shutil.rmtree(dest)
            os.makedirs(os.path.dirname(dest), exist_ok=True)
            os.replace(os.path.join(tmp, rel), dest)


def archived_selections(runs: list) -> dict:
    """{run folder: its selection.json} for the archived runs that hold one."""
    import json
    out = {}
    for r in runs:
        try:
            with open(os.path.join(r.folder, SELECTION_JSON)) as f:
                out[r.folder] = json.load(f)
        except (OSError, ValueError):
            pass
    return out


def run_arithmetic(folder: str) -> str:
    """bf16 where the run folder's worldmodel.json says amp (true or "true"), else fp32."""
    return "bf16" if saved_amp(folder) == "true" else "fp32"


def summary(rows: list, table2: list, selections: dict, runs: list) -> str:
    """summary.md: per filled cell, its seeds, their budget and the code versions that trained them
    (cells), success, arm-selecting trajectories, near share (per trajectory,
    pooled), first-arm ratio (table2.csv) and the fixed-pose precision / recall against
    path_reachable (mean over the seeds analysed); arithmetic: fp32, or bf16 where the runs trained
    with bf16 autocast (their worldmodel.json's amp)."""
    from mmdirector.experiments.tables import fmt
    from mmdirector.sim.scenes import scene_name
    t2 = {(t["env"], t["agent"], t["recipe"]): t for t in table2}
    fixed, arithmetic = {}, {}
    for r in runs:
        if r.final is not None:
            arithmetic.setdefault((r.env, r.agent, r.recipe), set()).add(run_arithmetic(r.folder))
        if r.folder in selections:
            fixed.setdefault((r.env, r.agent, r.recipe), []).append(selections[r.folder]["scores"]["vs_path_reachable"])
    lines = ["| env | agent | recipe | seeds | env steps | trained by code | arithmetic | success | trajectories with arm | "
             "near share | pooled near share | first-arm ratio | fixed poses: precision / recall (seeds) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in rows:
        key = (scene_name(c["env"]), c["agent"], c["recipe"])
        if not c["seeds"] or key not in t2:
            continue
        t, f = t2[key], fixed.get(key, [])

        def mean(k):
            vals = [float(v[k]) for v in f if v.get(k) is not None]
            return fmt(sum(vals) / len(vals)) if vals else "–"
        def num(k):  # a table2.csv cell: a number, or empty for none
            try:
                return float(t[k])
            except (TypeError, ValueError):
                return None
        arm = f"{t['first_arm_trajectories']} / {t['trajectories']}"
        kinds = ", ".join(sorted(arithmetic.get(key, set()))) or "–"
        steps = ", ".join(map(str, c["env_steps"])) or "–"
        lines.append(f"| {c['env']} | {c['agent']} | {c['recipe']} | {len(c['seeds'])} | {steps} | "
                     f"{', '.join(c['code']) or '–'} | {kinds} | {fmt(num('success_rate'))} | "
                     f"{arm} | {fmt(num('arm_near_mean'))} | {fmt(num('arm_near_share'))} | {fmt(num('first_arm_ratio'))} | "
                     f"{mean('precision')} / {mean('recall')} ({len(f)}) |")
    return "\n".join(lines) + "\n"


def write_readme_block(readme: str, block: str):
    """Replace the text between README_BEGIN and README_END in readme by block (atomically)."""
    try:
        with open(readme) as f:
            text = f.read()
    except OSError as e:
        raise ConfigError(f"option 'readme': {readme}: {e.strerror}") from None
    if text.count(README_BEGIN) != 1 or text.count(README_END) != 1:
        raise ConfigError(f"option 'readme': {readme} needs one line {README_BEGIN!r} and one line {README_END!r}")
    head, rest = text.split(README_BEGIN)
    _, tail = rest.split(README_END)
    with open(readme + ".tmp", "w") as f:
        f.write(head + README_BEGIN + "\n" + block + README_END + tail)
    os.replace(readme + ".tmp", readme)


def collect(opts: ReproduceOptions) -> dict:
    """results/paper/ from the runs folder: the report's tables and curves, and the filled cells."""
    from mmdirector.experiments.report import ReportOptions, write_report
    from mmdirector.experiments.runs import load_runs
    archive = os.path.join(opts.results, ARCHIVE)
    local = load_runs(opts.runs) if os.path.isdir(opts.runs) else []
    if not local and not os.path.isdir(archive):
        raise ConfigError(f"option 'runs': no run folders below {opts.runs}, and no {archive} to collect from; "
                          "run `mmdirector reproduce` first")
    os.makedirs(archive, exist_ok=True)
    if local:
        archive_runs(opts.runs, local, selection_scores(local, opts.selection), archive)
    runs = load_runs(archive)
    if not runs:
        raise ConfigError(f"option 'runs': no run folders below {opts.runs} or {archive}")
    with tempfile.TemporaryDirectory() as tmp:
        write_report(ReportOptions(dir=archive, out=tmp))
        for name in RESULT_FILES:
            if os.path.exists(os.path.join(tmp, name)):
                shutil.copyfile(os.path.join(tmp, name), os.path.join(opts.results, name))
        for here, _, files in os.walk(tmp):  # one success-curve figure per environment (and recipe)
            for f in files:
                if f.startswith("success_") and f.endswith(".png"):
                    sub = os.path.relpath(here, tmp)
                    name = f if sub == "." else f"{sub.removeprefix('recipe_')}_{f}"
                    shutil.copyfile(os.path.join(here, f), os.path.join(opts.results, name))
    rows = cells(runs)
    version = code_version()
    filled = sum(bool(r["seeds"]) for r in rows)
    info = {"code_version": version, "grid": {k: list(v) if isinstance(v, tuple) else v for k, v in GRID.items()},
            "filled_cells": filled, "cells": rows}
    import csv
    with open(os.path.join(opts.results, "table2.csv")) as f:
        table2 = list(csv.DictReader(f))
    selections = archived_selections(runs)
    info["selection_runs"] = sorted(os.path.relpath(p, archive) for p in selections)
    block = summary(rows, table2, selections, runs)
    with open(os.path.join(opts.results, "summary.md"), "w") as f:
        f.write(block)
    if opts.readme:
        write_readme_block(opts.readme, block)
    config.write_json(os.path.join(opts.results, "cells.json"), info)
    lines = [f"# The grid's cells: {filled} of {len(rows)} with finished runs", "",
             f"Written by `mmdirector reproduce` (code {version}) from {opts.runs} and the runs kept in "
             f"{ARCHIVE}/; the runs' own numbers are in "
             f"table2.md. Budget of the grid: {GRID['steps']} environment steps, preset {GRID['preset']}, seeds "
             f"{', '.join(map(str, GRID['seeds']))}.", "",
             "| env | agent | recipe | finished seeds | env steps | trained by code |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['env']} | {r['agent']} | {r['recipe']} | {', '.join(map(str, r['seeds'])) or '-'} | "
              f"{', '.join(map(str, r['env_steps'])) or '-'} | {', '.join(r['code']) or '-'} |" for r in rows]
    with open(os.path.join(opts.results, "cells.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return info


def archived_finished(sweep, archive: str) -> list:
    """Names of the sweep's runs that are not finished in its folder but whose finished copy (at
    the grid's steps, with the grid's options) is kept in the archive: a new machine, whose runs/
    is empty, does not train again a cell the repository already holds. Delete a copy to rerun it."""
    from mmdirector.experiments.sweep import check_adopted, finished, plan
    runs, _ = plan(sweep)
    kept = [{**r, "folder": os.path.join(archive, r["name"])} for r in runs if not finished(r)]
    kept = [r for r in kept if finished(r)]
    check_adopted(kept)
    return [r["name"] for r in kept]


def reproduce_command(opts: ReproduceOptions) -> int:
    opts.validate()
    failed = []
    if not opts.collect:
        from dataclasses import replace
        from mmdirector.experiments.sweep import plan, run_sweep
        sweep = sweep_options(opts)
        archive = os.path.join(opts.results, ARCHIVE)
        kept = archived_finished(sweep, archive)
        todo = [r["name"] for r in plan(sweep)[0] if r["name"] not in kept]
        if kept:
            print(f"reproduce: {len(kept)} of the runs finished already, kept in {archive}/ (not rerun; delete a "
                  f"copy to rerun it): {', '.join(kept)}")
        if todo:
            failed = run_sweep(replace(sweep, only=tuple(todo)) if kept else sweep)["failed"]
        if opts.dry_run:
            return 0
    info = collect(opts)
    print(f"reproduce: {info['filled_cells']} of {len(info['cells'])} cells filled -> {opts.results}/ "
          f"(cells.md, table2.md, success curves); code {info['code_version']}")
    return 1 if failed else 0

