"""A tiny end-to-end run through pre-training, RL, evaluation, figures and resume (also after a kill)."""
import json
import re
import os

import numpy as np
import pytest
import torch

from mmdirector.cli import main
from mmdirector.config import ConfigError, override
from mmdirector.train import loop
from mmdirector.train.options import TrainOptions
from scripts_loader import load_script

TINY = dict(env="empty", preset="tiny", demo_episodes=2, pretrain_updates=3, steps=60, episode_length=30,
            eval_length=15, train_ratio=2.0, eval_every=60, eval_episodes=1, final_eval_episodes=2,
            stage_goal_every=2, log_every=1, tensorboard=False, threads=1)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return str(tmp_path_factory.mktemp("demos") / "empty")


def _opts(tmp_path, demos, **kw):
    return TrainOptions(**{**TINY, "run": str(tmp_path / "run"), "demos": demos, **kw})


@pytest.fixture(scope="module")
def trained(tmp_path_factory, demos):
    """A tiny run trained to its 60-step budget: (run folder, its final evaluation). Tests read it
    and do not change it."""
    root = tmp_path_factory.mktemp("trained")
    final = loop.Trainer(_opts(root, demos)).train()
    return root / "run", final


@pytest.fixture(scope="module")
def resumed(tmp_path_factory, trained, demos):
    """A copy of `trained` rerun with a larger budget (90 steps): (run folder, the counters at the
    resume, the counters at its end). The eval tests write their own tags into it."""
    import shutil
    root = tmp_path_factory.mktemp("resumed")
    shutil.copytree(trained[0], root / "run")
    t = loop.Trainer(_opts(root, demos, steps=90))
    start = dict(t.counters)
    t.train()
    return root / "run", start, dict(t.counters)


def test_a_run_writes_its_files_and_final_evaluation(trained):
    run, final = trained
    for name in ("run.json", "config.json", "worldmodel.json", "behavior.json", "checkpoint.pt", "metrics.jsonl",
                 "eval.jsonl", "final_eval.json", "success_curve.png", "arm_selections.png", "imagined_rollouts.png",
                 "eval_episode.gif", "episode_lengths.json"):
        assert (run / name).exists(), name
    for key in ("success_rate", "collision_rate", "episode_length", "arm_near_share", "arm_near_mean", "first_arm_ratio",
                "oracle_precision", "oracle_recall"):
        assert key in final
    lo, hi = final["success_ci95"]
    assert 0.0 <= lo <= final["success_rate"] <= hi <= 1.0 and hi - lo > 0.3  # 2 episodes: a wide interval
    traces = sorted(os.listdir(run / "eval_traces"))
    assert traces[0].startswith("final") and traces[-1].startswith("pretrained")
    with np.load(run / "eval_traces" / traces[0]) as d:
        assert len(d["success"]) == 2 and d["base_pose"].shape[1] == 3 and len(d["reachable"]) == len(d["selected"])
    tags = [json.loads(line)["tag"] for line in open(run / "eval.jsonl")]
    assert tags[0] == "pretrained" and tags[-1] == "final"
    assert len(os.listdir(run / "episodes")) == 2  # two 30-step episodes


def test_a_larger_budget_resumes_from_the_checkpoint(resumed):
    run, start, end = resumed
    assert start["env_steps"] == 60 and start["pretrain_updates"] == 3
    assert end["env_steps"] == 90 and end["updates"] > start["updates"]
    assert len(os.listdir(run / "episodes")) == 3


def test_eval_evaluates_the_latest_checkpoint(resumed, tmp_path):
    run = resumed[0]
    assert main(["eval", f"run={run}", "episodes=2", "figures=false"]) == 0
    latest = json.load(open(run / "eval_latest.json"))
    assert latest["env_steps"] == 90 and "success_rate" in latest
    assert main(["eval", f"run={tmp_path / 'nothing'}"]) == 2
    assert main(["eval", f"run={run}", "episodes=1", "tag=final"]) == 2
    assert main(["eval", f"run={run}", "episodes=0"]) == 2


def test_eval_with_imagined_selection_keeps_the_runs_own_evaluation(resumed):
    """Another selection rule under its own tag: the tag's traces carry the imagined arm values,
    and the run's own evaluation (eval_latest.json, eval traces) stays as it was."""
    run = resumed[0]
    before = (run / "eval_latest.json").read_text() if (run / "eval_latest.json").exists() else None
    assert main(["eval", f"run={run}", "episodes=1", "figures=false", "beh.select_rollouts=4", "tag=imagined"]) == 0
    after = (run / "eval_latest.json").read_text() if (run / "eval_latest.json").exists() else None
    assert after == before
    with np.load(run / "eval_traces" / "imagined_00000090.npz") as d:
        assert len(d["arm_value"]) == len(d["selected"]) and set(np.unique(d["arm_value"])) <= {-1.0, -0.25, 0.5, 1.25, 2.0}
        assert np.all(d["selected"] == (d["arm_value"] > 0))  # the arm exactly where the imagined value beats the base's 0
    assert json.load(open(run / "imagined_latest.json"))["episodes"] == 1
    # the same rollouts with the arm's modes (beh.select_greedy); the rule and the draws are logged
    assert main(["eval", f"run={run}", "episodes=1", "figures=false", "beh.select_rollouts=4", "beh.select_greedy=true",
                 "tag=imagined_greedy"]) == 0
    rows = [json.loads(line) for line in open(run / "eval.jsonl")]
    assert [(r["select_rollouts"], r["select_greedy"]) for r in rows if r["tag"].startswith("imagined")] == [(4, False), (4, True)]
    with np.load(run / "eval_traces" / "imagined_greedy_00000090.npz") as d:
        assert np.all(d["selected"] == (d["arm_value"] > 0))
    assert main(["eval", f"run={run}", "episodes=1", "beh.select_greedy=true"]) == 2  # without select_rollouts: refused


def test_eval_with_the_arm_latched(resumed):
    """The first arm selection held (beh.arm_latch): no base selection after an arm one, and the rule is logged."""
    run = resumed[0]
    assert main(["eval", f"run={run}", "episodes=2", "figures=false", "beh.arm_latch=true", "tag=latch"]) == 0
    with np.load(run / "eval_traces" / "latch_00000090.npz") as d:
        for e in range(2):
            sel = d["selected"][d["episode"] == e]
            assert not np.any(np.diff(sel) < 0)  # never arm -> base
    assert [r.get("arm_latch") for r in map(json.loads, open(run / "eval.jsonl")) if r["tag"] == "latch"] == [True]
    assert json.load(open(run / "latch_latest.json"))["arm_latch"] is True  # the summary a report reads says so too


def test_eval_with_sampling_levels_follows_each_episodes_seed(resumed):
    """Levels that sample in evaluation (Director's: the manager): each episode's draws follow its
    seed, so the same command gives the same traces; an unknown level is refused."""
    run = resumed[0]
    for tag in ("sampled", "sampled_again"):
        assert main(["eval", f"run={run}", "episodes=2", "figures=false", "beh.eval_sample=manager", f"tag={tag}"]) == 0
    with np.load(run / "eval_traces" / "sampled_00000090.npz") as a, \
            np.load(run / "eval_traces" / "sampled_again_00000090.npz") as b:
        assert all(np.array_equal(a[k], b[k]) for k in a.files)
    assert json.loads(next(line for line in open(run / "eval.jsonl") if '"sampled"' in line))["eval_sample"] == "manager"
    assert main(["eval", f"run={run}", "episodes=1", "beh.eval_sample=critic"]) == 2


