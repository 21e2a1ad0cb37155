"""`mmdirector train`: pre-training on demonstrations, then RL, with evaluation and checkpoints.

  mmdirector train env=empty agent=mmdirector seed=0 preset=cpu

Phases (paper, Method Implementation): pre-training optimises the world model, the goal
autoencoder and the policies on demonstrations only (imagining from demo states); RL then
alternates collecting one fixed-length episode in training-sample mode (epsilon-greedy) with
`train_ratio`-many replayed steps of updates on demos + online data, and evaluates greedily
every `eval_every` environment steps.

Resume: rerunning the same command continues from `checkpoint.pt` (model, optimisers,
normalisers, counters and random generators); online episodes, metrics.jsonl lines and the
run's own evaluations (eval.jsonl rows, traces) written after that checkpoint are discarded, so a
kill at any moment loses at most the steps since the last checkpoint and no step is logged twice. A
process training a run holds `<run>/.train.lock`; a second one on the same folder is refused. A
rerun with a larger `steps=` extends the run; one with a smaller `steps=` than the run has already
trained (an extended run rerun with its old budget) does nothing and says so (AlreadyTrained).
"""
from __future__ import annotations

import json
import os
import random
import re
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from mmdirector import config
from mmdirector.agent import Agent
from mmdirector.behavior.config import EVALUATION_OPTIONS, BehaviorConfig
from mmdirector.checkpoint import (CheckpointError, FolderBusyError, load_checkpoint, lock_folder, remove_partial_writes,
                                   save_checkpoint, set_torch_rng_state, torch_rng_state)
from mmdirector.config import ConfigError
from mmdirector.data.episodes import EpisodeError, list_episodes, load_dataset
from mmdirector.data.replay import Replay
from mmdirector.logger import CURVE_TAGS, Logger, filter_jsonl
from mmdirector.sim.env import MMDirectorEnv
from mmdirector.train.episodes import evaluation_episodes, run_episode, save_traces, selection_metrics
from mmdirector.train.options import (TrainOptions, as_trained, check_resumable, load_run_options, option_differences,
                                      resolve_behavior, run_format, run_wm_config, with_format1_behavior,
                                      write_option_files)
from mmdirector.train.configuration import get_variant
from mmdirector.worldmodel.presets import optional_fields

def resolve_device(name):
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(name)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"option 'device': {name!r} requested but CUDA is not available")
    return dev


def _check_resume(run, opts):
    path = os.path.join(run, "config.json")
    if not os.path.exists(path):
        return
    check_resumable(run)
    diff = option_differences(run, opts)
    if diff:
        raise ConfigError(f"{path}: the run folder holds a run with other options ({', '.join(diff)}); "
                          f"use another run= folder or the same options")


class AlreadyTrained(Exception):
    """A rerun with a smaller `steps=` than the run has already trained: nothing to do. The message
    says how far the run is and what its final evaluation was (train_command prints it, exit 0)."""


def _check_budget(run, opts):
    """AlreadyTrained where the run folder's config.json names a larger budget than opts.steps and
    its checkpoint is already at or past opts.steps (a finished or extended run, rerun with an
    older, smaller steps=): training would stop at once and evaluate the final step again under
    the smaller budget, rewriting config.json and the final row. A smaller budget that the run has
    not reached yet is trained on to; the same or a larger one resumes as always."""
    path, ckpt = os.path.join(run, "config.json"), os.path.join(run, "checkpoint.pt")
    if not (os.path.exists(path) and os.path.exists(ckpt)):
        return
    budget = load_run_options(run).steps
    if opts.steps >= budget:
        return
    counters = load_checkpoint(ckpt)["counters"]
    steps, updates = int(counters["env_steps"]), int(counters["updates"])
    if steps < opts.steps:
        return
    head = (f"{run} already has {steps} env steps and {updates} updates, trained for steps={budget} (config.json); "
            f"steps={opts.steps} leaves nothing to do, and the run folder is left as it is. ")
    try:
        with open(os.path.join(run, "final_eval.json")) as f:
            final = json.load(f)
    except FileNotFoundError:
        raise AlreadyTrained(head + f"It has no final evaluation yet: rerun with steps={budget} to finish it") from None
    except (OSError, ValueError) as e:
        raise AlreadyTrained(head + f"Its final_eval.json cannot be read ({e})") from None
    at = {k: final.pop(k, None) for k in ("env_steps", "updates")}
    final = {k: float("nan") if v is None else v for k, v in final.items()}  # NaN is written null
    raise AlreadyTrained(head + f"Its final evaluation (final_eval.json, at {at['env_steps']} env steps, "
                                f"{at['updates']} updates): " + _summary(final))


