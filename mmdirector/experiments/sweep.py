"""`mmdirector sweep`: a grid of agents x environments x seeds (x start areas) of `mmdirector train` runs.

  mmdirector sweep agents=mmdirector,director,dreamerv2 envs=empty seeds=0,1,2 out=runs/sweep_empty \\
      preset=cpu train.steps=20000 parallel=2
  mmdirector sweep ... ray_address=HOST:6379 num_cpus=4 num_gpus=1    # the same grid as Ray tasks
  mmdirector sweep ... only=empty_director_assisted_s1                 # one run alone (e.g. a failed one)

Every train option is `train.<option>` (train.steps, train.wm.deter, ...) and reaches each run's
TrainOptions; the grid sets env, agent, recipe, seed, start_area, preset and the run folder. The sweep
folder:

  <out>/sweep.json                    the options of the last invocation
  <out>/status.json                   every run: state (finished / failed / pending / running), its
                                      log, exit code and the last lines of its log when it failed
  <out>/demos/<env>[_<area>]/         one demonstration set per environment (and start area), seed 0,
                                      no probes, shared by all agents and seeds (+ <key>.log)
  <out>/<run>/                        the train run folder (see train/loop.py) and its train.log
  <out>/.sweep.lock                   held by the sweep running in the folder (one at a time)

Run names are <env>_<agent>_<recipe>_s<seed>, with _<area> before _s<seed> for start areas other
than far.
Rerunning the same command skips the finished runs (final_eval.json at the requested steps) and
starts the others again, which resumes them from their checkpoints (the train command's resume).
A finished run is skipped only if its config.json matches the grid's options (execution keys and
the demonstration folder aside): a run trained outside the sweep, or carried from another machine
with `mmdirector report export=`, joins it by being copied to <out>/<name>.
Local runs each get threads = cores // parallel unless train.threads is set; a Ray run gets
num_cpus threads.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
import typing
from dataclasses import dataclass, field

from mmdirector import config
from mmdirector.checkpoint import FolderBusyError, lock_folder
from mmdirector.config import ConfigError, option
from mmdirector.experiments.runners import Job, LocalRunner, RayRunner
from mmdirector.experiments.tables import count
from mmdirector.train.configuration import DEFAULT_RECIPE, check_recipe, protocol_agents

# TrainOptions fields that the sweep sets per run (and the sweep option that sets each)
GRID_KEYS = {"env": "envs", "agent": "agents", "seed": "seeds", "start_area": "start_areas", "preset": "preset",
             "recipe": "recipes", "run": "out"}
MAIN_AREA = "far"  # the paper's main experiments; other areas are marked in the run name


def _run_overrides_class():
    """TrainOptions without the grid's fields: the type of `train.*` (so train.env is an error)."""
    from mmdirector.train.options import TrainOptions
    hints = typing.get_type_hints(TrainOptions)
    fields = []
    for f in dataclasses.fields(TrainOptions):
        if f.name in GRID_KEYS:
            continue
        kw = {"default": f.default} if f.default is not dataclasses.MISSING else {"default_factory": f.default_factory}
        fields.append((f.name, hints[f.name], field(metadata=f.metadata, **kw)))
    cls = dataclasses.make_dataclass("RunOverrides", fields, frozen=True)
    cls.__module__ = __name__
    return cls


RunOverrides = _run_overrides_class()



@dataclass(frozen=True)
class SweepOptions:
    agents: tuple[str, ...] = option(("mmdirector", "director", "dreamerv2"), "agents (train's agent=), comma-separated")
    envs: tuple[str, ...] = option(("empty",), "environments, comma-separated (names or scene files, docs/scenes.md)")
    seeds: tuple[int, ...] = option((0, 1, 2), "seeds, comma-separated")
    start_areas: tuple[str, ...] = option((MAIN_AREA,), "start areas (near, mid, far), comma-separated")
    preset: str = option("cpu", "size preset of every run")
    recipes: tuple[str, ...] = option((DEFAULT_RECIPE,), "recipes (train's recipe=: the loss terms; paper, assisted), "
                                                       "comma-separated")
    out: str = option("runs/sweep", "sweep folder (run folders, demonstrations, status.json)")
    only: tuple[str, ...] = option((), "run only these runs (names as in status.json); empty = the whole grid")
    parallel: int = option(1, "local runs at once; each gets threads = cores // parallel unless train.threads is set")
    cores: int = option(0, "CPU cores shared by the local runs; 0 = those this process may use")
    ray_address: str = option("", "Ray cluster address (HOST:PORT, auto; local = start one here); empty = local processes")
    num_cpus: float = option(1.0, "Ray: CPUs per run (also its thread count)")
    num_gpus: float = option(0.0, "Ray: GPUs per run (a fraction shares a GPU between runs)")
    dry_run: bool = option(False, "print the runs and their commands, run nothing")
    protocol: bool = option(True, "the paper's per-environment protocol: in obstacle_base, director and dreamerv2 "
                                  "also run as director_relaxed / dreamerv2_relaxed (collision coefficient -0.01)")
    train: RunOverrides = field(default_factory=RunOverrides, metadata={"help": "options of every run"})

    def validate(self):
        for name in ("agents", "envs", "seeds", "start_areas", "recipes"):
            values = getattr(self, name)
            if not values:
                raise ConfigError(f"option {name!r} is empty")
            if len(set(values)) != len(values):
                raise ConfigError(f"option {name!r} repeats a value: {','.join(map(str, values))}")
        for recipe in self.recipes:
            check_recipe(recipe, "recipes")
        if self.parallel < 1 or self.cores < 0:
            raise ConfigError(f"options 'parallel' must be >= 1 and 'cores' >= 0, got {self.parallel}, {self.cores}")
        if self.num_cpus <= 0 or self.num_gpus < 0:
            raise ConfigError(f"options 'num_cpus' must be > 0 and 'num_gpus' >= 0, got {self.num_cpus}, "
                              f"{self.num_gpus}")