def test_eval_uses_the_runs_resolved_values(resumed, tmp_path, demos):
    """A preset value changed since the run trained (here: its resolved file edited): eval uses the
    run's value and leaves its option files as they are (training would refuse it)."""
    import shutil
    run = tmp_path / "run"
    shutil.copytree(resumed[0], run)
    path = run / "worldmodel.json"
    saved, options = json.loads(path.read_text()), (run / "config.json").read_text()
    path.write_text(json.dumps({**saved, "reward_scale": 3.0}))
    assert loop.as_trained(str(run), _opts(tmp_path, demos, steps=90)).wm.reward_scale == 3.0
    assert any(d.startswith("wm.reward_scale=3.0 here") for d in loop.option_differences(str(run), _opts(tmp_path, demos)))
    assert main(["eval", f"run={run}", "episodes=1", "figures=false"]) == 0
    assert json.loads(path.read_text())["reward_scale"] == 3.0 and (run / "config.json").read_text() == options


@pytest.mark.parametrize("check", ["worker_inputs", "stuck_base", "forced_arm", "held_arm"])
def test_a_diagnostic_script_on_a_trained_run(resumed, check):
    globals()[f"_check_{check}_script"](str(resumed[0]))


def test_imagined_reachability_script_on_a_trained_run(resumed, tmp_path):
    _check_imagined_reachability_script(str(resumed[0]), tmp_path)


def test_wm_quality_on_a_trained_run(resumed, demos, tmp_path, capsys):
    """`mmdirector analyze wm-quality` on a training run: its world model after RL, on the run's demos."""
    from mmdirector.data.episodes import list_episodes, load_dataset
    run, _, end = resumed
    out = tmp_path / "quality.json"
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={demos}", f"out={out}"]) == 0
    assert f"{run} at 90 env steps: demos only P/R posterior" in capsys.readouterr().out
    quality = json.loads(out.read_text())
    probes = len(list_episodes(os.path.join(demos, "probes")))
    assert (quality["env_steps"], quality["updates"], quality["demos"]) == (90, end["updates"], 2)
    assert quality["probes"] == quality["near_miss"]["episodes"] == probes > 0
    successes = sum(int((ep["reward"] > 0.5).sum()) for ep in load_dataset(demos))
    assert quality["success_step_prediction"]["steps"] == quality["reward_demos_only"]["posterior"]["true_steps"] == successes


def _check_held_arm_script(run):
    """studies/tools/held_arm.py: the replay is the evaluated episode itself (the same selections and
    actions as its traces), with one row per arm decision; with the arm forced at every step, the
    probed replay plays the actions of an unprobed one from the same seed (the probe's draws stay
    apart), and each row carries a probability, the best one-step arm action by the goal
    similarity and every worker critic."""
    import torch
    from mmdirector.sim import actions
    from mmdirector.train.episodes import evaluation_episodes
    mod = load_script("held_arm")
    traces = os.path.join(run, "eval_traces", "eval_00000090.npz")
    (ep, rows), = mod.main(run, traces, [0]).values()
    assert len(rows) == int(np.sum(np.asarray(ep["trace"]["selected"]) == actions.ARM))
    with np.load(traces) as f:
        seed = int(f["seed"][0])
        first = f["episode"] == 0
        assert np.array_equal(ep["trace"]["action"], f["action"][first])
        assert np.array_equal(ep["trace"]["selected"], f["selected"][first])
    arm = torch.tensor([[0.0, 1.0]])

    def arm_only():  # a trainer whose selector always takes the arm: every step is probed
        tr = loop.trainer_on_copy(run)
        tr.agent.beh.choose_mask = lambda feat, *a: arm.expand(feat.shape[0], -1)
        return tr
    probed, plain = arm_only(), arm_only()
    probe = mod.Probe(probed.agent)
    ep, rows = mod.replay(probed, probe, seed)
    (unprobed,) = evaluation_episodes(plain.eval_env, plain.agent, [seed])
    assert len(rows) == len(ep["trace"]["action"]) > 1
    assert np.array_equal(unprobed["trace"]["action"], ep["trace"]["action"])  # the probe draws apart
    row = rows[0]
    assert 0.0 <= row["p_hold"] <= 1.0 and row["next_best"] >= row["next_hold"]
    assert actions.GROUP[actions.NAMES.index(row["best"])] == actions.ARM
    assert set(row["values"]) == set(probed.agent.beh.worker.scales)
    assert set(row["normed"]) == set(row["values"]) and "arm decisions" in mod.summary(0, ep, rows)
    with pytest.raises(SystemExit, match="no such traces file"):
        mod.main(run, traces + ".missing", [0])
    with pytest.raises(SystemExit, match="episode 99: .* has episodes 0-"):
        mod.main(run, traces, [99])


def _check_imagined_reachability_script(run, tmp_path):
    """studies/tools/imagined_reachability.py: the selector drives as in `mmdirector eval` (the same
    selections at the same start pose), and every step carries the imagined arm value."""
    out = str(tmp_path / "imagined.npz")
    t = load_script("imagined_reachability").main(run, 1, 4, out)
    assert len(t["value"]) == len(t["selected"]) == len(t["oracle"]) == len(t["distance"]) > 0
    assert len(t["value_greedy"]) == len(t["value"])
    for v in (t["value"], t["value_greedy"]):  # 4 rollouts: P in {0, 1/4, ..., 1}
        assert set(np.unique(v)) <= {-1.0, -0.25, 0.5, 1.25, 2.0}
    with np.load(out) as d, np.load(os.path.join(run, "eval_traces", "eval_00000090.npz")) as e:
        assert np.array_equal(d["arm_value_greedy"], t["value_greedy"])
        first = e["episode"] == 0
        assert np.array_equal(d["selected"], e["selected"][first]) and np.array_equal(d["action"], e["action"][first])