def _summary(metrics: dict) -> str:
    return ", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in metrics.items())


def check_dataset_shapes(episodes: list, folder: str, resolution: int, num_rays: int, option_name: str,
                         preset: str = ""):
    """A ConfigError naming the folder, the key and the shapes where an episode's observations do
    not fit the run: image (T, R, R, 3), depth (T, R, R, 1), rays (T, the scene's beam count).
    Images of another resolution (demos of another preset) say how to make the right ones."""
    want = {"image": (resolution, resolution, 3), "depth": (resolution, resolution, 1), "rays": (num_rays,)}
    for i, ep in enumerate(episodes):
        for key, shape in want.items():
            if key not in ep:
                continue
            got = tuple(ep[key].shape[1:])
            if key == "rays" and got == (0,) and num_rays == 0:
                continue
            if key == "image" and got != shape and len(got) == 3:
                raise ConfigError(f"option {option_name!r}: {folder} holds {got[0]}x{got[1]} images; preset {preset!r} "
                                  f"trains on {resolution}x{resolution}. Give {option_name}= a folder made with "
                                  f"`mmdirector demos resolution={resolution}`, or leave {option_name}= out (the "
                                  f"default folder, data/demos/<env>[_<R>px], is made at the preset's resolution)")
            if got != shape:
                raise ConfigError(f"option {option_name!r}: {folder}: episode {i} has {key} of shape {got}, this run "
                                  f"needs {shape} ({'resolution' if key != 'rays' else 'the scene: rays'} "
                                  f"{resolution if key != 'rays' else num_rays}); make the episodes for this scene "
                                  f"and resolution")


def ensure_demos(opts: TrainOptions, resolution: int) -> str:
    """The demonstration folder, generated with the expert when it is missing. `mmdirector demos`
    writes metadata.json after the last episode, so the default folder (no `demos=` given) with
    episodes but no metadata is a generation killed part way: it is made again, not trained on. A
    folder given as `demos=` is used as it is (a dataset of one's own need not have metadata)."""
    from mmdirector.demos.collect import DemoOptions, check_stop_band, collect, finished
    folder = opts.demo_dir
    try:
        found = list_episodes(folder)
    except Exception:
        found = []
    complete = finished(folder)
    if found and (complete or opts.demos):
        if not complete:
            print(f"train: note: {folder} has no metadata.json; its {len(found)} episodes are used as they are "
                  f"(if a generation there was interrupted, delete the folder to make it again)")
        note = check_stop_band(folder)
        if note:
            print(f"train: note: {note}")
        return folder
    if found:
        print(f"train: {folder} holds {len(found)} demonstrations but no metadata.json (a generation that was "
              f"interrupted); generating all {opts.demo_episodes} again")
    else:
        print(f"train: no demonstrations in {folder}; generating {opts.demo_episodes} with the expert")
    collect(DemoOptions(env=opts.env, episodes=opts.demo_episodes, out=folder, seed=opts.seed,
                        resolution=resolution, start_area=opts.start_area, overwrite=bool(found)))
    return folder


