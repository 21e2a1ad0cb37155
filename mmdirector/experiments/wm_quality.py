"""`mmdirector analyze wm-quality`: reward / collision prediction quality of a run's world model on
episodes it has not seen: demonstrations and probe episodes generated with another seed. RUN is a
training run (its world model after RL) or a `mmdirector pretrain` run (after pre-training).

  mmdirector demos env=empty episodes=20 probes=60 seed=1 out=data/demos/empty_heldout_s1
  mmdirector analyze wm-quality run=runs/empty_mmd_v3 demos=data/demos/empty_heldout_s1 [out=quality.json] [seed=0]
  mmdirector analyze wm-quality run=runs/pre_oarm_d1000 demos=split          # a pretrain run's held-out split
  mmdirector analyze wm-quality run=runs/RL_RUN demos=split:runs/pre_oarm_d1000   # another run's held-out split

Same detection rules as `mmdirector pretrain` (mmdirector/worldmodel/evaluate.py): success
r_hat > 0.7, collision c_hat >= 0.3, one step of tolerance; posterior and 18-step open loop.
Where the probes hold contacts (scenes with obstacles), also the collision predictor on them,
split into base and arm contacts (evaluate.contact_report). Prints one summary line; out= gets
the whole report as JSON.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from mmdirector import config
from mmdirector.checkpoint import load_checkpoint
from mmdirector.config import ConfigError, option
from mmdirector.data.episodes import load_dataset
from mmdirector.sim.env import MMDirectorEnv
from mmdirector.sim.scenes import get_scene
from mmdirector.train.options import TrainOptions
from mmdirector.worldmodel import evaluate
from mmdirector.worldmodel.model import WorldModel
from mmdirector.worldmodel.presets import WorldModelConfig, resolve
from mmdirector.worldmodel.pretrain import PretrainOptions, held_out


def load_world_model(run):
    """(world model, env name, env steps, updates) of a training or pre-training run folder; the
    run's resolved world-model options (worldmodel.json: "amp" a JSON bool in older folders or a
    word, config.load_json reads both) where it has them."""
    tree = load_checkpoint(os.path.join(run, "checkpoint.pt"))
    pretraining = "worldmodel" in tree
    opts = config.load_json(PretrainOptions if pretraining else TrainOptions, os.path.join(run, "config.json"))
    path = os.path.join(run, "worldmodel.json")
    cfg = config.load_json(WorldModelConfig, path) if os.path.exists(path) else resolve(opts.preset, opts.wm)
    wm = WorldModel(cfg, MMDirectorEnv(opts.env, resolution=cfg.resolution).num_rays, "cpu")
    wm.load_checkpoint_state(tree["worldmodel"] if pretraining else tree["agent"]["wm"])
    wm.eval()
    if pretraining:
        return wm, opts.env, 0, int(tree["step"])
    return wm, opts.env, int(tree["counters"]["env_steps"]), int(tree["counters"]["updates"])


def wm_quality(run, folder, out=None, seed=0):
    """The report (also written to out as JSON). folder: a dataset folder of demos (with its probes/
    where it has one), "split" (the run's own held-out split, a pre-training run) or "split:RUN"
    (that pre-training run's). seed: the posterior and imagined latents are sampled, so the numbers
    move by a step or two with it."""
    torch.manual_seed(seed)
    wm, env_name, env_steps, updates = load_world_model(run)
    if folder == "split" or folder.startswith("split:"):  # a pre-training run's held-out demos and probes
        split = held_out(folder[len("split:"):] or run)
        demos, probes = split["test_demos"], split["test_probes"]
    else:
        demos = load_dataset(folder, demo=True)
        probes = load_dataset(os.path.join(folder, "probes"), demo=False) if os.path.isdir(os.path.join(folder, "probes")) else []
    test = demos + probes
    with torch.no_grad():
        preds = evaluate.predictions(wm, test)
        report = {
            "run": run, "env_steps": env_steps, "updates": updates, "seed": seed,
            "heldout": folder, "demos": len(demos), "probes": len(probes),
            "reward": evaluate.detection_report(wm, test, preds, "reward", evaluate.REWARD_THRESHOLD),
            "reward_demos_only": evaluate.detection_report(wm, demos, preds[:len(demos)], "reward", evaluate.REWARD_THRESHOLD),
            "near_miss": evaluate.near_miss_report(probes, preds[len(demos):], get_scene(env_name).goal),
            "success_step_prediction": evaluate.success_step_prediction(demos, preds[:len(demos)], get_scene(env_name).goal),
        }
        if any((ep["collision"] > 0.5).any() for ep in probes):  # scenes with obstacles: contact probes
            report["collision_probes_only"] = evaluate.detection_report(wm, probes, preds[len(demos):], "collision",
                                                                        evaluate.COLLISION_THRESHOLD)
            report["contacts"] = evaluate.contact_report(probes, preds[len(demos):])
    text = config.dumps(report, indent=2, default=float)  # NaN (e.g. no positives) as null
    if out:
        try:
            with open(out, "w") as f:
                f.write(text)
        except OSError as e:
            raise ConfigError(f"option 'out': {out}: cannot write ({e.strerror or e})") from None
    r, d, n = report["reward"], report["reward_demos_only"], report["near_miss"]
    print(f"{run} at {report['env_steps']} env steps: demos only P/R posterior {d['posterior']['precision']:.2f}/"
          f"{d['posterior']['recall']:.2f}, open loop {d['openloop']['precision']:.2f}/{d['openloop']['recall']:.2f}; "
          f"demos + {len(probes)} probes posterior {r['posterior']['precision']:.2f}/{r['posterior']['recall']:.2f}, "
          f"open loop {r['openloop']['precision']:.2f}/{r['openloop']['recall']:.2f}; near misses above 0.7: "
          f"{n['above_threshold']}/{n['episodes']}, max-pred median {n['max_pred_quantiles'].get('q50', float('nan')):.2f}")
    return report


@dataclass(frozen=True)
class WmQualityOptions:
    run: str = option("", "training run or `mmdirector pretrain` run folder (its checkpoint.pt, config.json, "
                          "worldmodel.json)")
    demos: str = option("", "held-out episodes: a dataset folder (episode_*.npz, probes/ beside them), split (the "
                            "pretrain run's own held-out split) or split:RUN (that pretrain run's)")
    out: str = option("", "also write the whole report to this JSON file", file=True)
    seed: int = option(0, "torch seed of the sampled posterior and imagined latents")


def wm_quality_command(opts: WmQualityOptions) -> int:
    config.check_seed_threads(opts)
    if not opts.run:
        raise ConfigError("option 'run' is required: a training or `mmdirector pretrain` run folder")
    if not os.path.isdir(opts.run):
        raise ConfigError(f"option 'run': {opts.run}: no such run folder")
    if not opts.demos:
        raise ConfigError("option 'demos' is required: a dataset folder of held-out episodes, split or split:RUN")
    split = opts.demos == "split" or opts.demos.startswith("split:")
    if not split and not os.path.isdir(opts.demos):
        raise ConfigError(f"option 'demos': {opts.demos}: no such dataset folder (or give split / split:RUN)")
    other = opts.demos[len("split:"):] if split else ""
    if other and not os.path.isdir(other):
        raise ConfigError(f"option 'demos': {other}: no such pretrain run folder")
    wm_quality(opts.run, opts.demos, opts.out or None, opts.seed)
    return 0