def _check_forced_arm_script(run):
    """studies/tools/forced_arm.py on the tiny run with an oracle that calls the goal reachable from the
    third step on: the base drives until then, the arm is forced from there, whatever the selector
    would choose, and the rows carry the selector's values and the imagined reachability."""
    import torch
    mod = load_script("forced_arm")
    tr = loop.trainer_on_copy(run)
    beh, env, masks = tr.agent.beh, tr.eval_env, []
    act, reset, step = beh.act, env.reset, env.step
    calls = {"n": 0}

    def counted_reset(*a, **k):
        calls["n"] = 0
        return reset(*a, **k)

    def counted_step(*a, **k):
        calls["n"] += 1
        return step(*a, **k)

    def recorded_act(feat, greedy, mask=None):
        masks.append(mask.tolist())
        return act(feat, greedy, mask)

    env.reset, env.step, beh.act = counted_reset, counted_step, recorded_act
    env.unwrapped.reachable = lambda pose: calls["n"] >= 2
    mod.trainer_on_copy = lambda src: tr
    (result,) = mod.main(run, episodes=1, reps=4)
    assert result["oracle_reachable_at"] == 2 and result["length"] == len(masks)
    assert masks[:2] == [[[1.0, 0.0]]] * 2 and all(m == [[0.0, 1.0]] for m in masks[2:])
    rows = {r["t"]: r for r in result["rows"]}
    assert {0, 2, 3} <= set(rows) and not rows[0]["oracle"] and rows[2]["oracle"] and rows[3]["oracle"]
    assert all(0.0 <= r["pi_arm"] <= 1.0 and 0.0 <= r["imagined_arm_reachable"] <= 1.0 for r in rows.values())
    assert all(np.isfinite([r["imagined_reward_max"], r["imagined_collision_max"]]).all() for r in rows.values())
    # the three numbers of the imagined arm rollouts, on rollouts with known predictions (4 rollouts):
    # largest rewards 0.5, 0.9, 0.75, 0.8 -> median 0.75 (torch's lower middle); largest collisions
    # 0.1, 0.4, 0.2, 0.35 -> 0.2; reachable (a reward > 0.7, no collision >= 0.3 up to the first
    # such reward, the default collision_until_success): the third, and the fourth, whose collision
    # comes one step after its success
    known = {"reward": torch.tensor([[0.1, 0.9, 0.2, 0.8], [0.5, 0.1, 0.75, 0.2], [0.0, 0.0, 0.0, 0.0]]),
             "collision": torch.tensor([[0.1, 0.4, 0.0, 0.0], [0.0, 0.0, 0.2, 0.35], [0.0, 0.0, 0.0, 0.0]])}
    beh.imagine = lambda wm, start, mask=None: known
    (result,) = mod.main(run, episodes=1, reps=4)
    assert {(r["imagined_reward_max"], r["imagined_collision_max"], r["imagined_arm_reachable"])
            for r in result["rows"]} == {(0.75, 0.2, 0.5)}
    assert torch.isfinite(torch.tensor([r["q_arm"] for r in rows.values()])).all()
    # studies/tools/collision_order.py on the same known rollouts: rollout 1 never succeeds; 2 collides at
    # its success step; 3 never collides; 4 collides one step after its success
    order = load_script("collision_order")
    order.trainer_on_copy = lambda src: tr
    rows = order.main(run, episodes=1, reps=4, steps=2)
    assert [r["t"] for r in rows] == [2, 3]
    assert rows[0] == {"episode": 0, "t": 2, "reward_hit": 0.75, "collision_by_success": 0.25,
                       "collision_only_after_success": 0.25, "no_collision": 0.25, "first_success_median": 0.0,
                       "first_collision_median": 0.0, "reachable_paper": 0.25, "reachable_until_success": 0.5}


def _check_stuck_base_script(run):
    """studies/tools/stuck_base.py on the tiny run with a selector forced to three arm steps, then the
    base: the end of the arm stage is found at the fourth decision, with the base policy's
    probabilities, the imagined arm reachability after 0-4 forced forward steps and the real
    outcomes."""
    import torch
    mod = load_script("stuck_base")
    tr = loop.trainer_on_copy(run)
    beh, env, calls = tr.agent.beh, tr.eval_env, {"n": 0}
    reset = env.reset

    def counted_reset(*a, **k):
        calls["n"] = 0
        return reset(*a, **k)

    def scheduled_act(feat, greedy, mask=None):  # arm for three decisions after each reset, then the base
        mask = torch.tensor([[0.0, 1.0] if calls["n"] < 3 else [1.0, 0.0]])
        calls["n"] += 1
        _, subgoal = beh.choose_subgoal(feat, mask, True)
        return beh.choose_action(feat, subgoal, mask, 0.0, True), mask, subgoal

    env.reset, beh.act = counted_reset, scheduled_act
    mod.trainer_on_copy = lambda src: tr
    (found,) = mod.main(run, episodes=1, reps=4)
    assert found["seed"] == 10_000_000 and sum(found["base_probs"].values()) == pytest.approx(1.0, abs=1e-4)
    assert set(found["base_probs"]) == {"base_hold", "forward", "backward", "yaw_left", "yaw_right"}
    assert len(found["imagined_after_forward"]) == 5 and all(0.0 <= p <= 1.0 for p in found["imagined_after_forward"])
    assert len(found["real_after_forward"]) == 5 and all(isinstance(r, bool) for r in found["real_after_forward"])


def _check_worker_inputs_script(run):
    """studies/tools/worker_inputs.py on the tiny run: one row per demo step with a known action, and a
    worker that always plays the demos' most common action agrees exactly where they play it."""
    import torch
    from mmdirector.sim import actions
    mod = load_script("worker_inputs")
    res = mod.main(run)
    tr = loop.trainer_on_copy(run)
    demos = tr.demos
    acts = np.concatenate([np.asarray(d["action"]).argmax(-1)[1:] for d in demos])
    arm = np.concatenate([np.asarray(d["mask"])[1:, 1] > 0.5 for d in demos])
    assert (res["rows"], res["arm_rows"]) == (len(acts), int(arm.sum())) and res["arm_rows"] > 0
    assert all(0.0 <= res[k][0] <= 1.0 for k in mod.KINDS) and res["reconstruction"] > 0
    common = int(np.bincount(acts).argmax())
    always = torch.nn.functional.one_hot(torch.tensor(common), actions.NUM_ACTIONS).float()
    tr.agent.beh.choose_action = lambda feat, *a: always.expand(feat.shape[0], -1)
    got = mod.agreement(tr.agent, demos)
    expected = ((acts == common).mean(), (acts[arm] == common).mean())
    assert 0 < expected[0] < 1 and got["raw"] == pytest.approx(expected) and got["stg2"] == pytest.approx(expected)


def test_a_scene_file_trains_and_its_run_keeps_the_scene(tmp_path):
    """`mmdirector train env=FILE` (docs/scenes.md) with a relative path: demos made in the scene,
    a run whose config.json holds the absolute path and whose scene.json is the file as trained,
    which the report's run reader takes once the file is gone; `mmdirector eval` evaluates it."""
    import shutil
    from mmdirector.experiments.runs import load_run
    scene = tmp_path / "my_scene.json"
    shutil.copyfile(os.path.join(os.path.dirname(__file__), "..", "examples", "scenes", "kitchen.json"), scene)
    run = tmp_path / "run"
    args = [f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in
            {**TINY, "env": os.path.relpath(scene), "demo_episodes": 1, "steps": 30, "eval_every": 30,
             "final_eval_episodes": 1, "figures": False, "run": run, "demos": tmp_path / "demos"}.items()]
    assert main(["train", *args]) == 0
    assert json.load(open(run / "config.json"))["env"] == str(scene)
    assert json.load(open(tmp_path / "demos" / "metadata.json"))["scene_file"] == str(scene)
    assert (run / "scene.json").read_text() == scene.read_text()
    assert main(["eval", f"run={run}", "episodes=1", "figures=false"]) == 0
    scene.unlink()
    got = load_run(str(tmp_path), str(run))
    assert (got.env, got.scene) == ("kitchen", str(run / "scene.json"))


