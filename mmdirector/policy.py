"""A trained run as a policy for one's own code.

    from mmdirector.policy import Policy

    policy = Policy.from_run("runs/empty_mmdirector_cpu_assisted_s0")   # its latest checkpoint
    env = policy.make_env()                      # the run's scene, resolution and start area
    obs, info = env.reset(seed=0)
    policy.reset()
    done = False
    while not done:
        action = policy.act(obs)                 # greedy, as the run's evaluation acts
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    print(info["success"], policy.embodiment)    # "base" or "arm": the last step's selection
"""
from __future__ import annotations

import dataclasses
import os

import torch

from mmdirector.config import ConfigError


def load_run(run: str, device: str = "cpu", threads: int = 1):
    """(agent, evaluation environment, TrainOptions as trained, checkpoint counters) of the run's
    latest checkpoint.pt, built as `mmdirector eval` builds them (train/loop.py: the run's options
    with load_run_options and as_trained, the resolved world-model and behaviour configurations,
    the agent's checkpoint state), without the trainer's demonstrations and replay."""
    from mmdirector.agent import Agent
    from mmdirector.checkpoint import CheckpointError, load_checkpoint
    from mmdirector.sim.env import MMDirectorEnv
    from mmdirector.train.loop import resolve_device
    from mmdirector.train.options import as_trained, load_run_options, resolve_behavior, run_wm_config
    if not run:
        raise ConfigError("option 'run' is required: a run folder of `mmdirector train`, e.g. run=runs/RUN")
    if not os.path.exists(os.path.join(run, "config.json")):
        raise ConfigError(f"option 'run': {os.path.join(run, 'config.json')}: no such file; is {run!r} a run folder "
                          f"of `mmdirector train`?")
    ckpt = os.path.join(run, "checkpoint.pt")
    if not os.path.exists(ckpt):
        raise ConfigError(f"option 'run': {run}: no checkpoint.pt yet")
    opts = as_trained(run, dataclasses.replace(load_run_options(run), run=run, device=device, threads=threads))
    opts.validate()
    if threads:
        torch.set_num_threads(threads)
    dev = resolve_device(device)
    wm_cfg, beh_cfg = run_wm_config(run, opts, dev), resolve_behavior(opts)
    try:  # as Trainer's eval_env
        env = MMDirectorEnv(opts.env, resolution=wm_cfg.resolution, mode="eval", start_area=opts.start_area,
                            max_steps=opts.eval_length or None)
    except ValueError as e:  # a scene file gone since the run trained
        raise ConfigError(f"option 'run': {run}: its environment: {e}") from None
    agent = Agent(wm_cfg, beh_cfg, env.num_rays, dev)
    try:
        tree = load_checkpoint(ckpt, map_location=dev)
    except CheckpointError as e:
        raise ConfigError(f"option 'run': {e}") from None
    agent.load_checkpoint_state(tree["agent"])
    return agent, env, opts, {k: int(v) for k, v in tree["counters"].items()}




class Policy:
    """The agent of a training run, acting one environment step at a time (the world model's
    filter state is kept between calls; `reset()` at every episode start)."""

    def __init__(self, agent, options, counters: dict):
        self.agent, self.options, self.counters = agent, options, counters
        self.carry, self.embodiment, self.last = None, None, {}

    @classmethod
    def from_run(cls, run: str, device: str = "cpu", threads: int = 0) -> "Policy":
        """The run folder's latest checkpoint, with the options it trained with."""
        agent, env, opts, counters = load_run(run, device, threads)
        env.close()
        return cls(agent, opts, counters)

    def make_env(self, mode: str = "eval", **kwargs):
        """An environment like the run's evaluation one (scene, resolution, start area); kwargs
        go to MMDirectorEnv (e.g. camera, max_steps)."""
        from mmdirector.sim.env import MMDirectorEnv
        o = self.options
        kwargs.setdefault("start_area", o.start_area)
        return MMDirectorEnv(o.env, resolution=self.agent.wm.cfg.resolution, mode=mode, **kwargs)

    def reset(self):
        """Forget the last episode (call it before the first step of each episode)."""
        self.carry, self.embodiment, self.last = None, None, {}

    def act(self, obs: dict, greedy: bool = True) -> int:
        """The action index for obs (the env's observation dict); greedy = as in evaluation,
        false = as in training collection (epsilon and sampling)."""
        from mmdirector.sim import actions
        index, self.carry, self.last = self.agent.act(obs, self.carry, self.carry is None, greedy)
        # the action's embodiment: the selector's choice (the worker is masked by it), or for
        # agents without a selector the group of the chosen action
        self.embodiment = "arm" if int(actions.GROUP[index]) == actions.ARM else "base"
        return index
