"""`mmdirector pretrain`: train the world model on demonstrations alone, then report how well it
predicts.

  mmdirector pretrain env=empty preset=cpu demos=data/demos/empty run=runs/pretrain_empty steps=3000 seed=0

The run folder receives config.json (these options), worldmodel.json (the resolved preset),
split.json (held-out demo and probe files), metrics.jsonl and TensorBoard scalars (losses, KL,
gradient norms, l_rew, evaluation), openloop.png (truth / prediction / error rows),
eval.json (reward and collision detection quality, near-miss calibration, stage goals) and
checkpoint.pt (atomic; rerunning the same command resumes from it).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from mmdirector import config
from mmdirector.checkpoint import (FolderBusyError, load_checkpoint, lock_folder, save_checkpoint, set_torch_rng_state,
                                   torch_rng_state)
from mmdirector.config import ConfigError, option
from mmdirector.data.episodes import EpisodeError, list_episodes, load_episode
from mmdirector.data.replay import Replay, to_torch
from mmdirector.logger import Logger
from mmdirector.worldmodel import evaluate
from mmdirector.worldmodel.model import WorldModel
from mmdirector.worldmodel.presets import PRESETS, WorldModelOverrides, resolve



@dataclass(frozen=True)
class PretrainOptions:
    env: str = option("empty", "scene name or scene file (for the goal position in the near-miss report)")
    preset: str = option("cpu", f"world-model size preset: {', '.join(PRESETS)}")
    demos: str = option("data/demos/empty", "demonstration dataset folder")
    probes: str = option("auto", "probe episode folder; auto = <demos>/probes if present; none = no probes")
    run: str = option("runs/pretrain_empty", "run folder (rerunning with the same folder resumes)")
    steps: int = option(3000, "total world-model updates")
    seed: int = option(0, "seed of the split, the replay sampling and the model")
    holdout: float = option(0.1, "share of the demo episodes held out for evaluation")
    train_probes: float = option(0.0, "share of the probe episodes moved into training (e.g. contact probes)")
    probe_share: float = option(-1.0, "share of each batch drawn from the training probes (as the online "
                                "share of an RL replay); -1 = probes pooled with the demos, drawn by steps")
    end_share: float = option(0.0, "share of replay sequences placed to end at an episode's last step")
    eval_every: int = option(1000, "updates between evaluations (and one at the end)")
    log_every: int = option(25, "updates between metric lines (means over the interval)")
    save_every: int = option(250, "updates between checkpoints (and one at the end)")
    device: str = option("auto", "cpu, cuda, cuda:N or auto")
    threads: int = option(0, "torch CPU threads (0 = torch's default)")
    tensorboard: bool = option(True, "write TensorBoard scalars beside metrics.jsonl")
    wm: WorldModelOverrides = field(default_factory=WorldModelOverrides,
                                    metadata={"help": "world-model overrides, e.g. wm.deter=256"})

    def validate(self):
        from mmdirector.sim.scenes import scene_option
        scene_option(self.env)
        if self.preset not in PRESETS:
            raise ConfigError(f"option 'preset': unknown {self.preset!r}; valid: {', '.join(PRESETS)}")
        if not 0.0 <= self.holdout < 1.0:
            raise ConfigError(f"option 'holdout' must be in [0, 1), got {self.holdout}")
        for name in ("train_probes", "end_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"option {name!r} must be in [0, 1], got {getattr(self, name)}")
        if not (self.probe_share == -1.0 or 0.0 <= self.probe_share <= 1.0):
            raise ConfigError(f"option 'probe_share' must be -1 (pooled) or in [0, 1], got {self.probe_share}")
        for name in ("steps", "eval_every", "log_every", "save_every"):
            if getattr(self, name) < 1:
                raise ConfigError(f"option {name!r} must be >= 1, got {getattr(self, name)}")
        config.check_seed_threads(self)
        config.check_device(self.device)


def pretrain_command(opts: PretrainOptions) -> int:
    opts.validate()
    cfg = resolve(opts.preset, opts.wm)
    device = _device(opts.device)
    if opts.threads:
        torch.set_num_threads(opts.threads)
    try:  # one pre-training per run folder
        lock_folder(opts.run, ".pretrain.lock", "`mmdirector pretrain`")  # held until the process ends
    except FolderBusyError as e:
        raise ConfigError(str(e)) from None
    _check_resume_config(opts.run, cfg)
    config.save_json(opts, os.path.join(opts.run, "config.json"))
    config.save_json(cfg, os.path.join(opts.run, "worldmodel.json"))
    split = _split(opts)
    data = load_split(split)
    num_rays = data["train_demos"][0]["rays"].shape[-1]
    print(f"pretrain: {len(data['train_demos'])} train demos, {len(data['test_demos'])} held out, "
          f"{len(data['train_probes'])} + {len(data['test_probes'])} probes (train + test); "
          f"preset {opts.preset}, device {device}")

    torch.manual_seed(opts.seed)
    rng = np.random.default_rng(opts.seed)
    wm = WorldModel(cfg, num_rays=num_rays, device=device)
    replay = training_replay(data, cfg.seq_len, opts.probe_share, opts.end_share)

    ckpt_path = os.path.join(opts.run, "checkpoint.pt")
    step = 0
    if os.path.exists(ckpt_path):
        tree = load_checkpoint(ckpt_path, map_location=device)
        wm.load_checkpoint_state(tree["worldmodel"])
        step = int(tree["step"])
        rng.bit_generator.state = tree["numpy_rng"]
        set_torch_rng_state(tree["torch_rng"])
        print(f"pretrain: resuming {ckpt_path} at update {step}")
    # a resumed run drops what the interrupted attempt logged after its checkpoint; a new one all
    # that an attempt killed before its first checkpoint logged (-1)
    logger = Logger(opts.run, opts.tensorboard, resume_step=step if step else -1)

    def save():
        save_checkpoint(ckpt_path, {"worldmodel": wm.checkpoint_state(), "step": step,
                                    "numpy_rng": rng.bit_generator.state, "torch_rng": torch_rng_state(),
                                    "worldmodel_config": config.to_dict(cfg)})

    from tqdm import tqdm
    sums, count, t0 = {}, 0, time.perf_counter()
    try:
        with tqdm(total=opts.steps, initial=step, desc="pretrain", unit="upd", dynamic_ncols=True) as bar:
            while step < opts.steps:
                batch = to_torch(replay.sample(cfg.batch_size, rng), device)
                metrics, _ = wm.train_step(batch)
                step += 1
                count += 1
                for k, v in metrics.items():
                    sums[k] = sums.get(k, 0.0) + v
                bar.update(1)
                if step % opts.log_every == 0 or step == opts.steps:
                    means = {k: v / count for k, v in sums.items()}
                    means["update_seconds"] = (time.perf_counter() - t0) / count
                    logger.log(step, means, prefix="train")
                    bar.set_postfix(loss=f"{means['loss']:.1f}", rew=f"{means['reward_loss']:.4f}")
                    sums, count, t0 = {}, 0, time.perf_counter()
                if step % opts.eval_every == 0 and step < opts.steps:  # before the save at this
                    run_evaluation(wm, data, opts, step, logger)  # step: a kill in it redoes it
                    t0 = time.perf_counter()
                if step % opts.save_every == 0 or step == opts.steps:
                    save()
    except KeyboardInterrupt:
        save()
        print(f"\npretrain: interrupted; saved update {step} to {ckpt_path} (rerun to resume)")
        logger.close()
        return 130
    report = run_evaluation(wm, data, opts, step, logger)
    logger.close()
    r = report["reward"]
    print(f"pretrain: done at update {step}. reward@0.7 posterior P={r['posterior']['precision']:.3f} "
          f"R={r['posterior']['recall']:.3f}; open-loop P={r['openloop']['precision']:.3f} "
          f"R={r['openloop']['recall']:.3f}; l_rew={report['l_rew']:.5f}; see {opts.run}/eval.json")
    return 0


def run_evaluation(wm: WorldModel, data: dict, opts: PretrainOptions, step: int, logger: Logger) -> dict:
    """Prediction quality on held-out demos + test probes; writes eval.json and openloop.png."""
    import imageio.v3 as iio

    from mmdirector.sim.scenes import get_scene
    test = data["test_demos"] + data["test_probes"]
    preds = evaluate.predictions(wm, test)
    n_demo = len(data["test_demos"])
    stg1, stg2 = wm.stage_goals(data["train_demos"])
    report = {
        "step": step,
        "reward": evaluate.detection_report(wm, test, preds, "reward", evaluate.REWARD_THRESHOLD),
        "reward_demos_only": evaluate.detection_report(wm, test[:n_demo], preds[:n_demo], "reward",
                                                       evaluate.REWARD_THRESHOLD),
        "collision": evaluate.detection_report(wm, test, preds, "collision", evaluate.COLLISION_THRESHOLD),
        "collision_probes_only": evaluate.detection_report(wm, test[n_demo:], preds[n_demo:], "collision",
                                                           evaluate.COLLISION_THRESHOLD),
        "near_miss": evaluate.near_miss_report(test[n_demo:], preds[n_demo:], get_scene(opts.env).goal),
        "contacts": evaluate.contact_report(test[n_demo:], preds[n_demo:]),
        "l_rew": wm.reward_loss_on_demos(data["train_demos"]),
        "l_rew_heldout": float(np.mean(np.concatenate(
            [(p["reward"] - ep["reward"]) ** 2 for ep, p in zip(test[:n_demo], preds[:n_demo])]))),
        "stage_goals": {"stg1_norm": float(stg1.norm()), "stg2_norm": float(stg2.norm()),
                        "distance": float((stg1 - stg2).norm())},
        "counts": {k: len(v) for k, v in data.items()},
    }
    config.write_json(os.path.join(opts.run, "eval.json"), report, default=float)
    scalars = {"l_rew": report["l_rew"], "l_rew_heldout": report["l_rew_heldout"]}
    for key in ("reward", "collision"):
        for mode in ("posterior", "openloop"):
            for m in ("precision", "recall"):
                scalars[f"{key}_{mode}_{m}"] = report[key][mode][m]
    logger.log(step, scalars, prefix="eval")
    figure = evaluate.openloop_figure(wm, test[:min(3, n_demo)], preds[:min(3, n_demo)])
    iio.imwrite(os.path.join(opts.run, "openloop.png"), figure)
    logger.image(step, "openloop", figure)
    logger.flush()
    return report


# ------------------------------------------------------------------------------ helpers
def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"option 'device': {name!r} requested but CUDA is not available")
    return torch.device(name)


def _check_resume_config(run: str, cfg):
    path = os.path.join(run, "worldmodel.json")
    if not os.path.exists(path):
        return
    old = config.to_dict(config.load_json(type(cfg), path))
    new = config.to_dict(cfg)
    diff = [f"{k}: {old[k]!r} -> {new[k]!r}" for k in new if old.get(k) != new[k]]
    if diff:
        raise ConfigError(f"{run} was started with a different world model ({'; '.join(diff)}); "
                          f"use a new run folder or the same options")


def _probe_folder(opts) -> str | None:
    if opts.probes.lower() in ("none", ""):
        return None
    if opts.probes != "auto":
        return opts.probes
    for cand in (os.path.join(opts.demos, "probes"), opts.demos.rstrip("/") + "_probes"):
        if os.path.isdir(cand):
            return cand
    return None


def training_replay(data: dict, seq_len: int, probe_share: float, end_share: float) -> Replay:
    """The pre-training replay over a split's training episodes. probe_share -1: the probes join
    the demos in one pool, sampled by steps (so a probe set much larger than the demos crowds
    their successes out of the batches); otherwise the probes are the replay's second source and
    make up probe_share of every batch, as online episodes do in RL (Replay.demo_share)."""
    demos, probes = data["train_demos"], data["train_probes"]
    pooled = probe_share < 0
    replay = Replay(None, capacity=max(1, sum(len(ep["reward"]) for ep in probes)), seq_len=seq_len,
                    demo_share=1.0 if pooled else 1.0 - probe_share, end_share=end_share,
                    fixed=() if pooled else probes)
    replay.add_demos(demos + probes if pooled else demos)
    return replay


def load_split(split: dict) -> dict:
    """The episodes of a split (split.json's lists of files): demos with their demo labels."""
    return {k: [load_episode(f, demo=k.endswith("demos")) for f in files] for k, files in split.items()}


def _split_path(run: str) -> str:
    return os.path.join(run, "split.json")


def _read_split(run: str) -> dict | None:
    """A pre-training run's split.json (lists of episode files), or None when it has none."""
    path = _split_path(run)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def held_out(run: str) -> dict:
    """The held-out episodes of a pre-training run: {"test_demos": [...], "test_probes": [...]},
    read from its split.json (ConfigError naming the file when there is none)."""
    split = _read_split(run)
    if split is None:
        raise ConfigError(f"{_split_path(run)}: no such file; is {run!r} a run folder of "
                          "`mmdirector pretrain`?")
    return load_split({k: split[k] for k in ("test_demos", "test_probes")})


def _split(opts) -> dict:
    """Held-out demos and probes, drawn once from the seed and recorded in split.json."""
    split = _read_split(opts.run)
    if split is not None:
        return split
    rng = np.random.default_rng(opts.seed)
    demos = list_episodes(opts.demos)
    demos = [demos[i] for i in rng.permutation(len(demos))]
    n_test = max(1, int(round(opts.holdout * len(demos)))) if opts.holdout > 0 else 0
    if n_test >= len(demos):
        raise ConfigError(f"option 'holdout': {opts.holdout} leaves no training demos of {len(demos)}")
    folder = _probe_folder(opts)
    probes = []
    if folder is not None:
        try:
            probes = list_episodes(folder)
        except EpisodeError as e:
            raise ConfigError(f"option 'probes': {e}") from None
    probes = [probes[i] for i in rng.permutation(len(probes))]
    n_train_probes = int(round(opts.train_probes * len(probes)))
    split = {"train_demos": sorted(demos[n_test:]), "test_demos": sorted(demos[:n_test]),
             "train_probes": sorted(probes[:n_train_probes]), "test_probes": sorted(probes[n_train_probes:])}
    config.write_json(_split_path(opts.run), split)
    return split