def test_probes_join_the_online_replay_and_pretraining(tmp_path, demos):
    from mmdirector.demos.collect import DemoOptions, collect
    loop.Trainer(_opts(tmp_path / "first", demos, pretrain_updates=0, steps=0))  # the demos, generated once
    data = tmp_path / "probe_data"
    collect(DemoOptions(env="empty", episodes=1, probes=2, out=str(data), resolution=16, workers=1))
    probes = str(data / "probes")
    t = loop.Trainer(_opts(tmp_path, demos, probes=probes, steps=30))
    assert len(t.replay.online) == 2 and not t.replay.online[0]["reward"].any()  # no success in a probe
    batch = t._demo_batch()  # pre-training: demos and a share 1 - demo_share of probe rows, never imitated
    assert batch["is_demo"][:, 0].sum() == round(t.opts.demo_share * len(batch["is_demo"])) < len(batch["is_demo"])
    t.train()
    run = tmp_path / "run"
    assert sorted(os.listdir(run / "episodes")) == ["episode_000000.npz"]  # probes are not written as episodes
    again = loop.Trainer(_opts(tmp_path, demos, probes=probes, steps=30))  # resume: the probes join once
    assert len(again.replay.online) == 3 and again.counters["env_steps"] == 30
    assert not loop.Trainer(_opts(tmp_path / "dg", demos, agent="dg", probes=probes)).replay.online  # no experience
    with pytest.raises(ConfigError, match="option 'probes'"):
        loop.Trainer(_opts(tmp_path / "missing", demos, probes=str(tmp_path / "nothing")))
    other = tmp_path / "probes_24px"
    collect(DemoOptions(env="empty", episodes=1, probes=1, out=str(other), resolution=24, workers=1))
    with pytest.raises(ConfigError, match="option 'probes'.*24x24 images, the demonstrations 16x16"):
        loop.Trainer(_opts(tmp_path / "other", demos, probes=str(other / "probes")))


def _train_until_killed(trainer, monkeypatch, episode: int):
    """Train until a KeyboardInterrupt inside the episode-th episode played (evaluation or RL)."""
    from mmdirector.train import episodes
    calls = {"n": 0}
    real = episodes.run_episode

    def dying(*a, **k):
        calls["n"] += 1
        if calls["n"] == episode:
            raise KeyboardInterrupt
        return real(*a, **k)

    for module in (loop, episodes):  # the RL episodes (loop) and the evaluations' (evaluation_episodes)
        monkeypatch.setattr(module, "run_episode", dying)
    with pytest.raises(KeyboardInterrupt):
        trainer.train()
    for module in (loop, episodes):
        monkeypatch.setattr(module, "run_episode", real)


def test_kill_mid_run_resumes_from_the_last_checkpoint(tmp_path, demos, monkeypatch):
    t = loop.Trainer(_opts(tmp_path, demos, steps=90, checkpoint_minutes=0.0))  # checkpoint after every episode
    _train_until_killed(t, monkeypatch, 3)  # the pre-training evaluation, one RL episode, then a kill inside the second
    r = loop.Trainer(_opts(tmp_path, demos, steps=90, checkpoint_minutes=0.0))
    assert r.counters["env_steps"] == 30 and r.counters["episodes"] == 1
    assert len(r.replay.online) == 1
    r.train()
    assert r.counters["env_steps"] == 90


def test_a_kill_after_an_evaluation_leaves_one_row_per_step(tmp_path, demos, monkeypatch):
    """An evaluation made after the last checkpoint is made again on resume: the killed run's row
    and traces are dropped so the curve has one value per step; `mmdirector eval` of a run leaves
    its episodes and rows, and its own rows stay on resume."""
    kw = dict(steps=90, eval_every=30, checkpoint_minutes=1e6)  # checkpoints only after pre-training
    t = loop.Trainer(_opts(tmp_path, demos, **kw))
    _train_until_killed(t, monkeypatch, 4)  # pre-training evaluation, RL episode, periodic evaluation at 30, kill
    run = tmp_path / "run"
    rows = lambda: [json.loads(line) for line in open(run / "eval.jsonl")]
    assert [(r["tag"], r["env_steps"]) for r in rows()] == [("pretrained", 0), ("periodic", 30)]
    # `mmdirector eval` of the checkpoint, as while the run still trains, changes nothing of the run's
    episodes = sorted(os.listdir(run / "episodes"))
    assert main(["eval", f"run={run}", "episodes=1", "figures=false"]) == 0
    assert sorted(os.listdir(run / "episodes")) == episodes and len(rows()) == 3
    r = loop.Trainer(_opts(tmp_path, demos, **kw))
    assert r.counters["env_steps"] == 0
    assert [(x["tag"], x["env_steps"]) for x in rows()] == [("pretrained", 0), ("eval", 0)]
    assert "periodic_00000030.npz" not in os.listdir(run / "eval_traces")
    r.train()
    own = [(x["tag"], x["env_steps"]) for x in rows() if x["tag"] != "eval"]
    assert own == [("pretrained", 0), ("periodic", 30), ("periodic", 60), ("periodic", 90), ("final", 90)]
    steps = [json.loads(line)["step"] for line in open(run / "metrics.jsonl")]
    assert steps == sorted(steps)  # the killed run's lines after the checkpoint are gone


def test_a_kill_in_pretraining_leaves_one_line_per_update(tmp_path, demos, monkeypatch):
    """Pre-training logs at environment step 0: a resume drops the killed attempt's lines of the
    updates after its checkpoint, so every update's line appears once."""
    kw = dict(steps=30, pretrain_updates=6, log_every=1, checkpoint_minutes=1e6)
    t = loop.Trainer(_opts(tmp_path, demos, **kw))
    real = loop.Trainer.update

    def dying(self, pretrain):
        real(self, pretrain)
        if self.counters["updates"] == 2:
            self.save()  # the last checkpoint
        if self.counters["updates"] == 4:
            raise KeyboardInterrupt
    monkeypatch.setattr(loop.Trainer, "update", dying)
    with pytest.raises(KeyboardInterrupt):
        t.train()
    monkeypatch.setattr(loop.Trainer, "update", real)
    lines = lambda: [json.loads(line) for line in open(tmp_path / "run" / "metrics.jsonl")]
    assert [r["train/updates"] for r in lines()] == [1, 2, 3, 4]
    r = loop.Trainer(_opts(tmp_path, demos, **kw))
    assert r.counters["pretrain_updates"] == 2 and [x["train/updates"] for x in lines()] == [1, 2]
    r.train()
    updates = [x["train/updates"] for x in lines() if "train/updates" in x]
    assert updates == sorted(set(updates)) and updates[:6] == [1, 2, 3, 4, 5, 6]


def test_a_final_evaluation_made_again_leaves_one_final_row(tmp_path, demos):
    """A run killed after its last checkpoint but before final_eval.json (or simply run again)
    evaluates its final step once more; the earlier final row and trace give way to it."""
    kw = dict(steps=30, pretrain_updates=0, eval_every=30)
    loop.Trainer(_opts(tmp_path, demos, **kw)).train()
    (tmp_path / "run" / "final_eval.json").unlink()  # as if killed before it was written
    loop.Trainer(_opts(tmp_path, demos, **kw)).train()
    finals = [r for r in map(json.loads, open(tmp_path / "run" / "eval.jsonl")) if r["tag"] == "final"]
    assert [r["env_steps"] for r in finals] == [30]
    assert [f for f in os.listdir(tmp_path / "run" / "eval_traces") if f.startswith("final")] == ["final_00000030.npz"]
    rows = [r for r in map(json.loads, open(tmp_path / "run" / "metrics.jsonl")) if "eval/success_rate" in r]
    assert [(r["step"], r.get("tag")) for r in rows] == [(0, "pretrained"), (30, "periodic"), (30, "final")]


