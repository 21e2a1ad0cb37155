"""`mmdirector demos`: collect expert demonstrations and probe episodes into dataset folders.

Layout (one environment; with env=all, `out` is a parent holding one such folder per environment):

    <out>/episode_000000.npz ...         demonstrations (docs/data_format.md, demo labels included)
    <out>/metadata.json                  environment, versions, seed, counts, stage lengths, rejections
    <out>/probes/episode_000000.npz ...  probe episodes (negatives, see probes.py), same format
    <out>/probes/metadata.json

`load_dataset(<out>)` sees only the demonstrations; the probes load with `load_dataset(<out>/probes)`.

Determinism: episode i of stream s (0 demos, 1 probes) draws everything from the seed sequence
(seed, s, i, attempt), so a dataset depends on the seed only, not on the number of workers. A failed
attempt is never hidden: it is counted with its reason, and the next attempt uses the next seed.
Workers are 'spawn' processes, each with its own environment, single-threaded numerics.
"""
from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

import mmdirector
from mmdirector.config import ConfigError, to_dict, write_json
from mmdirector.data.episodes import SUBGOAL_K, save_episode
from mmdirector.demos import planner
from mmdirector.demos.expert import STOP_BAND, NoStopPosition, demo_episode, stop_candidates
from mmdirector.demos.probes import check_probe_kinds, probe_episode, probe_kinds
from mmdirector.demos.rollout import ExpertFailure, Rollout
from mmdirector.sim import actions, robot
from mmdirector.sim.scenes import SCENES, get_scene, is_scene_file, scene_option

PROBES_DIR = "probes"
MAX_ATTEMPTS = 20  # per episode; more failures than this is a bug, not bad luck
MAX_STEPS = 1000  # the env's time limit during collection: far above any demo, never truncates
STREAMS = {"demos": 0, "probes": 1}


@dataclass(frozen=True)
class DemoOptions:
    env: str = field(default="empty", metadata={"help": "environment (empty, obstacle_base, obstacle_arm, room), the path of a scene file (*.json, docs/scenes.md), or all"})
    episodes: int = field(default=100, metadata={"help": "demonstrations per environment"})
    probes: int = field(default=20, metadata={"help": "probe episodes (negatives) per environment, in <out>/probes"})
    probe_kinds: str = field(default="", metadata={"help": "comma-separated probe kinds, taken in turn (near_miss, "
                                                           "far_miss, arm_contact, base_contact); empty = the scene's "
                                                           "mix: near_miss, and both contacts where it has obstacles"})
    out: str = field(default="", metadata={"help": "dataset folder (env=all: parent folder); default data/demos[/<env>]"})
    seed: int = field(default=0, metadata={"help": "episode i uses seeds derived from (seed, i)"})
    workers: int = field(default=0, metadata={"help": "worker processes; 0 = one per CPU core, 1 = in this process"})
    resolution: int = field(default=64, metadata={"help": "camera image size (pixels)"})
    start_area: str = field(default="far", metadata={"help": "start area of the episodes (near, mid, far)"})
    overwrite: bool = field(default=False, metadata={"help": "replace the episodes already in out"})
    stop_band: str = field(default=f"{STOP_BAND[0]},{STOP_BAND[1]}",
                           metadata={"help": "nearest,farthest base-goal distance [m] at which the expert stops the "
                                             "base and hands over to the arm"})
    arm_noise: float = field(default=0.0, metadata={"help": "(ours, DART-style) probability per arm step that the expert takes a "
                                                            "random arm action one joint off its plan's and replans from there (at most "
                                                            "2 per demo; the demo's `expert` key marks them and imitation skips "
                                                            "them); 0 = the plain expert"})

    def validate(self):
        if self.env != "all":
            scene_option(self.env, or_all=True)
        if self.episodes < 1 or self.probes < 0:
            raise ConfigError(f"episodes must be >= 1 and probes >= 0, got {self.episodes} and {self.probes}")
        if not 0.0 <= self.arm_noise < 1.0:
            raise ConfigError(f"option 'arm_noise': a probability in [0, 1), got {self.arm_noise}")
        if self.workers < 0 or self.resolution < 8 or self.seed < 0:
            raise ConfigError(f"workers and seed must be >= 0 and resolution >= 8, got workers={self.workers}, "
                              f"seed={self.seed}, resolution={self.resolution}")
        for name in self.envs():
            try:
                self.kinds(name)
            except ValueError as e:
                raise ConfigError(f"option 'probe_kinds': {e}") from None
            if self.start_area not in get_scene(name).start_areas:
                raise ConfigError(f"option 'start_area': {name} has no start area {self.start_area!r}; valid: "
                                  f"{', '.join(get_scene(name).start_areas)}")
        self.band()

    def band(self) -> tuple:
        """stop_band as (nearest, farthest) in metres."""
        try:
            near, far = (float(v) for v in self.stop_band.split(","))
        except ValueError:
            raise ConfigError(f"option 'stop_band': expected two distances in metres as NEAR,FAR "
                              f"(e.g. 0.45,0.7), got {self.stop_band!r}") from None
        if not 0 < near <= far:
            raise ConfigError(f"option 'stop_band': need 0 < NEAR <= FAR, got {self.stop_band!r}")
        return near, far

    def kinds(self, env: str) -> tuple:
        """The probe kinds of env, taken in turn by episode index."""
        scene = get_scene(env)
        if not self.probe_kinds:
            return probe_kinds(scene)
        return check_probe_kinds(scene, [k.strip() for k in self.probe_kinds.split(",") if k.strip()])

    def envs(self):
        """The scenes to collect: names, or a scene file's path (the workers load it themselves)."""
        if self.env == "all":
            return list(SCENES)
        return [os.path.abspath(self.env) if is_scene_file(self.env) else get_scene(self.env).name]

    def folder(self, env: str) -> str:
        if self.env == "all":
            return os.path.join(self.out or os.path.join("data", "demos"), env)
        return self.out or os.path.join("data", "demos", get_scene(env).name)