class Trainer:
    def __init__(self, opts: TrainOptions, evaluation: bool = False):
        """evaluation: only to evaluate an existing run (`mmdirector eval`): opts come from
        as_trained, and the run's option files are neither checked nor rewritten."""
        opts.validate()
        given = opts
        opts = with_format1_behavior(opts.run_dir, opts)  # evaluating a format-1 run (train refuses: _check_resume)
        self.opts = opts
        self.run = opts.run_dir
        self.beh_cfg = resolve_behavior(opts)
        self.variant = get_variant(opts.agent, opts.env)
        self.device = resolve_device(opts.device)
        self.wm_cfg = run_wm_config(self.run, opts, self.device)  # wm.amp=auto: chosen once per run
        self.shared_threads = None
        if opts.threads:
            torch.set_num_threads(opts.threads)
        else:  # not every core when other runs hold them, followed as they come and go (mmdirector/cores.py)
            from mmdirector.cores import SharedThreads
            self.shared_threads = SharedThreads(prefix="eval" if evaluation else "train")
        os.makedirs(self.run, exist_ok=True)
        if not evaluation:
            try:  # one trainer per run folder: a second would overwrite its checkpoint and episodes
                lock_folder(self.run, ".train.lock", "`mmdirector train`")  # held until the process ends
            except FolderBusyError as e:
                raise ConfigError(str(e)) from None
            _check_resume(self.run, given)
            _check_budget(self.run, given)
            for f in remove_partial_writes(os.path.join(self.run, "checkpoint.pt")):  # of a killed attempt
                print(f"train: removed {f}, a checkpoint write that was cut short (checkpoint.pt is the last whole one)")
            write_option_files(self.run, given, opts, self.wm_cfg)
        res = self.wm_cfg.resolution
        self.env = MMDirectorEnv(opts.env, resolution=res, mode="train", start_area=opts.start_area,
                                 max_steps=opts.episode_length or None)
        self.eval_env = MMDirectorEnv(opts.env, resolution=res, mode="eval", start_area=opts.start_area,
                                      max_steps=opts.eval_length or None)
        config.write_json(os.path.join(self.run, "episode_lengths.json"),  # the Table II ratio depends on them
                          {"train_episode_length": self.env.max_steps, "eval_time_limit": self.eval_env.max_steps})
        self.demo_dir = ensure_demos(opts, res)
        self.demos = load_dataset(self.demo_dir, demo=True)
        check_dataset_shapes(self.demos, self.demo_dir, res, self.env.num_rays, "demos", opts.preset)
        self.rng = np.random.default_rng(opts.seed)
        self._seed(opts.seed)  # before the networks are built: each seed starts from its own initial weights
        self.agent = Agent(self.wm_cfg, self.beh_cfg, self.env.num_rays, self.device)
        self.counters = {"updates": 0, "pretrain_updates": 0, "env_steps": 0, "episodes": 0, "next_eval": 0}
        self._acc = {}  # metric -> its values over the updates since the last metrics line
        ckpt = os.path.join(self.run, "checkpoint.pt")
        resumed = os.path.exists(ckpt)
        if resumed:
            self._load(ckpt)
        episodes_dir = os.path.join(self.run, "episodes")
        if not evaluation:  # `mmdirector eval` leaves the run it reads (maybe still training) as it is
            self._prune_episodes(episodes_dir, self.counters["episodes"])
            self._prune_evaluations()
        self.probes = self._load_probes(opts.probes)
        self.replay = Replay(episodes_dir, opts.capacity, self.wm_cfg.seq_len, opts.demo_share, fixed=self.probes)
        if self.variant["experience"]:
            self.replay.add_demos(self.demos)
        # a new run drops what an attempt killed before its first checkpoint logged; a resumed one
        # what the interrupted attempt logged after its checkpoint: lines of later environment
        # steps, at step 0 those of later pre-training updates and of a repeated pretrained
        # evaluation, and those of a final evaluation made again (as _prune_evaluations)
        self.logger = Logger(self.run, opts.tensorboard, resume_step=None if evaluation else
                             self.counters["env_steps"] if resumed else -1,
                             stale=lambda row: self._after_checkpoint(
                                 step=row["step"], updates=row.get("train/updates", 0),
                                 pretrained=row["step"] == 0 and any(k.startswith("eval/") for k in row),
                                 final=row.get("tag") == "final"),
                             board_resume=self._board_resume(resumed and not evaluation))
        self.last_save = time.time()
        if resumed and not evaluation:
            print(f"train: resumed {self.run} at {self.counters['env_steps']} env steps, "
                  f"{self.counters['updates']} updates")

    def _load_probes(self, folder):
        """The probe episodes of option 'probes' (no demo labels: never imitated), or []. Agents
        without demonstration experience (dg, no) take none, as they take no demo sequences."""
        if not folder:
            return []
        if not self.variant["experience"]:
            print(f"train: note: agent {self.opts.agent!r} uses no demonstration experience; option 'probes' ignored")
            return []
        try:
            probes = load_dataset(folder, demo=False)
        except EpisodeError as e:
            raise ConfigError(f"option 'probes': {e}") from None
        shape, want = probes[0]["image"].shape[1:], self.demos[0]["image"].shape[1:]
        if shape != want:
            raise ConfigError(f"option 'probes': {folder} holds {shape[0]}x{shape[1]} images, the demonstrations "
                              f"{want[0]}x{want[1]}; collect the probes with resolution={want[0]}")
        check_dataset_shapes(probes, folder, self.wm_cfg.resolution, self.env.num_rays, "probes", self.opts.preset)
        return probes

    # ------------------------------------------------------------------------ state
    def _seed(self, seed):
        random.seed(seed)
        torch.manual_seed(seed)

    def _prune_episodes(self, folder, keep):
        """Drop online episodes written after the checkpoint (they are collected again)."""
        if not os.path.isdir(folder):
            return
        for f in os.listdir(folder):
            if f.startswith("episode_") and f.endswith(".npz") and int(f[8:14]) >= keep:
                os.remove(os.path.join(folder, f))

    def _after_checkpoint(self, step=0, updates=0, pretrained=False, final=False) -> bool:
        """Whether what was logged at environment step `step` after `updates` updates (or, with
        `pretrained`, the pretrained evaluation) came after the checkpoint: an interrupted attempt's,
        made again on resume. The pretrained evaluation follows the checkpoint saved before it; with
        `final`, the final evaluation of a run whose checkpoint is at its budget is made again at
        that step (killed before final_eval.json, or run once more)."""
        c = self.counters
        return (step > c["env_steps"] or updates > c["updates"] or (pretrained and c["next_eval"] == 0)
                or (final and step == c["env_steps"] >= self.opts.steps))

    def _board_resume(self, resumed: bool) -> dict:
        """The resume step of each TensorBoard sub-run (Logger's board_resume; "." the main run),
        so that what a resume makes again (_after_checkpoint) is drawn once: the pre-training
        updates after the checkpoint, a final evaluation made again and, where the pretrained
        evaluation is made again, the whole main run (it then holds only that)."""
        c = self.counters
        if not resumed:
            return {"pretraining": -1, "final": -1}
        redo_final = self._after_checkpoint(step=c["env_steps"], final=True)
        return {"pretraining": c["pretrain_updates"], "final": c["env_steps"] - 1 if redo_final else c["env_steps"],
                **({".": -1} if self._after_checkpoint(pretrained=True) else {})}

    def _prune_evaluations(self):
        """Drop the training's own evaluations (eval.jsonl rows and traces) made after the
        checkpoint: they are made again, and a curve must not hold two values for one step.
        Evaluations of `mmdirector eval` (other tags) are kept."""
        def stale(tag, step):
            return tag in CURVE_TAGS and self._after_checkpoint(step=step, pretrained=tag == "pretrained",
                                                                final=tag == "final")
        filter_jsonl(os.path.join(self.run, "eval.jsonl"), lambda row: not stale(row.get("tag", "periodic"),
                                                                                 row.get("env_steps", 0)))
        traces = os.path.join(self.run, "eval_traces")
        for f in os.listdir(traces) if os.path.isdir(traces) else ():
            m = re.fullmatch(r"([A-Za-z0-9_]+)_(\d{8})\.npz", f)
            if m and stale(m[1], int(m[2])):
                os.remove(os.path.join(traces, f))

    def save(self):
        tree = {"agent": self.agent.checkpoint_state(), "counters": dict(self.counters),
                "numpy_rng": json.dumps(self.rng.bit_generator.state),
                "torch_rng": torch_rng_state(), "python_rng": json.dumps(random.getstate()),
                # the metrics of the updates since the last metrics line: the next line averages them
                "unlogged": {k: [float(x) for x in v] for k, v in self._acc.items()}}
        save_checkpoint(os.path.join(self.run, "checkpoint.pt"), tree)
        self.last_save = time.time()

    def _load(self, path):
        tree = load_checkpoint(path, map_location=self.device)
        self.agent.load_checkpoint_state(tree["agent"])
        self.counters.update({k: int(v) for k, v in tree["counters"].items()})
        self.rng.bit_generator.state = json.loads(tree["numpy_rng"])
        set_torch_rng_state(tree["torch_rng"])
        state = json.loads(tree["python_rng"])
        random.setstate((state[0], tuple(state[1]), state[2]))
        self._acc = {k: list(v) for k, v in tree.get("unlogged", {}).items()}  # none in older checkpoints

    def _maybe_save(self):
        if time.time() - self.last_save > 60 * self.opts.checkpoint_minutes:
            self.save()

    # ---------------------------------------------------------------------- updates
    def update(self, pretrain: bool):
        c = self.counters
        if self.shared_threads is not None:
            self.shared_threads.check()
        if c["updates"] % self.opts.stage_goal_every == 0 and self.beh_cfg.demos_as_goals:  # de, no: no stage goals
            self.agent.update_stage_goals(self.demos)
        if pretrain:
            batch = self._demo_batch()
        else:
            batch = self.replay.sample(self.wm_cfg.batch_size, self.rng)
        metrics = self.agent.train_step(batch)
        c["updates"] += 1
        if pretrain:
            c["pretrain_updates"] += 1
        for k, v in metrics.items():
            if isinstance(v, (int, float)) and np.isfinite(v):
                self._acc.setdefault(k, []).append(v)
        if c["updates"] % self.opts.log_every == 0:
            self.logger.log(c["env_steps"], {k: np.mean(v) for k, v in self._acc.items()} | {"updates": c["updates"]},
                            "train", board=("pretraining", c["pretrain_updates"]) if pretrain else None)
            self._acc = {}

    def _demo_batch(self):
        """A pre-training batch: demonstrations only, or with probes a share 1 - demo_share of
        probe sequences (before RL the online source holds just the probes)."""
        return self.replay.sample(self.wm_cfg.batch_size, self.rng, demo_share=None if self.probes else 1.0)

    # --------------------------------------------------------------------- evaluation
    def _threads_checked(self, seeds):
        """The seeds, with threads=0's share looked at again before each episode (`mmdirector eval`
        makes no updates, where training looks)."""
        for seed in seeds:
            if self.shared_threads is not None:
                self.shared_threads.check()
            yield seed

    def evaluate(self, episodes: int, tag: str):
        from mmdirector.train import figures
        c = self.counters
        seeds = 10_000_000 + np.arange(episodes) + (0 if tag == "final" else 1000 * c["episodes"])
        # a bar for the long evaluations (final, `mmdirector eval`), not the short periodic ones
        bar = tqdm(seeds, desc=f"eval {tag}", unit="ep", leave=False, disable=episodes < 20)
        # each episode's draws follow its seed; the training's own random stream is left as it was
        results = evaluation_episodes(self.eval_env, self.agent, self._threads_checked(bar), keep_first_frames=True)
        metrics = selection_metrics(results, self.eval_env)
        os.makedirs(os.path.join(self.run, "eval_traces"), exist_ok=True)
        save_traces(os.path.join(self.run, "eval_traces", f"{tag}_{c['env_steps']:08d}.npz"), results)
        row = {"env_steps": c["env_steps"], "updates": c["updates"], "tag": tag, "episodes": episodes, **metrics,
               **self.beh_cfg.evaluation_options()}
        with open(os.path.join(self.run, "eval.jsonl"), "a") as f:
            f.write(config.dumps(row, default=float) + "\n")  # NaN (no arm selection) as null
        # the final evaluation is drawn in TensorBoard's sub-run RUN/final: at the last step the
        # main run already holds the periodic evaluation under the same names
        self.logger.log(c["env_steps"], {k: v for k, v in metrics.items() if isinstance(v, (int, float))}, "eval",
                        tag=tag, board=("final", c["env_steps"]) if tag == "final" else None)
        self.logger.flush()
        if self.opts.figures:
            figures.write_all(self, results)
        return metrics

    # ---------------------------------------------------------------------------- run
    def train(self):
        o, c = self.opts, self.counters
        if self.variant["experience"] and c["pretrain_updates"] < o.pretrain_updates:
            bar = tqdm(total=o.pretrain_updates, initial=c["pretrain_updates"], desc="pre-training", unit="upd")
            while c["pretrain_updates"] < o.pretrain_updates:
                self.update(pretrain=True)
                bar.update(1)
                self._maybe_save()
            bar.close()
            self.save()
        if c["env_steps"] == 0 and c["next_eval"] == 0:
            m = self.evaluate(o.eval_episodes, "pretrained")
            print(f"train: after pre-training: success {m['success_rate']:.2f}")
            c["next_eval"] = o.eval_every
            self.save()
        per_update = self.wm_cfg.batch_size * self.wm_cfg.seq_len
        rl_updates_done = c["updates"] - c["pretrain_updates"]
        bar = tqdm(total=o.steps, initial=c["env_steps"], desc="RL", unit="step")
        last_success = float("nan")
        t0, s0 = time.time(), c["env_steps"]
        while c["env_steps"] < o.steps:
            ep = run_episode(self.env, self.agent, seed=o.seed * 1_000_003 + c["episodes"], greedy=False)
            for step in ep["steps"]:
                self.replay.add_step(step)
            c["env_steps"] += ep["length"]
            c["episodes"] += 1
            bar.update(ep["length"])
            self.logger.log(c["env_steps"], {"return": float(sum(s["reward"] for s in ep["steps"])),
                                             "success": float(ep["success"]), "length": ep["length"]}, "collect")
            due = int(c["env_steps"] * o.train_ratio / per_update)
            while rl_updates_done < due:
                self.update(pretrain=False)
                rl_updates_done += 1
            if c["env_steps"] >= c["next_eval"]:
                last_success = self.evaluate(o.eval_episodes, "periodic")["success_rate"]
                c["next_eval"] += o.eval_every
            sps = (c["env_steps"] - s0) / max(time.time() - t0, 1e-6)
            bar.set_postfix(sps=f"{sps:.1f}", success=f"{last_success:.2f}", upd=c["updates"])
            self._maybe_save()
        bar.close()
        self.save()
        final = self.evaluate(o.final_eval_episodes, "final")
        config.write_json(os.path.join(self.run, "final_eval.json"),  # marks the run finished (sweeps)
                          {"env_steps": c["env_steps"], "updates": c["updates"], **final})
        print(f"train: done; final evaluation over {o.final_eval_episodes} episodes: " + _summary(final))
        self.logger.close()
        return final