def test_a_smaller_steps_than_the_run_has_is_a_no_op(tmp_path, demos, monkeypatch, capsys):
    """An extended run rerun with its old, smaller steps= trains nothing and leaves its folder as it
    is (config.json keeps the larger budget, eval.jsonl one final row per budget); it says how far
    the run is and what its final evaluation was, exit 0. A smaller budget the run has not reached
    yet is trained on to."""
    kw = dict(pretrain_updates=0, eval_every=30)
    run = tmp_path / "run"
    loop.Trainer(_opts(tmp_path, demos, steps=30, **kw)).train()
    loop.Trainer(_opts(tmp_path, demos, steps=60, **kw)).train()  # extended
    files = ("config.json", "eval.jsonl", "metrics.jsonl", "final_eval.json", "checkpoint.pt", "episode_lengths.json")
    saved = {name: (run / name).read_bytes() for name in files}
    capsys.readouterr()
    assert main(["train", *(f"{k}={v}" for k, v in {**TINY, **kw, "steps": 30, "run": run, "demos": demos}.items())]) == 0
    out = capsys.readouterr().out
    assert f"train: {run} already has 60 env steps" in out and "trained for steps=60 (config.json); steps=30 leaves nothing to do" in out
    assert "Its final evaluation (final_eval.json, at 60 env steps" in out and "success_rate 0." in out
    assert {name: (run / name).read_bytes() for name in files} == saved
    assert [r["env_steps"] for r in map(json.loads, open(run / "eval.jsonl")) if r["tag"] == "final"] == [30, 60]
    (run / "final_eval.json").unlink()  # killed before it was written: to be finished with the run's own steps=
    assert loop.train_command(_opts(tmp_path, demos, steps=30, **kw)) == 0
    assert "no final evaluation yet: rerun with steps=60" in capsys.readouterr().out
    assert (run / "config.json").read_bytes() == saved["config.json"]
    # a budget cut before the run reached it: trained on to, and config.json says so
    other = tmp_path / "cut"
    t = loop.Trainer(_opts(other, demos, steps=90, checkpoint_minutes=0.0, **kw))
    _train_until_killed(t, monkeypatch, 4)  # pretrained evaluation, RL episode, evaluation at 30, kill in the next episode
    assert loop.train_command(_opts(other, demos, steps=60, checkpoint_minutes=0.0, **kw)) == 0
    assert json.load(open(other / "run" / "config.json"))["steps"] == 60
    assert json.load(open(other / "run" / "final_eval.json"))["env_steps"] == 60


def test_the_final_evaluation_is_drawn_once_in_its_own_tensorboard_run(tmp_path, demos):
    """TensorBoard: the final evaluation in the sub-run RUN/final (the main run holds the periodic
    one at that step), once even when it is made again."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    def steps(folder):
        acc = EventAccumulator(str(folder))
        acc.Reload()
        return [e.step for e in acc.Scalars("eval/success_rate")]
    kw = dict(steps=30, pretrain_updates=0, eval_every=30, tensorboard=True)
    loop.Trainer(_opts(tmp_path, demos, **kw)).train()
    (tmp_path / "run" / "final_eval.json").unlink()  # as if killed before it was written
    loop.Trainer(_opts(tmp_path, demos, **kw)).train()
    assert steps(tmp_path / "run") == [0, 30] and steps(tmp_path / "run" / "final") == [30]


def test_pre_training_is_drawn_over_its_updates_in_tensorboard(tmp_path, demos):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=3, tensorboard=True)).train()
    acc = EventAccumulator(str(tmp_path / "run" / "pretraining"))
    acc.Reload()
    assert [e.step for e in acc.Scalars("train/wm/loss")] == [1, 2, 3]  # not all at environment step 0


def test_a_pretrained_evaluation_made_again_is_drawn_once_in_tensorboard(tmp_path, demos, monkeypatch):
    """Killed after the pretrained evaluation was logged but before the checkpoint after it, a
    run evaluates again at step 0 on resume; TensorBoard's main run then holds that point once."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    kw = dict(steps=0, pretrain_updates=2, tensorboard=True)
    real = loop.Trainer.save

    def dying(self):
        if self.counters["next_eval"] > 0:  # the checkpoint after the pretrained evaluation
            raise KeyboardInterrupt
        real(self)
    monkeypatch.setattr(loop.Trainer, "save", dying)
    with pytest.raises(KeyboardInterrupt):
        loop.Trainer(_opts(tmp_path, demos, **kw)).train()
    monkeypatch.setattr(loop.Trainer, "save", real)
    loop.Trainer(_opts(tmp_path, demos, **kw)).train()
    acc = EventAccumulator(str(tmp_path / "run"))
    acc.Reload()
    assert [e.step for e in acc.Scalars("eval/success_rate")] == [0]  # the made-again pretrained one (the final: RUN/final)
    rows = [r for r in map(json.loads, open(tmp_path / "run" / "metrics.jsonl")) if "eval/success_rate" in r]
    assert [r.get("tag") for r in rows] == ["pretrained", "final"]


def test_resume_with_other_options_is_an_error(tmp_path, demos):
    loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0))
    with pytest.raises(ConfigError, match="seed"):
        loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0, seed=5))
    # a preset default that changed since the run started (here: its resolved file edited) is
    # named, not taken over silently
    path = tmp_path / "run" / "worldmodel.json"
    saved = json.loads(path.read_text())
    path.write_text(json.dumps({**saved, "reward_scale": 3.0}))
    with pytest.raises(ConfigError, match=r"wm.reward_scale=3.0 here, 1.0 now \(resolved, worldmodel.json\)"):
        loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0))
    path.write_text(json.dumps(saved))
    loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0, eval_every=7))  # execution keys may differ


def test_each_seed_starts_from_its_own_initial_weights(tmp_path, demos):
    def weights(name, seed):
        t = loop.Trainer(_opts(tmp_path / name, demos, steps=0, pretrain_updates=0, seed=seed))
        return torch.cat([p.detach().reshape(-1) for p in t.agent.wm.parameters()])
    first = weights("a", 0)
    assert torch.equal(first, weights("b", 0))  # a seed gives the same network every time
    assert not torch.equal(first, weights("c", 1))


def test_an_interrupted_demo_generation_is_made_again(tmp_path, demos, monkeypatch):
    loop.Trainer(_opts(tmp_path / "first", demos, pretrain_updates=0, steps=0))  # the demos, generated once
    monkeypatch.chdir(tmp_path)
    default = tmp_path / "data" / "demos" / "empty_16px"  # the folder train generates when no demos= is given
    default.mkdir(parents=True)
    os.symlink(os.path.join(demos, "episode_000000.npz"), default / "episode_000000.npz")  # 1 of 2, no metadata
    opts = _opts(tmp_path, "", pretrain_updates=0, steps=0)
    assert opts.demo_dir == "data/demos/empty_16px" and TrainOptions(preset="cpu").demo_dir == "data/demos/empty"
    assert loop.ensure_demos(opts, 16) == "data/demos/empty_16px"
    assert (default / "metadata.json").exists() and len(list(default.glob("episode_*.npz"))) == 2
    # a folder given as demos= is used as it is, metadata or not
    mine = tmp_path / "mine"
    mine.mkdir()
    os.symlink(os.path.join(demos, "episode_000000.npz"), mine / "episode_000000.npz")
    assert loop.ensure_demos(_opts(tmp_path, str(mine)), 16) == str(mine)
    assert not (mine / "metadata.json").exists()