# ------------------------------------------------------------------------------------- worker
_STATE = {}  # per worker process: (env, resolution, start_area) -> Rollout
_CANDIDATES = {}  # per worker process: (env, resolution, start_area, stop band) -> stop candidates


def _rollout(env_name, resolution, start_area, band):
    """This process's own environment (made on first use) and its stop candidates in band."""
    key = (env_name, resolution, start_area)
    if key not in _STATE:
        env = mmdirector.make_env(env_name, mode="train", resolution=resolution, start_area=start_area,
                                  max_steps=MAX_STEPS)
        _STATE[key] = Rollout(env, planner.ClearanceGrid(env.unwrapped.scene))
    if key + (band,) not in _CANDIDATES:
        try:
            _CANDIDATES[key + (band,)] = stop_candidates(_STATE[key], band)
        except NoStopPosition as e:  # a ConfigError: travels from a worker, one line; named by the env given
            raise NoStopPosition(f"env {env_name}: {e}" if is_scene_file(env_name) else str(e)) from None
    return _STATE[key], _CANDIDATES[key + (band,)]


def collect_one(task) -> dict:
    """Make and save one episode; returns its summary (lengths, attempts, rejection reasons).

    task: (env_name, stream "demos"/"probes", index, seed, resolution, start_area, path, probe kinds,
    stop band, arm noise).
    """
    env_name, stream, index, seed, resolution, start_area, path, kinds, band, arm_noise = task
    rollout, candidates = _rollout(env_name, resolution, start_area, band)
    kinds = ("demo",) if stream == "demos" else kinds
    kind = kinds[index % len(kinds)]
    rejections = []
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, STREAMS[stream], index, attempt])
        try:
            ep = demo_episode(rollout, candidates, rng, arm_noise) if kind == "demo" else probe_episode(rollout, kind, rng)
        except ExpertFailure as f:
            rejections.append(f.reason)
            continue
        save_episode(path, ep)
        base_end = int(ep["stage_ends"][0])
        dist = np.linalg.norm(ep["priv_ee_position"] - rollout.goal, axis=1)
        return {"file": os.path.basename(path), "kind": kind, "attempts": attempt + 1, "rejections": rejections,
                "length": len(ep["reward"]), "base_steps": base_end, "arm_steps": len(ep["reward"]) - 1 - base_end,
                "goal_in_view_steps": int(ep["priv_goal_in_view"].sum()), "success": bool(ep["reward"][-1] > 0),
                "collisions": int(ep["collision"].sum()), "final_goal_distance": round(float(dist[-1]), 4),
                "perturbed_steps": int((~ep["expert"]).sum()) if "expert" in ep else 0}
    raise RuntimeError(f"{env_name} {stream} episode {index}: {MAX_ATTEMPTS} attempts failed "
                       f"({dict(Counter(rejections))})")


