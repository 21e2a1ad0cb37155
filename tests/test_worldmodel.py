"""World model: shapes through every module, KL balancing, straight-through gradients, is_first
resets, learning on a tiny dataset, bf16 / compile options, checkpoints, logger, and a tiny
end-to-end `pretrain` run with resume."""
import dataclasses
import json
import os

import numpy as np
import pytest
import torch

import mmdirector
from mmdirector.checkpoint import CheckpointError, load_checkpoint, save_checkpoint, set_torch_rng_state, torch_rng_state
from mmdirector.config import ConfigError
from mmdirector.data.episodes import save_episode, stage_labels
from mmdirector.data.replay import Replay, episodes_to_batch, to_torch
from mmdirector.logger import Logger, read_metrics
from mmdirector.sim import actions
from mmdirector.worldmodel import evaluate
from mmdirector.worldmodel.model import WorldModel, cpu_has_fast_bf16
from mmdirector.worldmodel.networks import MLP, ConvDecoder, ConvEncoder, categorical_index, conv_sizes
from mmdirector.worldmodel.presets import PRESETS, WorldModelOverrides, resolve
from mmdirector.worldmodel.rssm import RSSM, categorical_kl, kl_balance

A = actions.NUM_ACTIONS
TINY = PRESETS["tiny"]