def test_demos_of_another_resolution_are_refused_before_training(tmp_path, demos):
    """16 px demos (preset tiny) under a 32 px world model: a one-line error naming the folder,
    not a crash at the first RL batch."""
    loop.Trainer(_opts(tmp_path / "first", demos, pretrain_updates=0, steps=0))  # the demos, generated once
    with pytest.raises(ConfigError, match=r"holds 16x16 images; preset 'tiny' trains on 32x32.*resolution=32"):
        loop.Trainer(_opts(tmp_path / "second", demos, pretrain_updates=0, steps=0, wm=override(
            TrainOptions().wm, {"resolution": "32"})))
    assert main(["train", *[f"{k}={v}" for k, v in TINY.items()], f"run={tmp_path / 'third'}", f"demos={demos}",
                 "wm.resolution=32"]) == 2


def test_a_run_folder_held_by_another_trainer_is_refused(tmp_path, demos):
    import fcntl
    run = tmp_path / "run"
    run.mkdir()
    with open(run / ".train.lock", "w") as lock:  # another process trains in the folder
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(ConfigError, match=r"run: another `mmdirector train` is running in this folder"):
            loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0))
        assert not (run / "config.json").exists()  # refused before writing anything
    loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0))  # released: it starts


def test_a_run_made_before_a_preset_value_changed_keeps_its_value(tmp_path):
    """The cpu preset's goal autoencoder became Director's (goal_units etc.) and predictive
    reachability's collision window changed; a run folder of format 1 (no run.json) whose
    behavior.json predates those keys is read with the legacy values (eval, report, analyze), and
    setting them otherwise is named as a difference; train refuses to go on with it in one line."""
    import dataclasses
    from mmdirector import config
    from mmdirector.runfolder import FORMAT1_BEHAVIOR
    from mmdirector.train.options import (BehaviorOverrides, check_resumable, option_differences,
                                          resolve_behavior, run_format, with_format1_behavior, write_option_files)
    opts = TrainOptions(preset="cpu", run=str(tmp_path))
    assert resolve_behavior(opts).goal_units == 512  # the value for new runs
    old_beh = dataclasses.asdict(resolve_behavior(dataclasses.replace(opts, beh=BehaviorOverrides(**FORMAT1_BEHAVIOR))))
    config.save_json(opts, str(tmp_path / "config.json"))
    (tmp_path / "behavior.json").write_text(json.dumps({k: v for k, v in old_beh.items() if k not in FORMAT1_BEHAVIOR}))
    assert run_format(str(tmp_path)) == 1 and option_differences(str(tmp_path), opts) == []
    cfg = resolve_behavior(with_format1_behavior(str(tmp_path), opts))
    assert (cfg.goal_units, cfg.goal_layers, cfg.goal_kl_target) == (0, 0, 0.0)
    assert resolve_behavior(opts).collision_until_success and not cfg.collision_until_success  # the paper's rule
    other = dataclasses.replace(opts, beh=BehaviorOverrides(goal_units=512))
    assert any(d.startswith("beh.goal_units=0 here, 512 now") for d in option_differences(str(tmp_path), other))
    with pytest.raises(ConfigError, match=r"a run folder of format 1 \(no run.json; made before the run-folder format was "
                                          r"versioned, its behavior.json predates goal_units, goal_layers, goal_kl_target, "
                                          r"collision_until_success\): eval, report"):
        check_resumable(str(tmp_path))
    new = tmp_path / "new"
    new.mkdir()
    write_option_files(str(new), opts, with_format1_behavior(str(new), opts))  # a new run: today's values
    assert json.loads((new / "behavior.json").read_text())["collision_until_success"] is True
    assert run_format(str(new)) == 2
    check_resumable(str(new))
    assert with_format1_behavior(str(tmp_path / "none"), opts) is opts


def test_the_run_folder_format_is_written_read_and_a_newer_one_refused(tmp_path, demos, capsys):
    """run.json holds the format: a new run writes it, a format-1 folder is read but not resumed,
    and every command refuses a format newer than it knows, in one line."""
    from mmdirector.experiments.runs import load_run
    from mmdirector.runfolder import RUN_FORMAT, run_format
    from mmdirector.train.options import load_run_options
    opts = _opts(tmp_path, demos, steps=0, pretrain_updates=0)
    loop.Trainer(opts)
    run = tmp_path / "run"
    assert json.loads((run / "run.json").read_text())["format"] == RUN_FORMAT == 2
    from mmdirector.runfolder import code_versions
    loop.Trainer(opts)  # a resume adds its start to run.json's "code"
    starts = json.loads((run / "run.json").read_text())["code"]
    assert len(starts) == 2 and starts[0]["version"] and code_versions(str(run)) == list(dict.fromkeys(
        s["version"] for s in starts))
    (run / "checkpoint.pt").write_bytes(b"")  # the folder has trained before (only its existence counts here)
    (run / "run.json").unlink()  # a folder trained before run.json kept the code versions
    from mmdirector.runfolder import write_run_format
    write_run_format(str(run))  # its next start comes after an unrecorded one
    assert code_versions(str(run))[0] == "unrecorded"
    (run / "run.json").unlink()
    (run / "checkpoint.pt").unlink()
    with pytest.raises(ConfigError, match=r"a run folder of format 1 \(no run.json; made before the run-folder format "
                                          r"was versioned\): eval, report and analyze read it, train does not go on"):
        loop.Trainer(opts)  # format 1, even one that lacks no key: train refuses it in one line
    assert run_format(str(run)) == 1 and load_run_options(str(run)).seed == opts.seed  # still read
    write_run_format(str(run))
    assert run_format(str(run)) == 2
    (run / "run.json").write_text(json.dumps({"format": RUN_FORMAT + 1}))
    message = f"run-folder format {RUN_FORMAT + 1} is newer than this mmdirector's ({RUN_FORMAT})"
    for call in (lambda: loop.Trainer(opts), lambda: load_run_options(str(run))):
        with pytest.raises(ConfigError, match=re.escape(message)):
            call()
    skipped = []
    assert load_run(str(tmp_path), str(run), skipped=skipped) is None and message in skipped[0][1]
    capsys.readouterr()
    assert main(["eval", f"run={run}", "episodes=1"]) == 2
    assert message in capsys.readouterr().err
    (run / "run.json").write_text("{")
    with pytest.raises(ConfigError, match="run.json: unreadable run-folder format file"):
        run_format(str(run))


def test_unknown_and_ill_typed_options_are_named():
    with pytest.raises(ConfigError, match="'stepz'"):
        override(TrainOptions(), {"stepz": "1"})
    with pytest.raises(ConfigError, match="'steps'"):
        override(TrainOptions(), {"steps": "many"})
    with pytest.raises(ConfigError, match="'beh.horizon'"):
        override(TrainOptions(), {"beh.horizon": "1.5"})
    with pytest.raises(ConfigError, match="unknown agent"):
        override(TrainOptions(), {"agent": "dreamer9"}).validate()
    with pytest.raises(ConfigError, match="option 'final_eval_episodes' must be >= 1, got 0"):
        override(TrainOptions(), {"final_eval_episodes": "0"}).validate()  # not a crash after the whole training
    assert main(["train", "stepz=3"]) == 2


