"""Options of `mmdirector train` and the behaviour presets that go with the world-model presets."""
from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field

from mmdirector.behavior.config import BehaviorConfig
from mmdirector import config
from mmdirector.config import ConfigError, option
from mmdirector.runfolder import FORMAT1_BEHAVIOR, run_format, saved_amp, write_run_format
from mmdirector.sim.scenes import is_scene_file, scene_name, scene_option
from mmdirector.train.configuration import (DEFAULT_RECIPE, check_recipe, infer_recipe,
                                           resolve_behavior)
from mmdirector.worldmodel.presets import PRESETS, WorldModelOverrides, optional_fields, resolve

BehaviorOverrides = optional_fields(BehaviorConfig, "BehaviorOverrides",
                                    note="default: as the preset, recipe, agent and environment set it (train/configuration.py)")
BehaviorOverrides.__module__ = __name__



@dataclass(frozen=True)
class TrainOptions:
    env: str = option("empty", "environment: empty, obstacle_base, obstacle_arm, room, or the path of a scene file (*.json, docs/scenes.md)")
    agent: str = option("mmdirector", "agent configuration: mmdirector, director, dreamerv2, de, dg, no, flat, "
                                     "explore, modified, director_relaxed, dreamerv2_relaxed")
    seed: int = option(0, "seed of the model, the replay sampling and the episodes")
    preset: str = option("cpu", f"size preset (sizes and the optimiser settings that go with them): {', '.join(PRESETS)}")
    recipe: str = option(DEFAULT_RECIPE, "the loss terms: paper (the paper's wherever it specifies them) or assisted "
                                         "(ours: imitation of the demos' subgoals and of all their actions, actor lr 3e-4; "
                                         "what learns in a 2-core budget); see docs/behavior.md")
    run: str = option("", "run folder; default runs/<env>_<agent>_<preset>_<recipe>_s<seed>; rerunning resumes")
    demos: str = option("", "demonstration folder; default data/demos/<env> at 64 px, data/demos/<env>_<R>px at "
                            "another preset resolution R (generated when missing)")
    demo_episodes: int = option(100, "episodes to generate when the demo folder is missing")
    start_area: str = option("far", "start area of training and evaluation episodes: near, mid, far")
    steps: int = option(30000, "environment steps of the RL phase")
    pretrain_updates: int = option(300, "updates on the demonstrations alone before RL (paper: pre-training)")
    train_ratio: float = option(32.0, "replayed steps per environment step in RL (updates = steps * ratio / (B * T))")
    demo_share: float = option(0.5, "share of each RL batch drawn from the demonstrations")
    probes: str = option("", "(ours) folder of probe episodes (`mmdirector demos probes=N`: near misses and contacts, "
                             "never a success), added to the online replay as experience and to pre-training batches "
                             "(share 1 - demo_share); sharpens the reward predictor at the edge of the arm's reach; "
                             "empty = none (the paper)")
    capacity: int = option(1000000, "online replay capacity in steps")
    episode_length: int = option(0, "fixed length of training episodes; 0 = the scene's train_length")
    eval_length: int = option(0, "time limit of evaluation episodes; 0 = the scene's eval_length")
    eval_every: int = option(5000, "environment steps between evaluations")
    eval_episodes: int = option(10, "episodes per periodic evaluation")
    final_eval_episodes: int = option(50, "episodes of the final evaluation")
    stage_goal_every: int = option(250, "updates between recomputations of stg1 / stg2")
    log_every: int = option(25, "updates between metric lines")
    checkpoint_minutes: float = option(5.0, "minutes between checkpoints (always also at phase ends)")
    device: str = option("auto", "cpu, cuda, cuda:N or auto")
    threads: int = option(0, "torch CPU threads (0 = the cores, shared with the other mmdirector runs already going: mmdirector/cores.py)")
    tensorboard: bool = option(True, "write TensorBoard scalars beside metrics.jsonl")
    figures: bool = option(True, "write the figures at each evaluation")
    wm: WorldModelOverrides = field(default_factory=WorldModelOverrides, metadata={"help": "world-model overrides"})
    beh: BehaviorOverrides = field(default_factory=BehaviorOverrides, metadata={"help": "behaviour overrides"})

    def validate(self):
        from mmdirector.train.configuration import get_variant
        scene_option(self.env)
        get_variant(self.agent)
        check_recipe(self.recipe)
        if self.preset not in PRESETS:
            raise ConfigError(f"option 'preset': unknown {self.preset!r}; valid: {', '.join(PRESETS)}")
        for name in ("steps", "pretrain_updates", "episode_length", "eval_length", "demo_episodes"):
            if getattr(self, name) < 0:
                raise ConfigError(f"option {name!r} must be >= 0, got {getattr(self, name)}")
        for name in ("eval_every", "eval_episodes", "final_eval_episodes", "stage_goal_every", "log_every", "capacity"):
            if getattr(self, name) < 1:
                raise ConfigError(f"option {name!r} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.demo_share <= 1.0:
            raise ConfigError(f"option 'demo_share' must be in [0, 1], got {self.demo_share}")
        if self.train_ratio <= 0:
            raise ConfigError(f"option 'train_ratio' must be positive, got {self.train_ratio}")
        # before any folder is written: a negative seed or thread count, or an unknown device, crashed
        # the trainer after it had made the run folder
        config.check_seed_threads(self)
        config.check_device(self.device)
        if not self.checkpoint_minutes >= 0:  # NaN too
            raise ConfigError(f"option 'checkpoint_minutes' must be >= 0 (0 = after every episode), "
                              f"got {self.checkpoint_minutes}")

    @property
    def run_dir(self) -> str:
        return self.run or f"runs/{scene_name(self.env)}_{self.agent}_{self.preset}_{self.recipe}_s{self.seed}"

    @property
    def demo_dir(self) -> str:
        """demos, or the default folder of the scene at the world model's resolution (64 px: the
        plain name, so that each preset's demos have their own folder)."""
        if self.demos:
            return self.demos
        res = resolve(self.preset, self.wm).resolution
        return f"data/demos/{scene_name(self.env)}" + ("" if res == 64 else f"_{res}px")


# Options that only change how a run executes or how far it goes: they may differ on resume.
EXECUTION_KEYS = {"run", "steps", "eval_every", "eval_episodes", "final_eval_episodes", "log_every", "checkpoint_minutes",
                  "device", "threads", "tensorboard", "figures"}


def check_resumable(folder: str):
    """A ConfigError in one line where train cannot go on in the existing run folder: a folder of
    format 1 (no run.json; made before the format was versioned). eval, report and analyze read it."""
    if run_format(folder) >= 2 or not os.path.exists(os.path.join(folder, "config.json")):
        return
    saved = _behavior_json(folder)
    missing = [k for k in FORMAT1_BEHAVIOR if saved is not None and k not in saved]
    raise ConfigError(f"{folder}: a run folder of format 1 (no run.json; made before the run-folder format was "
                      f"versioned{', its behavior.json predates ' + ', '.join(missing) if missing else ''}): "
                      f"eval, report and analyze read it, train does not go on with it; start a new run= folder")


def load_run_options(folder: str) -> TrainOptions:
    """The TrainOptions of a run folder's config.json. A folder made before `recipe=` existed gets
    the recipe its behavior.json shows (train/configuration.py infer_recipe), not today's default.
    A folder of a newer run-folder format is a ConfigError (run_format)."""
    run_format(folder)
    path = os.path.join(folder, "config.json")
    opts = config.load_json(TrainOptions, path)
    with open(path) as f:
        given = json.load(f)
    if "recipe" not in given:
        opts = dataclasses.replace(opts, recipe=infer_recipe(_behavior_json(folder)))
    return opts


def _behavior_json(folder: str):
    try:
        with open(os.path.join(folder, "behavior.json")) as f:
            return json.load(f)
    except OSError:
        return None


def _format1_missing(folder: str) -> dict:
    """FORMAT1_BEHAVIOR's values for the keys that the folder's behavior.json lacks; {} for a new
    folder or one of a later format (whose behavior.json has every key)."""
    saved = _behavior_json(folder) if run_format(folder) == 1 else None
    return {} if saved is None else {k: v for k, v in FORMAT1_BEHAVIOR.items() if k not in saved}


def _fill(opts: TrainOptions, missing: dict) -> TrainOptions:
    fill = {k: v for k, v in missing.items() if getattr(opts.beh, k) is None}
    return dataclasses.replace(opts, beh=dataclasses.replace(opts.beh, **fill)) if fill else opts


def with_format1_behavior(folder: str, opts: TrainOptions) -> TrainOptions:
    """opts with FORMAT1_BEHAVIOR's value for each key that the folder's behavior.json lacks and
    opts.beh does not set (see FORMAT1_BEHAVIOR); opts itself for a new folder or one of a later
    format (whose behavior.json has every key)."""
    return _fill(opts, _format1_missing(folder))


def run_wm_config(folder: str, opts: TrainOptions, device):
    """The run's WorldModelConfig with wm.amp a concrete "true" / "false": as given; auto resolved
    for `device` where the folder is new, else the choice stored when the run was created (a run
    keeps its precision wherever it resumes, with a warning where this machine would choose other)."""
    from mmdirector.worldmodel.model import amp_on
    cfg = resolve(opts.preset, opts.wm)
    if str(cfg.amp).lower() != "auto":
        return dataclasses.replace(cfg, amp=str(cfg.amp).lower())
    here = "true" if amp_on("auto", device) else "false"
    saved = saved_amp(folder)
    if saved is not None and saved != here:
        print(f"train: warning: wm.amp=auto chose {saved} when {folder} was created; on this machine "
              f"({device}) it would choose {here}; the run keeps {saved}")
    return dataclasses.replace(cfg, amp=saved or here)


def write_option_files(folder: str, given: TrainOptions, opts: TrainOptions, wm_cfg=None):
    """config.json (the options as given), worldmodel.json (wm_cfg, or as opts resolves it),
    behavior.json (as opts resolves it) and run.json (the format), each atomically; run.json first,
    so that a kill in between never leaves a config.json without it (a format-1 folder, not resumable)."""
    write_run_format(folder)
    config.save_json(given, os.path.join(folder, "config.json"))
    if is_scene_file(given.env):  # the scene file as trained, for reports made where the file is not
        import shutil
        shutil.copyfile(given.env, os.path.join(folder, "scene.json.tmp"))
        os.replace(os.path.join(folder, "scene.json.tmp"), os.path.join(folder, "scene.json"))
    config.save_json(wm_cfg or resolve(opts.preset, opts.wm), os.path.join(folder, "worldmodel.json"))
    config.save_json(resolve_behavior(opts), os.path.join(folder, "behavior.json"))


def _resolved_files(folder: str, opts: TrainOptions):
    """(prefix, file name, the folder's resolved options, the same options as opts resolves them
    now) for the folder's worldmodel.json ("wm") and behavior.json ("beh"), where present."""
    for name, prefix, resolved in (("worldmodel.json", "wm", lambda: resolve(opts.preset, opts.wm)),
                                   ("behavior.json", "beh", lambda: resolve_behavior(opts))):
        path = os.path.join(folder, name)
        if os.path.exists(path):
            with open(path) as f:
                saved = json.load(f)
            now = config.to_dict(resolved())
            if prefix == "wm" and "amp" in now:  # a stored choice is what "auto" resolves to for this run
                saved["amp"] = str(saved.get("amp", False)).lower()
                if now["amp"] == "auto":
                    now["amp"] = saved["amp"]
            yield prefix, name, saved, now


def as_trained(folder: str, opts: TrainOptions) -> TrainOptions:
    """opts with wm.* and beh.* set to the folder's resolved values (worldmodel.json,
    behavior.json) wherever opts resolves them differently now: what `mmdirector eval` evaluates
    is the model the run trained, whatever the presets say today."""
    opts = with_format1_behavior(folder, opts)
    fix = {f"{prefix}.{k}": v for prefix, _, saved, now in _resolved_files(folder, opts)
           for k, v in saved.items() if k in now and v != now[k]}
    return config.override(opts, fix) if fix else opts


def option_differences(folder: str, opts: TrainOptions, ignore=EXECUTION_KEYS, presence=frozenset()) -> list:
    """'key=<in the folder> here, <in opts> now' for every option of the run folder that differs
    from opts, except the top-level keys in ignore, and for the keys in presence (locations, such
    as a probe folder) only whether they are set: the options as given (config.json) and, so that
    a preset or variant default changed since the run started is not taken over silently, the
    resolved world-model and behaviour options (worldmodel.json, behavior.json) where present; a
    wm.* or beh.* option is then compared by what it resolved to, not as given (wm.amp=true given
    and wm.amp=auto resolving to true are the same run).
    Keys a folder predates count with their FORMAT1_BEHAVIOR values (with_format1_behavior)."""
    missing = _format1_missing(folder)  # behavior.json read once for both sides
    old, opts = _fill(load_run_options(folder), missing), _fill(opts, missing)
    old, new = config.flat_dict(config.to_dict(old)), config.flat_dict(config.to_dict(opts))
    def differs(k):
        return bool(old[k]) != bool(new.get(k)) if k in presence else old[k] != new.get(k)

    files = list(_resolved_files(folder, opts))
    covered = {f"{prefix}.{k}" for prefix, _, saved, _ in files for k in saved}  # compared as resolved, below
    given = [k for k in sorted(old) if k.split(".")[0] not in ignore and k not in covered and differs(k)]
    diff = [f"{k}={old[k]!r} here, {new.get(k)!r} now" for k in given]
    for prefix, name, saved, now in files:
        if prefix not in ignore:
            diff += [f"{prefix}.{k}={saved[k]!r} here, {now[k]!r} now (resolved, {name})" for k in sorted(saved)
                     if k in now and saved[k] != now[k]]
    return diff