def train_command(opts: TrainOptions) -> int:
    import dataclasses
    from mmdirector.sim.scenes import is_scene_file
    if is_scene_file(opts.env):  # recorded absolute: eval, report and resume from any working folder
        opts = dataclasses.replace(opts, env=os.path.abspath(opts.env))
    try:
        Trainer(opts).train()
    except (CheckpointError, EpisodeError) as e:  # a damaged checkpoint or episode file, named
        raise ConfigError(str(e)) from None
    except AlreadyTrained as e:  # a smaller steps= than the run has: a no-op
        print(f"train: {e}")
    return 0


# `mmdirector eval beh.<option>=...`: the behaviour options by which an evaluation policy may differ
# from the run's (EVALUATION_OPTIONS), each None = the run's own value
EvalBehavior = optional_fields(BehaviorConfig, "EvalBehavior", only=EVALUATION_OPTIONS, note="default: the run's own value")
EvalBehavior.__module__ = __name__


@dataclass(frozen=True)
class EvalOptions:
    run: str = field(default="", metadata={"help": "run folder of `mmdirector train` (required)"})
    episodes: int = field(default=50, metadata={"help": "evaluation episodes (greedy, end at success or collision)"})
    figures: bool = field(default=True, metadata={"help": "regenerate the figures"})
    threads: int = field(default=0, metadata={"help": "torch CPU threads (0 = the run's own setting)"})
    beh: EvalBehavior = field(default_factory=lambda: EvalBehavior(), metadata={
        "help": "the evaluation policy's options, unset = the run's own: beh.select_rollouts, beh.select_greedy, "
                "beh.arm_latch, beh.eval_sample (docs/behavior.md)"})
    tag: str = field(default="eval", metadata={"help": "name of this evaluation: eval_traces/<tag>_<steps>.npz, its "
                                                       "eval.jsonl rows and <tag>_latest.json (reports read tag eval)"})