def test_de_trains_without_stage_goals(tmp_path, demos):
    """de (demos as experience, not as goals): the loop never computes stg1 / stg2, so they stay
    zero; mmdirector's are the demos' stage ends."""
    for agent, computed in (("de", False), ("mmdirector", True)):
        t = loop.Trainer(_opts(tmp_path / agent, demos, agent=agent, steps=30, pretrain_updates=2))
        t.train()
        stg = torch.cat([t.agent.beh.stg1, t.agent.beh.stg2])
        assert bool(stg.abs().sum() > 0) == computed, agent


def test_bad_seed_threads_device_and_checkpoint_minutes_are_refused_before_the_run_folder(tmp_path, capsys):
    """Each a one-line error (exit 2) naming the option, before the run folder is made (a negative
    seed crashed numpy after a partial run folder had been written)."""
    for arg, named in (("seed=-1", "option 'seed' must be a whole number >= 0, got -1"),
                       ("threads=-1", "option 'threads' must be >= 0"),
                       ("device=tpu", "option 'device': unknown device 'tpu'"),
                       ("checkpoint_minutes=-1", "option 'checkpoint_minutes' must be >= 0"),
                       ("checkpoint_minutes=nan", "option 'checkpoint_minutes' must be >= 0")):
        assert main(["train", "preset=tiny", f"run={tmp_path / 'run'}", arg]) == 2, arg
        err = capsys.readouterr().err
        assert named in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "run").exists()
    for arg in ("seed=-1", "threads=-1", "device=tpu"):
        assert main(["pretrain", "preset=tiny", f"run={tmp_path / 'pre'}", arg]) == 2, arg
    assert main(["eval", f"run={tmp_path / 'run'}", "threads=-1"]) == 2


def test_a_folder_option_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    file = tmp_path / "a_file"
    file.write_text("x")
    for cmd, key in (("train", "run"), ("train", "demos"), ("demos", "out"), ("pretrain", "run"), ("render", "out"),
                     ("report", "out")):
        for value, says in ((file, "is a file, not a folder"), (file / "sub", f"lies under the file {file}")):
            assert main([cmd, f"{key}={value}"]) == 2, (cmd, key)
            err = capsys.readouterr().err
            assert err.startswith(f"mmdirector {cmd}: option {key!r}: {value} {says}"), err


def test_a_damaged_episode_or_checkpoint_is_a_one_line_error_naming_it(tmp_path, demos, capsys):
    import shutil
    loop.Trainer(_opts(tmp_path / "first", demos, pretrain_updates=0, steps=0)).save()  # the demos, a checkpoint
    first = tmp_path / "first" / "run"
    bad = tmp_path / "bad_demos"
    shutil.copytree(demos, bad)
    (bad / "episode_000009.npz").write_bytes(b"not an episode")
    args = [f"{k}={v}" for k, v in TINY.items()]
    assert main(["train", *args, f"run={tmp_path / 'run'}", f"demos={bad}"]) == 2
    err = capsys.readouterr().err
    assert f"{bad / 'episode_000009.npz'}: unreadable or truncated episode file" in err and "Traceback" not in err
    assert main(["pretrain", "preset=tiny", "threads=1", "tensorboard=false", "steps=1", f"demos={bad}",
                 "probes=none", "holdout=0", f"run={tmp_path / 'pre'}"]) == 2
    assert "episode_000009.npz: unreadable or truncated episode file" in capsys.readouterr().err
    # eval of a run with a valid checkpoint says nothing of resuming; a damaged one is named
    assert main(["eval", f"run={first}", "episodes=1", "figures=false"]) == 0
    assert "train: resumed" not in capsys.readouterr().out
    (first / "checkpoint.pt").write_bytes(b"garbage")
    assert main(["eval", f"run={first}", "episodes=1", "figures=false"]) == 2
    err = capsys.readouterr().err
    assert f"{first / 'checkpoint.pt'}: corrupted or unreadable checkpoint" in err and "Traceback" not in err


def test_an_unreadable_eval_row_is_not_dropped_on_resume_without_a_word(tmp_path, demos, capsys):
    loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0))
    path = tmp_path / "run" / "eval.jsonl"
    path.write_text('{"env_steps": 0, "tag": "eval", "success_rate": 0.5}\n{"env_steps": 6\n'
                    '{"env_steps": 0, "tag": "eval", "success_rate": null}\n')
    capsys.readouterr()
    loop.Trainer(_opts(tmp_path, demos, steps=0, pretrain_updates=0))  # resumes: prunes eval.jsonl
    out = capsys.readouterr().out
    assert f"note: {path} line 2 is not a readable row" in out and "eval.jsonl.unreadable" in out
    assert (tmp_path / "run" / "eval.jsonl.unreadable").read_text() == '{"env_steps": 6\n'
    assert [json.loads(r)["success_rate"] for r in path.read_text().splitlines()] == [0.5, None]