def rollout(env, seed, length):
    """A random-action episode in the demo format (reward 1 at its last step, two stages)."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    steps, acts, coll = [obs], [None], [0.0]
    for t in range(length - 1):
        a = int(rng.integers(0, 5)) if t + 1 <= length // 2 else int(rng.integers(5, A))  # base, then arm
        obs, _, _, _, info = env.step(a)
        steps.append(obs)
        acts.append(a)
        coll.append(float(info["collision"]))
    L = length
    action = np.zeros((L, A), np.float32)
    mask = np.zeros((L, 2), np.float32)
    for t, a in enumerate(acts[1:], 1):
        action[t, a] = 1
        mask[t, actions.GROUP[a]] = 1
    return {
        "image": np.stack([o["image"] for o in steps]), "depth": np.stack([o["depth"] for o in steps]),
        "proprio": np.stack([o["proprio"] for o in steps]),
        "rays": np.stack([o.get("rays", np.zeros(0, np.float32)) for o in steps]).astype(np.float32),
        "action": action, "mask": mask, "reward": (np.arange(L) == L - 1).astype(np.float32),
        "collision": np.array(coll, np.float32), "is_first": np.arange(L) == 0,
        "is_last": np.arange(L) == L - 1, "is_terminal": np.zeros(L, bool), **stage_labels(L, L // 2),
        "priv_base_pose": np.zeros((L, 3), np.float32), "priv_ee_position": np.zeros((L, 3), np.float32),
        "priv_goal_in_view": np.zeros(L, bool)}


@pytest.fixture(scope="module")
def episodes():
    env = mmdirector.make_env("empty", resolution=16)
    try:
        return [rollout(env, seed, 24) for seed in range(4)]
    finally:
        env.close()


@pytest.fixture(scope="module")
def batch(episodes):
    replay = Replay(None, capacity=1000, seq_len=TINY.seq_len, demo_share=1.0)
    replay.add_demos(episodes)
    return to_torch(replay.sample(TINY.batch_size, np.random.default_rng(0)))


def make_model(**changes):
    torch.manual_seed(0)
    return WorldModel(dataclasses.replace(TINY, **changes), num_rays=0)


# ---------------------------------------------------------------------------- networks
@pytest.mark.parametrize("res", [16, 32, 64])
def test_cnn_encoder_decoder_shapes(res):
    sizes = conv_sizes(res)
    assert sizes[-1] == 2 and (res != 64 or sizes == [64, 31, 14, 6, 2])
    enc = ConvEncoder(4, res, depth=4, act="elu")
    x = torch.rand(3, 4, res, res)
    e = enc(x)
    assert e.shape == (3, enc.out_dim) == (3, 4 * 2 ** (len(sizes) - 2) * 4)
    dec = ConvDecoder(10, 4, res, depth=4, act="silu")
    y = dec(torch.randn(3, 10))
    assert y.shape == (3, 4, res, res) and 0 <= y.min() and y.max() <= 1


def test_mlp_shapes():
    assert MLP(7, 3, layers=2, units=16, act="elu")(torch.randn(2, 5, 7)).shape == (2, 5, 3)
    assert MLP(7, None, layers=1, units=16, act="elu")(torch.randn(4, 7)).shape == (4, 16)


def test_rssm_shapes():
    B, T, E, D, S, K = 3, 5, 11, 16, 4, 3
    rssm = RSSM(E, A, D, S, K, hidden=8)
    s0 = rssm.initial(B)
    assert s0["deter"].shape == (B, D) and s0["stoch"].shape == (B, S, K)
    prior = rssm.img_step(s0, torch.zeros(B, A))
    post, prior2 = rssm.obs_step(s0, torch.zeros(B, A), torch.randn(B, E), torch.zeros(B, dtype=torch.bool))
    assert post["logits"].shape == prior["logits"].shape == (B, S, K)
    torch.testing.assert_close(post["deter"], prior["deter"])  # the GRU step does not see x_t
    torch.testing.assert_close(prior2["logits"], prior["logits"])
    is_first = torch.zeros(B, T, dtype=torch.bool)
    is_first[:, 0] = True
    posts, priors = rssm.observe(torch.randn(B, T, E), torch.zeros(B, T, A), is_first)
    assert posts["deter"].shape == (B, T, D) and priors["stoch"].shape == (B, T, S, K)
    assert torch.equal(posts["deter"], priors["deter"])
    assert rssm.feat(posts).shape == (B, T, D + S * K)
    imag = rssm.imagine(s0, torch.zeros(B, 7, A))
    assert imag["deter"].shape == (B, 7, D) and rssm.feat(imag).shape == (B, 7, D + S * K)


def test_is_first_restarts_the_state():
    torch.manual_seed(0)
    rssm = RSSM(6, A, 8, 2, 3, hidden=8)
    embed, act = torch.randn(1, 6, 6), torch.eye(A)[torch.randint(0, A, (1, 6))]
    is_first = torch.zeros(1, 6, dtype=torch.bool)
    is_first[0, 0] = is_first[0, 3] = True
    posts, _ = rssm.observe(embed, act, is_first)
    fresh, _ = rssm.observe(embed[:, 3:], act[:, 3:], is_first[:, 3:])
    # deter after a restart depends only on the initial state and a zero action
    torch.testing.assert_close(posts["deter"][:, 3], fresh["deter"][:, 0])
    torch.testing.assert_close(posts["deter"][:, 0], fresh["deter"][:, 0])


def test_kl_balance_formula():
    torch.manual_seed(0)
    post = torch.randn(2, 4, 3, requires_grad=True)
    prior = torch.randn(2, 4, 3, requires_grad=True)
    loss, kl = kl_balance(post.log_softmax(-1), prior.log_softmax(-1), balance=0.8)
    p, q = post.softmax(-1), prior.softmax(-1)
    manual = (p * (p.log() - q.log())).sum((-2, -1))
    torch.testing.assert_close(kl, manual.detach())
    torch.testing.assert_close(loss.detach(), manual.detach())  # both terms have the KL's value
    loss.sum().backward()
    gp, gq = post.grad.clone(), prior.grad.clone()
    post.grad = prior.grad = None
    categorical_kl(post, prior).sum().backward()
    torch.testing.assert_close(gq, 0.8 * prior.grad)  # the prior learns with weight 0.8
    torch.testing.assert_close(gp, 0.2 * post.grad)  # the posterior with weight 0.2
    free, _ = kl_balance(post.detach(), post.detach(), free_nats=1.0)
    torch.testing.assert_close(free, torch.ones(2))


def test_straight_through_sample():
    rssm = RSSM(4, A, 8, 5, 6, hidden=8)
    logits = torch.randn(3, 5, 6, requires_grad=True)
    sample = rssm.sample(logits.log_softmax(-1))
    assert torch.equal(sample.detach().sum(-1), torch.ones(3, 5))
    assert set(sample.detach().unique().tolist()) <= {0.0, 1.0}
    (sample * torch.randn(3, 5, 6)).sum().backward()
    assert logits.grad is not None and logits.grad.abs().sum() > 0


def test_categorical_index_samples_the_softmax():
    """Gumbel-max with -log(-log U) noise: class frequencies match softmax(logits) (200k draws per
    row, so a frequency is off by more than 0.006 with odds below 1e-6), and a class masked with a
    very negative logit is never drawn."""
    torch.manual_seed(0)
    logits = torch.tensor([[0.0, 1.0, 2.0, -1.0], [3.0, 0.0, 0.0, -1e9]])
    draws = categorical_index(logits.expand(200_000, 2, 4))  # (N, 2)
    freq = torch.stack([torch.bincount(draws[:, i], minlength=4) for i in range(2)]).float() / len(draws)
    torch.testing.assert_close(freq, logits.softmax(-1), atol=0.006, rtol=0)
    assert (draws[:, 1] != 3).all()
    even = categorical_index(torch.zeros(200_000, 16, dtype=torch.bfloat16))  # bf16 logits: drawn in fp32
    torch.testing.assert_close(torch.bincount(even, minlength=16).float() / len(even), torch.full((16,), 1 / 16),
                               atol=0.003, rtol=0)


# ------------------------------------------------------------------------- world model
def test_world_model_interface_shapes(batch, episodes):
    wm = make_model()
    B, T = batch["image"].shape[:2]
    c = wm.cfg
    post = wm.observe(batch)
    assert post["deter"].shape == (B, T, c.deter) and post["stoch"].shape == (B, T, c.stoch, c.classes)
    feat = wm.rssm.feat(post)
    assert feat.shape == (B, T, c.deter + c.stoch * c.classes)
    reward, collision = wm.predict(feat)
    assert reward.shape == collision.shape == (B, T)
    dec = wm.decode(feat)
    assert dec["image"].shape == (B, T, c.resolution, c.resolution, 3)
    assert dec["depth"].shape == (B, T, c.resolution, c.resolution, 1) and dec["vector"].shape == (B, T, 3 + A)
    imag = wm.imagine({k: v[:, -1] for k, v in post.items()}, torch.zeros(B, 18, A))
    assert imag["deter"].shape == (B, 18, c.deter)
    metrics, post2 = wm.train_step(batch)
    for key in ("loss", "image_loss", "vector_loss", "reward_loss", "collision_loss", "kl", "l_rew",
                "grad_norm", "grad_norm/rssm", "grad_norm/heads", "kl_scale"):
        assert np.isfinite(metrics[key]), key
    assert not post2["deter"].requires_grad
    stg1, stg2 = wm.stage_goals(episodes)
    assert stg1.shape == stg2.shape == (c.deter,) and not torch.equal(stg1, stg2)
    assert wm.reward_loss_on_demos(episodes) >= 0
    assert len(wm.observe_episodes(episodes)) == len(episodes)


def test_images_are_resized_to_the_preset_resolution(episodes):
    wm = WorldModel(dataclasses.replace(TINY, resolution=32), num_rays=0)
    post = wm.observe(to_torch(episodes_to_batch(episodes[:2])))  # 16 px data, 32 px model
    assert post["deter"].shape[:2] == (2, 24)


def test_reward_and_collision_gradients_reach_the_rssm(batch):
    wm = make_model(image_scale=0.0, vector_scale=0.0, kl_scale=0.0, collision_scale=0.0)
    loss, _, _ = wm.loss(batch)
    loss.backward()
    assert wm.rssm.gru.linear.weight.grad.abs().sum() > 0
    assert wm.image_encoder.net[0].weight.grad.abs().sum() > 0


def test_loss_falls_on_a_tiny_dataset(episodes):
    wm = make_model(lr=3e-3)
    replay = Replay(None, capacity=1000, seq_len=8, demo_share=1.0)
    replay.add_demos(episodes)
    rng = np.random.default_rng(0)
    losses = [wm.train_step(to_torch(replay.sample(4, rng)))[0] for _ in range(150)]
    first = np.mean([m["loss"] for m in losses[:10]])
    last = np.mean([m["loss"] for m in losses[-10:]])
    assert last < 0.6 * first, (first, last)
    assert np.mean([m["reward_loss"] for m in losses[-10:]]) < np.mean([m["reward_loss"] for m in losses[:10]])


def test_adaptive_kl_scale_moves_towards_target(batch):
    wm = make_model(kl_adaptive=True, kl_target=1e3, kl_scale=0.5)
    wm.train_step(batch)
    assert wm.kl_scale.item() == pytest.approx(0.5 / 1.1)  # KL far below target: beta shrinks


def test_bf16_autocast_train_step(batch):
    import warnings
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        wm = make_model(amp=True)
    slow = [w for w in caught if "wm.amp=true on a CPU" in str(w.message)]
    assert len(slow) == (0 if cpu_has_fast_bf16() else 1)  # warned only where bf16 is slow
    metrics, post = wm.train_step(batch)
    assert np.isfinite(metrics["loss"]) and post["deter"].dtype == torch.float32


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_train_step(batch):
    torch.manual_seed(0)
    wm = WorldModel(dataclasses.replace(TINY, amp=True), num_rays=0, device="cuda")
    metrics, post = wm.train_step(batch)
    assert np.isfinite(metrics["loss"]) and post["deter"].device.type == "cuda"


@pytest.mark.skipif(os.environ.get("MMDIRECTOR_COMPILE_TEST") != "1",
                    reason="torch.compile takes ~1 min on 2 cores; set MMDIRECTOR_COMPILE_TEST=1")
def test_compiled_train_step_matches_eager(batch):
    eager, compiled = make_model(), make_model(compile=True)
    torch.manual_seed(1)
    a = eager.loss(batch)[0]
    torch.manual_seed(1)
    b = compiled.loss(batch)[0]
    torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-3)
    assert np.isfinite(compiled.train_step(batch)[0]["loss"])


def test_presets_and_overrides():
    assert PRESETS["paper"].deter == 1024 and PRESETS["paper"].stoch == 32 and PRESETS["paper"].classes == 32
    assert PRESETS["paper"].cnn_depth == 64 and PRESETS["paper"].kl_balance == 0.8
    cfg = resolve("tiny", WorldModelOverrides(deter=40, amp=True))
    assert cfg.deter == 40 and cfg.amp and cfg.stoch == TINY.stoch
    with pytest.raises(ConfigError, match="unknown preset"):
        resolve("huge")
    with pytest.raises(ConfigError, match="kl_balance"):
        resolve("tiny", WorldModelOverrides(kl_balance=2.0))


# --------------------------------------------------------------------------- evaluation
def test_contact_report_splits_base_and_arm_contacts():
    base = {"collision": np.array([0, 0, 1.0, 0]), "mask": np.array([[1, 0]] * 3 + [[0, 1]], np.float32)}
    arm = {"collision": np.array([0, 0, 0, 1.0]), "mask": np.array([[1, 0]] * 2 + [[0, 1]] * 2, np.float32)}
    none = {"collision": np.zeros(4), "mask": np.array([[1, 0]] * 4, np.float32)}
    preds = [{"collision": np.array([0, 0.4, 0.1, 0])},  # base contact found one step early
             {"collision": np.array([0.9, 0, 0.1, 0.2])},  # arm contact missed (0.9 is 3 steps away)
             {"collision": np.zeros(4)}]
    r = evaluate.contact_report([base, arm, none], preds)
    assert r["base_contact"]["steps"] == 1 and r["base_contact"]["at_or_above_0.3"] == 1.0
    assert r["arm_contact"]["steps"] == 1 and r["arm_contact"]["at_or_above_0.3"] == 0.0
    assert r["arm_contact"]["max_pred_quantiles"]["q50"] == pytest.approx(0.2)


def test_detection_counts_with_one_step_tolerance():
    truth = np.zeros(10, bool)
    truth[9] = True
    pred = np.zeros(10, bool)
    pred[[2, 8]] = True
    assert evaluate.detection_counts(pred, truth).tolist() == [1, 2, 1, 1]
    s = evaluate.summarize(evaluate.detection_counts(pred, truth))
    assert s["precision"] == 0.5 and s["recall"] == 1.0
    assert evaluate.event_windows(truth, horizon=4) == [5]
    assert evaluate.event_windows(np.zeros(12, bool), horizon=4, stride=3) == [0, 3, 6]


# --------------------------------------------------------------------------- checkpoints
def test_checkpoint_round_trip_gives_identical_outputs(tmp_path, batch):
    wm = make_model()
    wm.train_step(batch)
    path = str(tmp_path / "ckpt.pt")
    save_checkpoint(path, {"worldmodel": wm.checkpoint_state(), "step": 3,
                           "numpy_rng": np.random.default_rng(5).bit_generator.state})
    tree = load_checkpoint(path)
    other = make_model()
    other.load_checkpoint_state(tree["worldmodel"])
    assert tree["step"] == 3
    feat = torch.randn(5, wm.rssm.feat_dim)
    for a, b in zip(wm.predict(feat), other.predict(feat)):
        assert torch.equal(a, b)
    torch.manual_seed(7)
    pa = wm.observe(batch)
    torch.manual_seed(7)
    pb = other.observe(batch)
    assert torch.equal(pa["deter"], pb["deter"])
    # the optimiser state came back too: one more identical step gives identical weights
    torch.manual_seed(8)
    wm.train_step(batch)
    torch.manual_seed(8)
    other.train_step(batch)
    for (n, p), q in zip(wm.named_parameters(), other.parameters()):
        assert torch.equal(p, q), n
    rng = np.random.default_rng()
    rng.bit_generator.state = tree["numpy_rng"]
    assert rng.integers(1 << 30) == np.random.default_rng(5).integers(1 << 30)


def test_torch_random_streams_come_back_from_a_checkpoint(tmp_path):
    # (the CUDA streams are saved and restored the same way where a GPU is in use; not testable here)
    torch.manual_seed(3)
    path = str(tmp_path / "rng.pt")
    save_checkpoint(path, {"torch_rng": torch_rng_state(), "legacy": torch.get_rng_state()})
    expected = torch.rand(4)
    tree = load_checkpoint(path)
    torch.manual_seed(99)
    set_torch_rng_state(tree["torch_rng"])
    assert torch.equal(torch.rand(4), expected)
    torch.manual_seed(99)
    set_torch_rng_state(tree["legacy"])  # a checkpoint from before the CUDA streams were saved: a bare tensor
    assert torch.equal(torch.rand(4), expected)


def test_corrupted_checkpoint_gives_a_clear_error(tmp_path):
    path = tmp_path / "ckpt.pt"
    save_checkpoint(str(path), {"x": torch.ones(3)})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="ckpt.pt.*corrupted"):
        load_checkpoint(str(path))
    path.write_bytes(b"garbage" * 10)
    with pytest.raises(CheckpointError, match="ckpt.pt"):
        load_checkpoint(str(path))
    with pytest.raises(CheckpointError, match="no such"):
        load_checkpoint(str(tmp_path / "missing.pt"))
    with pytest.raises(TypeError, match="only tensors"):
        save_checkpoint(str(path), {"bad": np.zeros(3)})  # would need unsafe unpickling


def test_checkpoint_never_runs_code_from_the_file(tmp_path):
    class Evil:
        def __reduce__(self):
            return (os.system, ("touch " + str(tmp_path / "pwned"),))
    path = tmp_path / "evil.pt"
    torch.save({"format": "mmdirector-checkpoint/1", "tree": Evil()}, str(path))
    with pytest.raises(CheckpointError):
        load_checkpoint(str(path))
    assert not (tmp_path / "pwned").exists()


# ------------------------------------------------------------------------------- logger
def test_logger_writes_jsonl_and_truncates_on_resume(tmp_path):
    log = Logger(str(tmp_path), tensorboard=False)
    for s in (10, 20, 30):
        log.log(s, {"loss": s / 10}, prefix="train")
    log.close()
    log = Logger(str(tmp_path), tensorboard=False, resume_step=20)
    log.log(30, {"loss": 9.0}, prefix="train")
    rows = read_metrics(str(tmp_path / "metrics.jsonl"))
    assert [r["step"] for r in rows] == [10, 20, 30] and rows[-1]["train/loss"] == 9.0
    Logger(str(tmp_path), tensorboard=False, resume_step=-1).close()  # a new run (train: no checkpoint yet)
    assert read_metrics(str(tmp_path / "metrics.jsonl")) == []
    # pre-training logs at environment step 0: a resume drops the lines of updates after its checkpoint
    log = Logger(str(tmp_path), tensorboard=False)
    for u in (25, 50, 75):
        log.log(0, {"loss": u, "updates": u}, prefix="train")
    log.log(0, {"success_rate": 0.5}, prefix="eval")
    log.close()
    Logger(str(tmp_path), tensorboard=False, resume_step=0, stale=lambda r: r.get("train/updates", 0) > 50).close()
    assert [r.get("train/updates") for r in read_metrics(str(tmp_path / "metrics.jsonl"))] == [25, 50, None]


def test_logger_tensorboard_sub_run_has_its_own_axis_and_resume(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    def scalars(folder, name):
        acc = EventAccumulator(str(folder))
        acc.Reload()
        return [(e.step, e.value) for e in acc.Scalars(name)]
    log = Logger(str(tmp_path))
    for u in (1, 2, 3, 4):  # pre-training as the trainer logs it: environment step 0, drawn over updates
        log.log(0, {"loss": u}, prefix="train", board=("pretraining", u))
    log.log(5, {"loss": 50.0}, prefix="train")
    log.close()
    assert scalars(tmp_path / "pretraining", "train/loss") == [(1, 1.0), (2, 2.0), (3, 3.0), (4, 4.0)]
    assert scalars(tmp_path, "train/loss") == [(5, 50.0)]
    # resumed at update 2 of the sub-run: what the attempt drew after it gives way to the new values
    log = Logger(str(tmp_path), resume_step=0, board_resume={"pretraining": 2})
    for u in (3, 4):
        log.log(0, {"loss": 10 * u}, prefix="train", board=("pretraining", u))
    log.close()
    assert scalars(tmp_path / "pretraining", "train/loss") == [(1, 1.0), (2, 2.0), (3, 30.0), (4, 40.0)]
    assert [r["step"] for r in read_metrics(str(tmp_path / "metrics.jsonl"))] == [0, 0, 0, 0, 0, 0]


# ------------------------------------------------------------------------- end to end
def test_pretrain_command_runs_and_resumes(tmp_path, episodes):
    from mmdirector.config import override
    from mmdirector.worldmodel.pretrain import PretrainOptions, pretrain_command
    demos = tmp_path / "demos"
    probes = demos / "probes"
    probes.mkdir(parents=True)
    for i, ep in enumerate(episodes):
        save_episode(str(demos / f"episode_{i:03d}.npz"), ep)
    probe = dict(episodes[0], reward=np.zeros(24, np.float32))
    probe = {k: v for k, v in probe.items() if not k.startswith(("stage", "subgoal"))}
    save_episode(str(probes / "episode_000.npz"), probe)
    run = tmp_path / "run"
    opts = override(PretrainOptions(), {"preset": "tiny", "demos": str(demos), "run": str(run),
                                        "steps": "6", "eval_every": "4", "log_every": "2",
                                        "save_every": "3", "holdout": "0.25", "tensorboard": "false"})
    import fcntl
    run.mkdir()
    with open(run / ".pretrain.lock", "w") as lock:  # another process pre-trains in the folder
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(ConfigError, match="another `mmdirector pretrain` is running"):
            pretrain_command(opts)
    assert pretrain_command(opts) == 0
    for name in ("checkpoint.pt", "metrics.jsonl", "openloop.png", "eval.json", "config.json",
                 "worldmodel.json", "split.json"):
        assert (run / name).exists(), name
    report = json.loads((run / "eval.json").read_text())
    assert report["counts"] == {"train_demos": 3, "test_demos": 1, "train_probes": 0, "test_probes": 1}
    assert set(report["reward"]) == {"posterior", "openloop", "threshold"}
    assert set(report["contacts"]) == {"base_contact", "arm_contact"}
    assert load_checkpoint(str(run / "checkpoint.pt"))["step"] == 6
    assert pretrain_command(dataclasses.replace(opts, steps=8)) == 0  # resumes at 6
    assert load_checkpoint(str(run / "checkpoint.pt"))["step"] == 8
    steps = [r["step"] for r in read_metrics(str(run / "metrics.jsonl")) if "train/loss" in r]
    assert steps == [2, 4, 6, 8]
    # `mmdirector analyze wm-quality` reads the pre-training run: its model on a folder of demos and probes
    from mmdirector.experiments.wm_quality import wm_quality
    out = tmp_path / "quality.json"
    report = wm_quality(str(run), str(demos), str(out))
    assert (report["updates"], report["env_steps"], report["demos"], report["probes"]) == (8, 0, 4, 1)
    assert json.loads(out.read_text())["reward"]["threshold"] == 0.7
    for mode in ("posterior", "openloop"):
        r = report["reward_demos_only"][mode]
        assert r["true_steps"] == sum(int((ep["reward"] > 0).sum()) for ep in episodes) and 0 <= r["recall"] <= 1
    assert report["near_miss"]["episodes"] == 1
    report = wm_quality(str(run), "split")  # the run's own held-out demos and probes
    assert (report["demos"], report["probes"]) == (1, 1)
    report = wm_quality(str(run), f"split:{run}")
    assert (report["demos"], report["probes"]) == (1, 1)
    rewarded = [dict(episodes[0], reward=np.eye(24, dtype=np.float32)[5])]  # one success step, at 5
    preds = [{"reward": np.r_[np.zeros(4), 0.9, 0.2, 0.1, np.zeros(17)]}]
    got = evaluate.success_step_prediction(rewarded, preds)  # max over steps 4..6
    assert got["steps"] == 1 and got["quantiles"]["q50"] == 0.9 and got["above_0.7"] == 1.0
    # split by whether the goal was in view at the success step: two demos, one success each
    two = [dict(episodes[0], reward=np.eye(24, dtype=np.float32)[5], priv_goal_in_view=np.arange(24) == 5),
           dict(episodes[0], reward=np.eye(24, dtype=np.float32)[9], priv_goal_in_view=np.zeros(24, bool))]
    goal = np.array([1.0, 0.0, 0.8])
    two[0]["priv_ee_position"] = np.tile(goal + [0.03, 0.0, 0.0], (24, 1))  # 3 cm from the goal
    two[1]["priv_ee_position"] = np.tile(goal + [0.0, 0.08, 0.0], (24, 1))  # 8 cm
    got = evaluate.success_step_prediction(two, preds * 2, goal)  # 0.9 near step 5; nothing near step 9
    assert got["goal_in_view"] == {"steps": 1, "above_0.7": 1.0}
    assert got["goal_out_of_view"] == {"steps": 1, "above_0.7": 0.0}
    assert got["by_distance_m"] == {"0.0-0.05": {"steps": 1, "above_0.7": 1.0}, "0.05-0.075": {"steps": 0, "above_0.7": None},
                                    "0.075-0.1": {"steps": 1, "above_0.7": 0.0}}
    assert "by_distance_m" not in evaluate.success_step_prediction(two, preds * 2)  # no goal given


def test_a_pretraining_killed_in_an_evaluation_makes_it_again(tmp_path, episodes, monkeypatch):
    """Killed in the evaluation before its first checkpoint, then in the evaluation at a save step:
    each rerun drops what the killed attempt logged after its checkpoint and redoes that evaluation."""
    from mmdirector.config import override
    from mmdirector.worldmodel import pretrain
    demos = tmp_path / "demos"
    demos.mkdir()
    for i, ep in enumerate(episodes):
        save_episode(str(demos / f"episode_{i:03d}.npz"), ep)
    run = tmp_path / "run"
    opts = override(pretrain.PretrainOptions(), {"preset": "tiny", "demos": str(demos), "run": str(run),
                                                 "steps": "9", "eval_every": "3", "log_every": "3",
                                                 "save_every": "3", "holdout": "0.25", "tensorboard": "false"})
    evaluation = pretrain.run_evaluation

    class Killed(Exception):
        pass

    def killed_at(kill_step):
        def run_evaluation(wm, data, opts, step, logger):
            if step == kill_step:
                raise Killed
            return evaluation(wm, data, opts, step, logger)
        return run_evaluation

    for kill_step, checkpoint_step in ((3, None), (6, 3)):
        monkeypatch.setattr(pretrain, "run_evaluation", killed_at(kill_step))
        with pytest.raises(Killed):
            pretrain.pretrain_command(opts)
        assert (load_checkpoint(str(run / "checkpoint.pt"))["step"] if (run / "checkpoint.pt").exists()
                else None) == checkpoint_step
    monkeypatch.setattr(pretrain, "run_evaluation", evaluation)
    assert pretrain.pretrain_command(opts) == 0
    rows = read_metrics(str(run / "metrics.jsonl"))
    assert [r["step"] for r in rows if "train/loss" in r] == [3, 6, 9]
    assert [r["step"] for r in rows if "eval/l_rew" in r] == [3, 6, 9]


def test_pretrain_probe_share_fixes_the_probe_rows_of_a_batch(episodes):
    from mmdirector.worldmodel.pretrain import PretrainOptions, training_replay
    probe = {k: v for k, v in dict(episodes[0], reward=np.zeros(24, np.float32)).items()
             if not k.startswith(("stage", "subgoal"))}
    data = {"train_demos": episodes[:2], "train_probes": [probe] * 20}
    rng = np.random.default_rng(0)
    pooled = training_replay(data, 8, probe_share=-1.0, end_share=0.0).sample(8, rng)
    assert pooled["is_demo"].all()  # one pool (drawn by steps), labelled as demos
    batch = training_replay(data, 8, probe_share=0.25, end_share=0.0).sample(8, rng)
    assert batch["is_demo"][:, 0].tolist() == [True] * 6 + [False] * 2
    assert (batch["reward"][~batch["is_demo"][:, 0]] == 0).all()
    with pytest.raises(ConfigError, match="probe_share"):
        PretrainOptions(probe_share=1.5).validate()


def test_held_out_names_the_missing_split_file(tmp_path):
    from mmdirector.worldmodel.pretrain import held_out
    with pytest.raises(ConfigError, match="split.json: no such file"):
        held_out(str(tmp_path))


def test_every_option_has_a_help_text():
    """`mmdirector train --help` explains every wm.* and beh.* key, not only "the preset's value"."""
    import dataclasses
    from mmdirector.behavior.config import BehaviorConfig
    from mmdirector.train.options import BehaviorOverrides, TrainOptions
    from mmdirector.worldmodel.presets import WorldModelConfig, WorldModelOverrides
    for cls in (WorldModelConfig, BehaviorConfig, TrainOptions):
        missing = [f.name for f in dataclasses.fields(cls) if not f.metadata.get("help")]
        assert not missing, f"{cls.__name__}: {missing}"
    for cls, source in ((WorldModelOverrides, WorldModelConfig), (BehaviorOverrides, BehaviorConfig)):
        for f, g in zip(dataclasses.fields(cls), dataclasses.fields(source)):
            assert f.metadata["help"].startswith(g.metadata["help"]) and "preset" in f.metadata["help"]


def test_amp_puts_the_behaviour_networks_matmuls_in_bf16_and_their_outputs_in_fp32():
    import numpy as np
    from mmdirector.agent import Agent
    from mmdirector.behavior.config import BehaviorConfig
    from mmdirector.worldmodel.networks import MLP
    from test_variants import synthetic_batch
    torch.manual_seed(0)
    cfg = dataclasses.replace(resolve("tiny"), amp=True)
    agent = Agent(cfg, dataclasses.replace(BehaviorConfig(), units=16, layers=1), 0)
    mlps = [m for m in agent.beh.modules() if isinstance(m, MLP)]
    assert mlps and all(m.amp for m in mlps) and not any(m.amp for m in agent.wm.modules() if isinstance(m, MLP))
    seen = []
    hook = mlps[0].hidden[0][0].register_forward_hook(lambda mod, inp, out: seen.append(out.dtype))
    metrics = agent.train_step(synthetic_batch(cfg, 0, np.random.default_rng(0)))
    hook.remove()
    assert seen and set(seen) == {torch.bfloat16} and np.isfinite(metrics["worker/critic_loss"])
    assert agent.beh.selector.logits(torch.randn(3, agent.beh.selector.actor.hidden[0][0].in_features)).dtype == torch.float32


def test_the_learner_runs_without_the_simulator():
    """World model, behaviour and agent import and update without PyBullet or gymnasium (a GPU
    machine that has only torch): both are made unimportable in a fresh interpreter."""
    import subprocess
    import sys
    code = ("import sys; sys.modules['pybullet'] = None; sys.modules['gymnasium'] = None\n"
            "import dataclasses, numpy as np, torch, mmdirector\n"
            "from mmdirector.agent import Agent\n"
            "from mmdirector.behavior.config import BehaviorConfig\n"
            "from mmdirector.worldmodel.presets import resolve\n"
            "sys.path.insert(0, 'tests'); from test_variants import synthetic_batch\n"
            "cfg = resolve('tiny'); agent = Agent(cfg, dataclasses.replace(BehaviorConfig(), units=16, layers=1), 0)\n"
            "m = agent.train_step(synthetic_batch(cfg, 0, np.random.default_rng(0)))\n"
            "assert np.isfinite(m['wm/loss']) and 'pybullet' not in [k for k, v in sys.modules.items() if v]\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]