@contextlib.contextmanager
def _single_threaded_children():
    """Workers inherit these variables: one numerical thread each, so `workers` processes use
    `workers` cores (and torch, if a worker ever imports it, does not oversubscribe either)."""
    names = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
    old = {n: os.environ.get(n) for n in names}
    os.environ.update({n: "1" for n in names})
    try:
        yield
    finally:
        for n, v in old.items():
            if v is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = v


# ------------------------------------------------------------------------------------ dataset
def _stats(values):
    v = np.asarray(values, dtype=np.float64)
    return {"min": int(v.min()), "mean": round(float(v.mean()), 2), "max": int(v.max())} if len(v) else None


# The band of every dataset made before metadata.json recorded it.
LEGACY_STOP_BAND = [0.45, 0.7]


def stop_band(band=STOP_BAND) -> list:
    """band as metadata.json's `stop_band_m` (default: the default expert's [nearest, farthest]
    base-goal distance [m] at which it hands over to the arm)."""
    return [round(float(v), 3) for v in band]


def finished(folder: str) -> bool:
    """Whether a dataset folder holds a finished `mmdirector demos` run: metadata.json is written
    after the last episode, so a generation killed part way has episodes but no metadata."""
    return os.path.exists(os.path.join(folder, "metadata.json"))


def check_stop_band(folder: str) -> str | None:
    """A note when the demos in folder were made by an expert with another hand-over band than
    this code's, else None."""
    try:
        with open(os.path.join(folder, "metadata.json")) as f:
            band = json.load(f).get("stop_band_m", LEGACY_STOP_BAND)
    except (OSError, json.JSONDecodeError):
        return None
    now = stop_band()
    if band == now:
        return None
    return (f"{folder}: demonstrations made by an expert that hands over to the arm at {band[0]}-{band[1]} m "
            f"from the goal; this code's default expert hands over at {now[0]}-{now[1]} m "
            f"(a new demo folder regenerates them; `mmdirector demos stop_band=...` sets another band)")


def metadata(env_name, stream, summaries, opts: DemoOptions, seconds: float) -> dict:
    """The dataset's metadata.json content from the episodes' summaries."""
    scene = get_scene(env_name)
    rejections = Counter(r for s in summaries for r in s["rejections"])
    steps = sum(s["length"] for s in summaries)
    meta = {
        "environment": scene.name, "env_id": scene.env_id, "kind": stream,
        **({"scene_file": os.path.abspath(env_name)} if is_scene_file(env_name) else {}),
        "robot_version": robot.ROBOT_VERSION, "action_table_version": actions.ACTION_TABLE_VERSION,
        "resolution": opts.resolution, "start_area": opts.start_area, "seed": opts.seed, "subgoal_k": SUBGOAL_K,
        "env_mode": "train", "env_max_steps": MAX_STEPS,
        "stop_band_m": stop_band(opts.band()),
        "episodes": len(summaries), "steps": steps,
        "stage_lengths": {"base": _stats([s["base_steps"] for s in summaries]),
                          "arm": _stats([s["arm_steps"] for s in summaries]),
                          "episode": _stats([s["length"] for s in summaries])},
        "goal_in_view_fraction": round(sum(s["goal_in_view_steps"] for s in summaries) / max(steps, 1), 4),
        "successes": sum(s["success"] for s in summaries),
        "collision_steps": sum(s["collisions"] for s in summaries),
        "perturbed_steps": sum(s["perturbed_steps"] for s in summaries),  # arm_noise: actions imitation skips
        "attempts": sum(s["attempts"] for s in summaries),
        "rejected_attempts": sum(rejections.values()), "rejections": dict(sorted(rejections.items())),
        "seconds": round(seconds, 1), "options": to_dict(opts), "files": summaries,
    }
    if stream == "probes":
        meta["probe_kinds"] = dict(Counter(s["kind"] for s in summaries))
    elif opts.probes:
        meta["probes_dir"] = PROBES_DIR
    return meta