def trainer_on_copy(src: str) -> Trainer:
    """A Trainer resumed from a temporary copy of the run folder src without its online episodes,
    event files, traces and figures, for diagnostics (scripts/) that must leave src untouched;
    the copy is removed when the Trainer is garbage-collected or the process exits."""
    import dataclasses
    import shutil
    import tempfile
    import weakref
    tmp = tempfile.mkdtemp()
    dst = os.path.join(tmp, "run")
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("episodes", "events*", "eval_traces", "*.png", "*.gif"))
    opts = load_run_options(dst)
    opts = dataclasses.replace(opts, run=dst, figures=False, tensorboard=False)
    trainer = Trainer(as_trained(dst, opts), evaluation=True)
    weakref.finalize(trainer, shutil.rmtree, tmp, True)
    return trainer


def eval_command(opts: EvalOptions) -> int:
    """Evaluate the latest checkpoint of a run; writes eval.jsonl (tag eval), eval_traces/, figures,
    and prints the metrics."""
    if not opts.run:
        raise ConfigError("option 'run' is required, e.g. mmdirector eval run=runs/empty_mmdirector_cpu_assisted_s0")
    path = os.path.join(opts.run, "config.json")
    if not os.path.exists(path):
        raise ConfigError(f"{path}: no such file; is {opts.run!r} a run folder of `mmdirector train`?")
    run_format(opts.run)  # a newer format: refused before anything else
    if not os.path.exists(os.path.join(opts.run, "checkpoint.pt")):
        raise ConfigError(f"{opts.run}: no checkpoint.pt yet")
    if opts.episodes < 1:
        raise ConfigError(f"option 'episodes' must be >= 1, got {opts.episodes}")
    config.check_seed_threads(opts)
    if not re.fullmatch(r"[A-Za-z0-9_]+", opts.tag) or opts.tag in CURVE_TAGS:
        raise ConfigError(f"option 'tag' must be letters, digits and _ and not final, pretrained or periodic "
                          f"(the training run's own evaluations), got {opts.tag!r}")
    train_opts = load_run_options(opts.run)
    import dataclasses
    train_opts = dataclasses.replace(train_opts, run=opts.run, figures=opts.figures,
                                     threads=opts.threads or train_opts.threads)
    try:
        trainer = Trainer(as_trained(opts.run, train_opts), evaluation=True)
    except (CheckpointError, EpisodeError) as e:  # a damaged checkpoint or episode file, named
        raise ConfigError(str(e)) from None
    # evaluation only: the trained networks, another selection rule or other levels sampling
    changes = {k: v for k, v in dataclasses.asdict(opts.beh).items() if v is not None}
    if changes:
        cfg = dataclasses.replace(trainer.beh_cfg, **changes)
        cfg.validate()
        trainer.agent.beh_cfg = trainer.agent.beh.cfg = trainer.beh_cfg = cfg
    metrics = trainer.evaluate(opts.episodes, opts.tag)
    config.write_json(os.path.join(opts.run, f"{opts.tag}_latest.json"), {
        "env_steps": trainer.counters["env_steps"], "updates": trainer.counters["updates"], "episodes": opts.episodes,
        **metrics, **trainer.beh_cfg.evaluation_options()})
    print(config.dumps(metrics, indent=2, default=float))
    return 0