# ---------------------------------------------------------------------------------------- plan
def _arg(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if value is None:
        return "none"
    if isinstance(value, (list, tuple)):
        return ",".join(map(_arg, value))
    return repr(value) if isinstance(value, float) else str(value)


def run_name(env: str, agent: str, seed: int, area: str, recipe: str = DEFAULT_RECIPE) -> str:
    return f"{env}_{agent}_{recipe}_s{seed}" if area == MAIN_AREA else f"{env}_{agent}_{recipe}_{area}_s{seed}"


def _cores(opts) -> int:
    return opts.cores or len(os.sched_getaffinity(0))


def threads_per_run(opts) -> int:
    if opts.train.threads:
        return opts.train.threads
    if opts.ray_address:
        return max(1, int(opts.num_cpus))
    return max(1, _cores(opts) // opts.parallel)


def demos_ready(demos: dict) -> bool:
    """The sweep's own folder: a finished `mmdirector demos` (metadata is written after the last
    demonstration); a folder given as train.demos: any episodes, as the train command decides."""
    folder = demos["folder"]
    if demos["owned"]:
        from mmdirector.demos.collect import finished
        return finished(folder)
    return os.path.isdir(folder) and any(f.startswith("episode_") and f.endswith(".npz") for f in os.listdir(folder))


def plan(opts: SweepOptions):
    """The grid as ([run dicts], {demo key: demo dict}); every run's TrainOptions is built and
    validated here, so a bad option fails before anything starts."""
    from mmdirector.sim.scenes import is_scene_file, scene_option
    from mmdirector.train.options import TrainOptions
    from mmdirector.worldmodel.presets import resolve

    out = os.path.abspath(opts.out)
    defaults = config.flat_dict(config.to_dict(RunOverrides()))
    given = {k: v for k, v in config.flat_dict(config.to_dict(opts.train)).items() if v != defaults.get(k)}
    threads = threads_per_run(opts)
    runs, demos, named = [], {}, {}
    for env in opts.envs:
        scene = scene_option(env, "envs")
        env_arg = os.path.abspath(env) if is_scene_file(env) else env  # a scene file: for any working folder
        if named.setdefault(scene.name, env_arg) != env_arg:  # runs and demos are named by the scene
            raise ConfigError(f"option 'envs': {named[scene.name]} and {env_arg} are both scene {scene.name!r}; "
                              "give one of them another 'name'")
        for area in opts.start_areas:
            if area not in scene.start_areas:
                raise ConfigError(f"option 'start_areas': {env} has no start area {area!r}; valid: "
                                  f"{', '.join(scene.start_areas)}")
            key = scene.name if area == MAIN_AREA else f"{scene.name}_{area}"
            demo_dir = os.path.abspath(opts.train.demos) if opts.train.demos else os.path.join(out, "demos", key)
            for recipe, agent in ((r, a) for r in opts.recipes
                                  for a in (protocol_agents(env, opts.agents) if opts.protocol else opts.agents)):
                for seed in opts.seeds:
                    name = run_name(scene.name, agent, seed, area, recipe)
                    values = {**given, "env": env_arg, "agent": agent, "seed": seed, "start_area": area,
                              "preset": opts.preset, "recipe": recipe, "run": os.path.join(out, name), "demos": demo_dir,
                              "threads": threads, **({"probes": os.path.abspath(opts.train.probes)} if opts.train.probes else {})}
                    args = [f"{k}={_arg(v)}" for k, v in values.items()]
                    try:
                        train = config.override(TrainOptions(), config.parse_args(args))
                    except ConfigError as e:
                        raise ConfigError(f"run {name}: {e}") from None
                    runs.append({"name": name, "env": env, "agent": agent, "seed": seed, "start_area": area, "recipe": recipe,
                                 "folder": values["run"], "steps": train.steps, "demos": key, "options": train,
                                 "command": ["train", *args]})
            if key in demos:
                continue
            if any(d["folder"] == demo_dir for d in demos.values()):
                raise ConfigError(f"option 'train.demos': one folder {demo_dir} for several environments or "
                                  f"start areas; leave it empty (the sweep keeps one set per environment)")
            resolution = resolve(opts.preset, opts.train.wm).resolution
            owned = not opts.train.demos  # only the sweep's own folder is ever overwritten
            demos[key] = {"name": f"demos/{key}", "folder": demo_dir, "owned": owned,
                          "command": ["demos", f"env={env_arg}", f"out={demo_dir}", f"episodes={opts.train.demo_episodes}",
                                      "probes=0", "seed=0", f"resolution={resolution}", f"start_area={area}",
                                      f"workers={threads}", f"overwrite={str(owned).lower()}"]}
    return runs, demos


def finished(run: dict) -> bool:
    """The run holds a final evaluation at (at least) the requested steps."""
    try:
        with open(os.path.join(run["folder"], "final_eval.json")) as f:
            return json.load(f)["env_steps"] >= run["steps"]
    except (OSError, ValueError, KeyError):
        return False


def check_adopted(runs: list):
    """A finished run is skipped only if its config.json holds the options the grid gives it, apart
    from how it executed (train's EXECUTION_KEYS) and where its demonstrations lay: so a run
    trained elsewhere (its folder, or `mmdirector report export=` of it, copied to <out>/<name>)
    joins the sweep as it is, and a folder from another grid is an error, not a silent skip. The
    probe folder, a location like the demonstrations', counts only by whether there is one."""
    from mmdirector.train.options import EXECUTION_KEYS, option_differences

    bad = []
    for r in runs:
        diff = option_differences(r["folder"], r["options"], ignore=EXECUTION_KEYS | {"demos"}, presence={"probes"})
        if diff:
            bad.append(f"{r['name']}: {', '.join(diff)}")
    if bad:
        raise ConfigError("finished run folders with other options than this sweep gives them (move them away or "
                          "use the same options):\n  " + "\n  ".join(bad))


# -------------------------------------------------------------------------------------- status
class Status:
    """status.json: one entry per run and per demonstration set, rewritten after every change."""

    STATES = ("finished", "failed", "running", "pending")

    def __init__(self, out: str):
        self.path = os.path.join(out, "status.json")
        try:
            with open(self.path) as f:
                old = json.load(f)
        except (OSError, ValueError):
            old = {}
        self.runs, self.demos = old.get("runs", {}), old.get("demos", {})

    def entry(self, name: str) -> dict:
        table = self.demos if name.startswith("demos/") else self.runs
        return table.setdefault(name.removeprefix("demos/"), {})

    def set(self, name: str, state: str, **info):
        e = self.entry(name)
        e.update(info, state=state)
        if state != "failed":
            e.pop("error", None)

    def write(self):
        names = {s: sorted(n for n, e in self.runs.items() if e.get("state") == s) for s in self.STATES}
        data = {"updated": time.strftime("%Y-%m-%d %H:%M:%S"), "counts": {s: len(v) for s, v in names.items()},
                **names, "runs": self.runs, "demos": self.demos}
        config.write_json(self.path, data)


def _failure(result: dict) -> dict:
    lines = result["tail"] or []
    if result.get("error"):
        lines = lines + [result["error"]]
    return {"returncode": result["returncode"], "error": lines, "seconds": result["seconds"], "host": result["host"]}


# ----------------------------------------------------------------------------------------- run
def run_sweep(opts: SweepOptions) -> dict:
    """Run the grid (or `only`); returns {"finished": [...], "failed": [...], "skipped": [...]}."""
    runs, demos = plan(opts)
    names = [r["name"] for r in runs]
    unknown = [n for n in opts.only if n not in names]
    if unknown:
        raise ConfigError(f"option 'only': no run {', '.join(unknown)} in this grid; runs: {', '.join(names)}")
    selected = [r for r in runs if not opts.only or r["name"] in opts.only]
    out = os.path.abspath(opts.out)
    status = Status(out)
    done = {r["name"] for r in runs if finished(r)}
    for r in runs:  # states from the folders: a "running" left by a killed sweep is pending now
        e = status.entry(r["name"])
        state = "finished" if r["name"] in done else ("failed" if e.get("state") == "failed" else "pending")
        status.set(r["name"], state, env=r["env"], agent=r["agent"], recipe=r["recipe"], seed=r["seed"], start_area=r["start_area"],
                   folder=r["folder"], log=os.path.join(r["folder"], "train.log"))
    skipped = [r["name"] for r in selected if r["name"] in done]
    check_adopted([r for r in selected if r["name"] in done])
    todo = [r for r in selected if r["name"] not in done]
    jobs = [Job(d["name"], d["command"], os.path.join(out, "demos", f"{key}.log"), threads_per_run(opts))
            for key, d in demos.items() if any(r["demos"] == key for r in todo) and not demos_ready(d)]
    jobs += [Job(r["name"], r["command"], os.path.join(r["folder"], "train.log"), threads_per_run(opts),
                 after=f"demos/{r['demos']}" if any(j.name == f"demos/{r['demos']}" for j in jobs) else None,
                 info=r) for r in todo]
    print(f"sweep: {count(len(selected), 'run')} in {out}: {len(skipped)} finished (skipped), {len(todo)} to run"
          + (f", {count(len(jobs) - len(todo), 'demonstration set')} first" if len(jobs) > len(todo) else "")
          + (f"; on Ray at {opts.ray_address}" if opts.ray_address else
             f"; {opts.parallel} at a time, {count(threads_per_run(opts), 'thread')} each"))
    if opts.dry_run:
        for j in jobs:
            print(f"  {j.name}: mmdirector {' '.join(j.command)}")
        return {"finished": [], "failed": [], "skipped": skipped}
    os.makedirs(out, exist_ok=True)
    try:
        lock = lock_folder(out, ".sweep.lock", "sweep")
    except FolderBusyError as e:
        raise ConfigError(str(e)) from None
    with lock:
        config.save_json(opts, os.path.join(out, "sweep.json"))
        for j in jobs:
            status.set(j.name, "pending", log=j.log)
        status.write()
        done, failed = _execute(jobs, opts, out, status)
    print(f"sweep: {len(done)} finished, {len(skipped)} skipped, {len(failed)} failed"
          + (f" ({', '.join(failed)}); retry one alone with only=<name>, logs in status.json" if failed else ""))
    return {"finished": done, "failed": failed, "skipped": skipped}


def _execute(jobs: list, opts: SweepOptions, out: str, status: Status):
    runner = RayRunner(opts.ray_address, opts.num_cpus, opts.num_gpus, out) if opts.ray_address \
        else LocalRunner(opts.parallel)
    pending, outcome = list(jobs), {}  # name -> True (succeeded) / False
    done, failed = [], []
    total = sum(1 for j in jobs if not j.name.startswith("demos/"))
    try:
        while pending or runner.running:
            for job in list(pending):
                if job.after and job.after not in outcome:
                    continue
                if job.after and not outcome[job.after]:
                    pending.remove(job)
                    outcome[job.name] = False
                    failed.append(job.name)
                    status.set(job.name, "failed", error=[f"its demonstrations failed: see {job.after} in status.json"])
                    continue
                if runner.free() <= 0:
                    break
                pending.remove(job)
                runner.start(job)
                status.set(job.name, "running", started=time.strftime("%Y-%m-%d %H:%M:%S"),
                           attempts=status.entry(job.name).get("attempts", 0) + 1)
            status.write()
            for job, result in runner.wait(timeout=5.0):
                ok = result["returncode"] == 0 and (not job.info or finished(job.info))
                if result["returncode"] == 0 and not ok:
                    result["error"] = "exited 0 without final_eval.json at the requested steps"
                outcome[job.name] = ok
                if ok:
                    status.set(job.name, "finished", seconds=result["seconds"], host=result["host"], returncode=0)
                else:
                    status.set(job.name, "failed", **_failure(result))
                if job.name.startswith("demos/"):
                    continue
                (done if ok else failed).append(job.name)
                line = f"sweep: [{len(done) + len(failed)}/{total}] {job.name} "
                print(line + (f"finished in {result['seconds']:.0f} s" if ok else
                              f"FAILED (exit {result['returncode']}); log {job.log}:\n    "
                              + "\n    ".join(_failure(result)["error"][-5:])), flush=True)
            status.write()
    except KeyboardInterrupt:
        runner.stop()
        for job in jobs:
            if status.entry(job.name).get("state") == "running":
                status.set(job.name, "pending", note="interrupted; rerun the sweep to resume it")
        status.write()
        raise
    finally:
        runner.close()
    return done, failed


def sweep_command(opts: SweepOptions) -> int:
    result = run_sweep(opts)
    return 1 if result["failed"] else 0