def _prepare(folder, overwrite):
    """Create `folder`; an existing dataset there is an error unless overwrite. Returns the old
    episode files: they are replaced one by one (atomically) and the stale rest removed at the
    end, so a reader never finds the folder half emptied."""
    os.makedirs(folder, exist_ok=True)
    old = sorted(f for f in os.listdir(folder) if f.startswith("episode_") and f.endswith(".npz"))
    if (old or os.path.exists(os.path.join(folder, "metadata.json"))) and not overwrite:
        raise ConfigError(f"{folder} already holds a dataset ({len(old)} episodes); pass overwrite=true to "
                          f"replace it, or choose another out=")
    return old


def _remove_dataset(folder):
    if os.path.isdir(folder):
        for f in os.listdir(folder):
            if (f.startswith("episode_") and f.endswith(".npz")) or f == "metadata.json":
                os.remove(os.path.join(folder, f))


def collect(opts: DemoOptions, progress=True) -> dict:
    """Collect the datasets of `opts`; returns {env: {"demos": metadata, "probes": metadata or None}}."""
    jobs = []  # (env, stream, folder, count)
    for env_name in opts.envs():
        folder = opts.folder(env_name)
        jobs.append((env_name, "demos", folder, opts.episodes))
        if opts.probes:
            jobs.append((env_name, "probes", os.path.join(folder, PROBES_DIR), opts.probes))
        elif opts.overwrite:  # probes from an earlier run would no longer belong to these demos
            _remove_dataset(os.path.join(folder, PROBES_DIR))
    old = {folder: _prepare(folder, opts.overwrite) for _, _, folder, _ in jobs}
    workers = opts.workers or os.cpu_count() or 1
    results = {}
    with contextlib.ExitStack() as stack:
        run = map
        if workers > 1:
            stack.enter_context(_single_threaded_children())
            pool = stack.enter_context(multiprocessing.get_context("spawn").Pool(workers))
            run = lambda fn, tasks: pool.imap(fn, tasks, chunksize=1)  # noqa: E731 (ordered results)
        band = opts.band()
        for env_name, stream, folder, count in jobs:
            kinds = opts.kinds(env_name)
            tasks = [(env_name, stream, i, opts.seed, opts.resolution, opts.start_area,
                      os.path.join(folder, f"episode_{i:06d}.npz"), kinds, band, opts.arm_noise) for i in range(count)]
            start = time.perf_counter()
            summaries = list(tqdm(run(collect_one, tasks), total=count, desc=f"{env_name} {stream}",
                                  disable=not progress, leave=True))
            meta = metadata(env_name, stream, summaries, opts, time.perf_counter() - start)
            write_json(os.path.join(folder, "metadata.json"), meta)
            for f in set(old[folder]) - {s["file"] for s in summaries}:  # from a larger earlier run
                os.remove(os.path.join(folder, f))
            results.setdefault(env_name, {"demos": None, "probes": None})[stream] = meta
    return results


def demos_command(opts: DemoOptions):
    results = collect(opts)
    for env_name, r in results.items():
        d = r["demos"]
        sl = d["stage_lengths"]
        line = (f"{env_name}: {d['episodes']} demos in {d['seconds']} s -> {opts.folder(env_name)}; base "
                f"{sl['base']['min']}/{sl['base']['mean']}/{sl['base']['max']}, arm "
                f"{sl['arm']['min']}/{sl['arm']['mean']}/{sl['arm']['max']} steps (min/mean/max); goal in view "
                f"{d['goal_in_view_fraction']:.2f}; rejected {d['rejected_attempts']} {d['rejections'] or ''}")
        if r["probes"]:
            p = r["probes"]
            line += (f"\n  {p['episodes']} probes {p['probe_kinds']} in {p['seconds']} s; "
                     f"rejected {p['rejected_attempts']} {p['rejections'] or ''}")
        print(line)
    return 0

