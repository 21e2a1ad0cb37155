"""The learner (world model, behaviour, agent update, acting) on every device this machine has:
the CPU always, CUDA where present (benchmarks/gpu_check.sh runs this file on the GPU machine,
which has torch but no PyBullet, gymnasium or tqdm). Nothing here imports the simulator."""
import dataclasses

import numpy as np
import pytest
import torch

from mmdirector.agent import Agent
from mmdirector.behavior.config import BehaviorConfig
from mmdirector.data.replay import to_torch
from mmdirector.sim import actions
from mmdirector.worldmodel.presets import resolve
from test_variants import synthetic_batch

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
NUM_RAYS = 4  # the laser scan enters the vector encoder too


def _agent(device, amp="false", **beh):
    torch.manual_seed(0)
    cfg = dataclasses.replace(resolve("tiny"), amp=amp)
    return cfg, Agent(cfg, dataclasses.replace(BehaviorConfig(), units=16, layers=1, starts=32, **beh), NUM_RAYS, device)


def _obs(cfg, rng):
    R = cfg.resolution
    return {"image": rng.integers(0, 255, (R, R, 3), dtype=np.uint8), "depth": rng.integers(0, 255, (R, R, 1), dtype=np.uint8),
            "proprio": rng.standard_normal(3 + actions.NUM_ACTIONS).astype(np.float32),
            "rays": rng.random(NUM_RAYS).astype(np.float32)}


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("amp", ["false", "auto"])
def test_an_update_runs_on_the_device(device, amp):
    cfg, agent = _agent(device, amp)
    assert all(p.device.type == device for p in agent.wm.parameters())
    assert all(p.device.type == device for p in agent.beh.parameters())
    metrics = agent.train_step(synthetic_batch(cfg, NUM_RAYS, np.random.default_rng(0)))
    for key in ("wm/loss", "worker/critic_loss", "selector/q_arm"):
        assert np.isfinite(metrics[key]), key
    assert agent.beh.stg1.device.type == device


@pytest.mark.parametrize("device", DEVICES)
def test_acting_and_imagined_selection_run_on_the_device(device):
    cfg, agent = _agent(device, select_rollouts=4)
    rng = np.random.default_rng(0)
    carry = None
    for t in range(3):
        a, carry, out = agent.act(_obs(cfg, rng), carry, t == 0, greedy=t == 2)
        assert 0 <= a < actions.NUM_ACTIONS and actions.GROUP[a] == int(np.argmax(out["mask"]))
        assert carry[0]["deter"].device.type == device and np.isfinite(out["arm_value"])


@pytest.mark.parametrize("device", DEVICES)
def test_replay_batches_move_to_the_device(device):
    cfg = resolve("tiny")
    batch = to_torch(synthetic_batch(cfg, NUM_RAYS, np.random.default_rng(0)), device)
    assert all(v.device.type == device for v in batch.values())
    assert batch["image"].dtype == torch.uint8  # images stay uint8 until the model's preprocess