def test_threads_0_shares_the_cores_with_the_other_runs(tmp_path):
    from mmdirector import cores
    assert cores.is_run(["/v/bin/python", "/v/bin/mmdirector", "train", "env=empty"])
    assert cores.is_run(["python", "-m", "mmdirector.experiments.runners", "3668", "train", "seed=0"])  # a sweep's run
    assert cores.is_run(["python", "-m", "mmdirector", "eval", "run=x"])
    assert not cores.is_run(["/v/bin/mmdirector", "report", "dir=x"]) and not cores.is_run(["python", "train.py"])
    for pid, argv in (("101", ["/v/bin/mmdirector", "train"]), ("102", ["vim", "train"]), ("103", ["/v/bin/mmdirector", "sweep"]),
                      ("104", ["/v/bin/mmdirector", "train"]), ("105", ["/v/bin/mmdirector", "eval"])):
        (tmp_path / pid).mkdir()
        (tmp_path / pid / "cmdline").write_bytes(b"\0".join(a.encode() for a in argv) + b"\0")
    (tmp_path / "104" / "stat").write_text("104 (mmdir (x)) T 1 104 104 0 -1\n")  # stopped: holds no core
    (tmp_path / "105" / "stat").write_text("105 (mmdirector) S 1 105 105 0 -1\n")  # sleeping: counts
    (tmp_path / "106").mkdir()
    (tmp_path / "106" / "cmdline").write_bytes(b"/v/bin/mmdirector\0train\0")
    (tmp_path / "106" / "stat").write_text("106 (mmdirector) Z 1 106 106 0 -1\n")  # a zombie: holds no core
    (tmp_path / "self").mkdir()
    assert cores.other_runs(str(tmp_path)) == [101, 105]
    n = len(os.sched_getaffinity(0))
    assert cores.auto_threads(0) == (n, "")
    threads, note = cores.auto_threads(1)
    assert threads == max(1, n // 2) and "1 other mmdirector run" in note and f"threads={threads}" in note


def test_the_tuned_allocator_reuses_freed_large_blocks():
    """keep_freed_memory: a 64 MB block allocated, touched and freed over and over costs fresh
    (zero-filled) pages every time with glibc's default malloc, and none after the first with the
    tuned one; MMDIRECTOR_ALLOCATOR=system or glibc's own variables leave it as it is."""
    import platform
    import subprocess
    import sys
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        pytest.skip("glibc's malloc only")
    code = ("import resource, numpy as np\nfrom mmdirector.cores import keep_freed_memory\n"
            "tuned = keep_freed_memory()\nnp.ones(1 << 23)\nbefore = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
            "for _ in range(5):\n    np.ones(1 << 23)\n"  # 8M float64 = 64 MB, freed at once
            "print(tuned, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)\n")
    faults = {}
    for name, env in (("tuned", {}), ("system", {"MMDIRECTOR_ALLOCATOR": "system"}),
                      ("glibc's own", {"MALLOC_MMAP_THRESHOLD_": str(1 << 20)})):
        base = {k: v for k, v in os.environ.items() if k not in ("MMDIRECTOR_ALLOCATOR", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")}
        out = subprocess.run([sys.executable, "-c", code], env={**base, **env}, capture_output=True, text=True, check=True)
        flag, n = out.stdout.split()
        faults[name] = (flag, int(n))
    # (a fault per page, or per 2 MB huge page where numpy asks the kernel for them: at least one per allocation)
    assert faults["system"][0] == "False" and faults["system"][1] >= 5, faults
    assert faults["tuned"][0] == "True" and faults["tuned"][1] * 10 < faults["system"][1], faults
    assert faults["glibc's own"][0] == "False", faults


def test_threads_0_follows_the_other_runs_as_they_come_and_go(monkeypatch):
    """A run that started alone gives up cores when another starts beside it, and takes them back
    when it ends; each change is said once, and checks come at most every `every` seconds."""
    from mmdirector import cores
    before = torch.get_num_threads()
    others = {"n": 0}
    monkeypatch.setattr(cores, "auto_threads", lambda o=None: (2 if others["n"] == 0 else 1,
                                                                "" if others["n"] == 0 else "1 other mmdirector run"))
    said = []
    try:
        shared = cores.SharedThreads(every=0.0, say=said.append)
        assert torch.get_num_threads() == 2 and said == []
        others["n"] = 1
        shared.check()
        assert torch.get_num_threads() == 1 and said == ["train: note: now 1 torch thread(s): 1 other mmdirector run"]
        shared.check()
        assert len(said) == 1  # no change, nothing said
        others["n"] = 0
        shared.check()
        assert torch.get_num_threads() == 2 and said[-1].endswith("no other mmdirector run on this machine any more")
        slow = cores.SharedThreads(every=3600.0, say=said.append)
        others["n"] = 1
        slow.check()
        assert torch.get_num_threads() == 2  # not yet due
    finally:
        torch.set_num_threads(before)


def test_evaluation_looks_at_the_threads_share_before_each_episode():
    """`mmdirector eval` makes no updates, so the share of threads=0 is looked at per episode."""
    import types
    from mmdirector.train.loop import Trainer
    checks = []
    host = types.SimpleNamespace(shared_threads=types.SimpleNamespace(check=lambda: checks.append(1)))
    seeds = Trainer._threads_checked(host, iter([7, 8, 9]))
    assert next(seeds) == 7 and len(checks) == 1
    assert list(seeds) == [8, 9] and len(checks) == 3
    assert list(Trainer._threads_checked(types.SimpleNamespace(shared_threads=None), [1, 2])) == [1, 2]


def test_an_evaluation_with_shared_threads_looks_before_each_of_its_episodes(resumed, monkeypatch):
    """Trainer.evaluate itself (what `mmdirector eval` runs) with threads=0: one look per episode."""
    import dataclasses
    from mmdirector import cores
    from mmdirector.train.options import as_trained, load_run_options
    run = str(resumed[0])
    checks = []
    monkeypatch.setattr(cores.SharedThreads, "check", lambda self: checks.append(1))
    before = torch.get_num_threads()
    try:
        t = loop.Trainer(as_trained(run, dataclasses.replace(load_run_options(run), run=run, threads=0, figures=False)),
                         evaluation=True)
        assert isinstance(t.shared_threads, cores.SharedThreads)
        t.evaluate(3, "threads")
    finally:
        torch.set_num_threads(before)
    assert len(checks) == 3


def test_demos_of_another_scene_are_refused_naming_the_key(tmp_path, demos):
    """Empty's demos (no laser) for ObstacleBase (32 rays): a one-line error naming the folder and
    the key, before pre-training."""
    loop.Trainer(_opts(tmp_path / "first", demos, pretrain_updates=0, steps=0))  # the demos, generated once
    with pytest.raises(ConfigError, match=r"option 'demos': .* has rays of shape \(0,\), this run needs \(32,\)"):
        loop.Trainer(_opts(tmp_path / "second", demos, env="obstacle_base", pretrain_updates=0, steps=0))


@pytest.mark.filterwarnings("ignore:wm.amp=true on a CPU")
def test_wm_amp_auto_is_chosen_once_per_run_and_kept_on_resume(tmp_path, demos, monkeypatch, capsys):
    """wm.amp=auto: bf16 where oneDNN has bf16 kernels (or CUDA), fp32 elsewhere, resolved when
    the run is created and stored in worldmodel.json; a resume on a machine that would choose
    otherwise keeps the stored choice and says so; a folder written when amp was a JSON boolean
    reads as its word, with no difference named."""
    from mmdirector.train.options import option_differences, run_wm_config
    from mmdirector.worldmodel import model
    from mmdirector.worldmodel.presets import resolve
    assert model.amp_on("auto", "cuda") and not model.amp_on("auto", "meta")
    assert model.amp_on("true", "cpu") and model.amp_on(True, "cpu") and not model.amp_on("false", "cuda")
    with pytest.raises(ConfigError, match="option 'wm.amp' must be one of true, false, auto, got 'maybe'"):
        resolve("tiny", override(TrainOptions(**TINY), {"wm.amp": "maybe"}).wm)
    for fast in (True, False):
        monkeypatch.setattr(model, "cpu_has_fast_bf16", lambda fast=fast: fast)
        opts = override(_opts(tmp_path / str(fast), demos, steps=0, pretrain_updates=0), {"wm.amp": "auto"})
        trainer = loop.Trainer(opts)
        word = "true" if fast else "false"
        assert json.loads((tmp_path / str(fast) / "run" / "worldmodel.json").read_text())["amp"] == word
        assert trainer.agent.wm.amp is fast and trainer.wm_cfg.amp == word
        monkeypatch.setattr(model, "cpu_has_fast_bf16", lambda fast=fast: not fast)  # the other CPU kind
        capsys.readouterr()
        again = loop.Trainer(opts)
        assert again.agent.wm.amp is fast  # the stored choice, not this machine's
        assert f"wm.amp=auto chose {word} when" in capsys.readouterr().out
        assert option_differences(opts.run_dir, opts) == []
    run = tmp_path / "True" / "run"
    for given, same in (("true", True), ("false", False)):  # compared by what they resolve to, not as given
        other = override(_opts(tmp_path / "True", demos, steps=0, pretrain_updates=0), {"wm.amp": given})
        assert (option_differences(str(run), other) == []) is same
    path = run / "worldmodel.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), "amp": True}))  # as older folders hold it
    opts = override(_opts(tmp_path / "True", demos, steps=0, pretrain_updates=0), {"wm.amp": "auto"})
    assert option_differences(str(run), opts) == [] and run_wm_config(str(run), opts, "cpu").amp == "true"
