"""Replay: sequences, is_first at starts and episode boundaries, demo/online share, capacity,
reloading on resume, dtypes kept up to the model."""
import numpy as np
import pytest
import torch

from mmdirector.data.episodes import save_episode, stage_labels
from mmdirector.data.replay import Replay, episodes_to_batch, to_torch
from mmdirector.sim import actions

A = actions.NUM_ACTIONS


def fake_episode(length, tag, res=8, rays=0, demo=False):
    """A valid episode whose proprio[:, 0] holds `tag` and proprio[:, 1] the step index."""
    L = length
    labels = stage_labels(L, L // 2)
    index = np.where(labels["stage"] == 0, np.arange(L) % 5, 5 + np.arange(L) % (A - 5))  # base, then arm
    act = np.zeros((L, A), np.float32)
    act[np.arange(1, L), index[1:]] = 1
    mask = np.zeros((L, 2), np.float32)
    mask[np.arange(1, L), actions.GROUP[index[1:]]] = 1
    proprio = np.concatenate([np.zeros((L, 3), np.float32), act], 1)
    proprio[:, 0], proprio[:, 1] = tag, np.arange(L)
    ep = {"image": np.full((L, res, res, 3), tag % 256, np.uint8), "depth": np.zeros((L, res, res, 1), np.uint8),
          "proprio": proprio, "rays": np.zeros((L, rays), np.float32), "action": act,
          "mask": mask, "reward": (np.arange(L) == L - 1).astype(np.float32),
          "collision": np.zeros(L, np.float32), "is_first": np.arange(L) == 0,
          "is_last": np.arange(L) == L - 1, "is_terminal": np.zeros(L, bool)}
    if demo:
        ep.update(**labels, priv_base_pose=np.zeros((L, 3), np.float32), priv_ee_position=np.zeros((L, 3), np.float32),
                  priv_goal_in_view=np.zeros(L, bool))
    return ep


def check_boundaries(batch):
    """Within a sequence, the step index may only jump where is_first is set."""
    step, tag = batch["proprio"][..., 1], batch["proprio"][..., 0]
    assert batch["is_first"][:, 0].all()
    for b in range(len(step)):
        for t in range(1, step.shape[1]):
            continues = step[b, t] == step[b, t - 1] + 1 and tag[b, t] == tag[b, t - 1]
            assert continues or (batch["is_first"][b, t] and step[b, t] == 0), (b, t)
            if batch["is_first"][b, t]:
                assert step[b, t] == 0


def test_sequences_respect_episode_boundaries():
    replay = Replay(None, capacity=10_000, seq_len=16)
    for i in range(5):
        replay.add_episode(fake_episode(5 + 3 * i, tag=i))  # shorter and longer than T
    rng = np.random.default_rng(0)
    for _ in range(20):
        batch = replay.sample(8, rng)
        assert batch["image"].shape == (8, 16, 8, 8, 3) and batch["image"].dtype == np.uint8
        assert batch["action"].shape == (8, 16, A) and batch["is_first"].dtype == bool
        assert batch["rays"].shape == (8, 16, 0)
        check_boundaries(batch)


def test_end_share_places_sequences_at_episode_ends():
    replay = Replay(None, capacity=10_000, seq_len=12, end_share=1.0)
    for i in range(4):
        replay.add_episode(fake_episode(4 + 6 * i, tag=i))  # 4..22 steps: some shorter than T
    batch = replay.sample(32, np.random.default_rng(3))
    assert batch["is_last"][:, -1].all() and batch["reward"][:, -1].all()
    check_boundaries(batch)
    half = Replay(None, capacity=10_000, seq_len=12, end_share=0.5)
    half.add_episode(fake_episode(200, tag=0))
    ends = half.sample(400, np.random.default_rng(0))["is_last"][:, -1].mean()
    assert 0.4 < ends < 0.6


def test_demo_share_as_configured():
    replay = Replay(None, capacity=10_000, seq_len=6, demo_share=0.25)
    replay.add_demos([fake_episode(20, tag=1000 + i, demo=True) for i in range(3)])
    for i in range(3):
        replay.add_episode(fake_episode(20, tag=i))
    batch = replay.sample(16, np.random.default_rng(1))
    from_demo = batch["proprio"][:, 0, 0] >= 1000
    assert from_demo.sum() == 4
    np.testing.assert_array_equal(batch["is_demo"][:, 0], from_demo)
    assert (batch["is_demo"] == batch["is_demo"][:, :1]).all()
    # A per-batch share overrides the replay's own (pre-training: demonstrations only).
    assert replay.sample(16, np.random.default_rng(2), demo_share=1.0)["is_demo"].all()
    assert replay.sample(16, np.random.default_rng(2), demo_share=0.5)["is_demo"][:, 0].sum() == 8
    assert replay.demo_share == 0.25
    # With one source empty, everything comes from the other.
    only_demo = Replay(None, capacity=100, seq_len=6, demo_share=0.25)
    only_demo.add_demos([fake_episode(20, tag=1000, demo=True)])
    assert only_demo.sample(4, np.random.default_rng(0))["is_demo"].all()


def test_is_expert_marks_the_demo_steps_imitation_learns_from():
    """is_expert: the demos' optional `expert` key, step by step (all true where a demo lacks it);
    false on online rows."""
    replay = Replay(None, capacity=10_000, seq_len=20, demo_share=0.5)
    noisy = fake_episode(20, tag=1000, demo=True)
    noisy["expert"] = np.arange(20) % 7 != 3  # steps 3, 10, 17 perturbed
    replay.add_demos([noisy, fake_episode(20, tag=2000, demo=True)])
    replay.add_episode(fake_episode(20, tag=1))
    batch = replay.sample(64, np.random.default_rng(0))
    demo, step, tag = batch["is_demo"], batch["proprio"][..., 1].astype(int), batch["proprio"][..., 0]
    assert not batch["is_expert"][~demo].any()
    np.testing.assert_array_equal(batch["is_expert"][tag == 1000], step[tag == 1000] % 7 != 3)
    assert batch["is_expert"][tag == 2000].all() and (tag == 1000).any() and (tag == 2000).any()


def test_capacity_and_reload_from_disk(tmp_path):
    replay = Replay(str(tmp_path), capacity=50, seq_len=4)
    for i in range(6):
        replay.add_episode(fake_episode(20, tag=i))
    assert len(list(tmp_path.glob("episode_*.npz"))) == 6  # files are kept
    assert replay.online_steps == 40  # 20-step episodes: the newest that fit in 50 steps
    tags = {int(ep["proprio"][0, 0]) for ep in replay.online}
    assert tags == {4, 5}
    resumed = Replay(str(tmp_path), capacity=50, seq_len=4)
    assert {int(ep["proprio"][0, 0]) for ep in resumed.online} == tags
    resumed.add_episode(fake_episode(7, tag=9))
    assert (tmp_path / "episode_000006.npz").exists()  # numbering continues after a resume


def test_a_resumed_replay_holds_fixed_episodes_where_a_fresh_one_does(tmp_path):
    probes = [fake_episode(10, tag=100 + i) for i in range(3)]
    fresh = Replay(str(tmp_path), capacity=55, seq_len=4, fixed=probes)
    for i in range(3):
        fresh.add_episode(fake_episode(15, tag=i))
    assert len(list(tmp_path.glob("episode_*.npz"))) == 3  # the fixed episodes are not written
    order = [int(ep["proprio"][0, 0]) for ep in fresh.online]
    assert order == [102, 0, 1, 2] and fresh.online_steps == 55  # the oldest probes evicted first
    resumed = Replay(str(tmp_path), capacity=55, seq_len=4, fixed=probes)
    assert [int(ep["proprio"][0, 0]) for ep in resumed.online] == order
    draws = [fresh.sample(4, np.random.default_rng(3)), resumed.sample(4, np.random.default_rng(3))]
    np.testing.assert_array_equal(draws[0]["proprio"], draws[1]["proprio"])  # the same seed, the same batch


def test_add_step_stores_episode_on_last(tmp_path):
    replay = Replay(str(tmp_path), capacity=1000, seq_len=4)
    ep = fake_episode(6, tag=3, rays=4)
    for t in range(6):
        replay.add_step({k: v[t] for k, v in ep.items()}, worker=1)
        replay.add_step({k: v[t] for k, v in ep.items()}, worker=2)
    assert len(replay.online) == 2 and len(list(tmp_path.glob("*.npz"))) == 2
    for k in ep:
        np.testing.assert_array_equal(replay.online[0][k], ep[k])
        assert replay.online[0][k].dtype == ep[k].dtype


def test_load_demos_from_folder(tmp_path):
    for i in range(2):
        save_episode(str(tmp_path / f"episode_{i:03d}.npz"), fake_episode(12, tag=i, demo=True))
    replay = Replay(None, capacity=10, seq_len=5, demo_share=0.5)
    assert replay.load_demos(str(tmp_path)) == 2
    assert replay.sample(3, np.random.default_rng(0))["is_demo"].all()


def test_to_torch_keeps_uint8_and_episodes_to_batch_pads():
    eps = [fake_episode(5, tag=1), fake_episode(9, tag=2)]
    batch = episodes_to_batch(eps)
    assert batch["image"].shape == (2, 9, 8, 8, 3)
    assert batch["is_first"][:, 0].all() and not batch["is_first"][:, 1:].any()
    tb = to_torch(batch)
    assert tb["image"].dtype == torch.uint8 and tb["is_first"].dtype == torch.bool
    assert tb["proprio"].dtype == torch.float32


def test_bad_arguments_and_empty_replay():
    with pytest.raises(ValueError, match="demo_share"):
        Replay(None, capacity=10, seq_len=4, demo_share=1.5)
    with pytest.raises(ValueError, match="empty"):
        Replay(None, capacity=10, seq_len=4).sample(2, np.random.default_rng(0))
