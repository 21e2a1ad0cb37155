"""Every named agent configuration builds, trains a few updates on a batch and acts."""
import dataclasses

import numpy as np
import pytest
import torch

import mmdirector
from mmdirector.agent import Agent
from mmdirector.behavior.actor_critic import ActorCritic, SplitActorCritic
from mmdirector.config import ConfigError
from mmdirector.sim import actions
from mmdirector.train.options import TrainOptions, resolve_behavior
from mmdirector.train.configuration import VARIANTS, get_variant
from mmdirector.worldmodel.presets import resolve


def synthetic_batch(cfg, num_rays, rng):
    """A replay-shaped batch (B, T, ...) of two demo-like episode segments per row."""
    B, T, R = cfg.batch_size, cfg.seq_len, cfg.resolution
    idx = rng.integers(0, actions.NUM_ACTIONS, (B, T))
    first = np.zeros((B, T), bool)
    first[:, 0] = first[:, T // 2] = True
    act = np.eye(actions.NUM_ACTIONS, dtype=np.float32)[idx] * ~first[..., None]
    mask = np.eye(2, dtype=np.float32)[actions.GROUP[idx]] * ~first[..., None]
    return {"image": rng.integers(0, 255, (B, T, R, R, 3), dtype=np.uint8),
            "depth": rng.integers(0, 255, (B, T, R, R, 1), dtype=np.uint8),
            "proprio": rng.standard_normal((B, T, 3 + actions.NUM_ACTIONS)).astype(np.float32),
            "rays": rng.random((B, T, num_rays)).astype(np.float32), "action": act, "mask": mask,
            "reward": (rng.random((B, T)) < 0.1).astype(np.float32), "collision": np.zeros((B, T), np.float32),
            "is_first": first, "is_last": np.zeros((B, T), bool), "is_terminal": np.zeros((B, T), bool),
            "is_demo": np.ones((B, T), bool)}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_configuration_trains_and_acts(name):
    torch.manual_seed(0)
    env_name = "obstacle_base"  # the scene with a per-environment protocol
    opts = TrainOptions(env=env_name, agent=name, preset="tiny")
    beh = resolve_behavior(opts)
    wm = resolve("tiny")
    env = mmdirector.make_env(env_name, resolution=wm.resolution)
    agent = Agent(wm, beh, env.num_rays)
    rng = np.random.default_rng(0)
    for _ in range(2):
        metrics = agent.train_step(synthetic_batch(wm, env.num_rays, rng))
    assert all(np.isfinite(v) for v in metrics.values() if isinstance(v, float)), metrics
    split = isinstance(agent.beh.worker, SplitActorCritic)
    assert split == beh.separate_networks
    assert any(k in metrics for k in ("worker/critic_loss", "worker/base_critic_loss", "worker/arm_critic_loss"))
    assert ("selector/q_arm" in metrics) == beh.selector
    assert any(k.startswith("manager/") for k in metrics) == beh.manager
    if beh.worker_imitation:
        assert any("imitation_loss" in k for k in metrics if k.startswith("worker/"))
    if beh.manager_imitation and beh.manager:
        assert any("imitation_loss" in k for k in metrics if k.startswith("manager/"))
    if beh.manager:  # the manager's second reward: exploration (explore, de, no) or progress to its stage goal
        other = "progress" if beh.manager_reward == "explore" else "explore"
        keys = [k for k in metrics if k.startswith("manager/")]  # (split networks: manager/base_..., manager/arm_...)
        assert any(k.endswith(f"{beh.manager_reward}_reward") for k in keys)
        assert not any(k.endswith(f"{other}_reward") for k in keys)
    critics = [m for m in agent.beh.modules() if isinstance(m, ActorCritic)]  # the *_relaxed variants' -0.01
    assert critics and all(m.scales["collision"] == beh.collision_coef for m in critics)
    assert beh.collision_coef == (-0.01 if name.endswith("_relaxed") else -0.1)
    obs, _ = env.reset(seed=0)
    carry = None
    for t in range(3):
        a, carry, out = agent.act(obs, carry, t == 0, greedy=t == 2)
        assert 0 <= a < actions.NUM_ACTIONS
        if beh.selector:  # the worker only emits the selected embodiment's actions
            assert actions.GROUP[a] == int(np.argmax(out["mask"]))
        obs = env.step(a)[0]
    env.close()


def test_variant_settings_follow_the_paper():
    assert get_variant("director")["behavior"] == {"selector": False}
    assert get_variant("dreamerv2")["behavior"] == {"selector": False, "manager": False}
    assert not get_variant("dg")["experience"] and not get_variant("no")["experience"]
    assert get_variant("mmdirector", "obstacle_base")["behavior"]["manager_imitation"] > 0
    assert "manager_imitation" not in get_variant("dreamerv2", "obstacle_base")["behavior"]
    beh = resolve_behavior(TrainOptions(agent="modified", preset="tiny"))
    assert beh.separate_networks and beh.stage_goal_by_selection and beh.worker_imitation > 0
    wm = resolve("tiny")
    agent = Agent(wm, beh, 0)
    assert isinstance(agent.beh.worker, SplitActorCritic) and isinstance(agent.beh.manager, SplitActorCritic)
    # the modified manager aims at stg1 while the base is selected and at stg2 for the arm
    agent.beh.stg1.fill_(1.0)
    agent.beh.stg2.fill_(2.0)
    goals = agent.beh.manager_goal(torch.tensor([[1.0, 0.0], [0.0, 1.0]]))
    assert torch.all(goals[0] == 1.0) and torch.all(goals[1] == 2.0)


@pytest.mark.parametrize("on", ["arm", "all"])
def test_worker_imitation_rows_follow_worker_imitation_on(on):
    """arm: only the demos' arm actions are imitated (the paper's modified model); all: base too.
    With separate base / arm worker networks the per-part imitation metrics show which rows."""
    torch.manual_seed(0)
    opts = TrainOptions(env="empty", agent="modified", preset="tiny")
    beh = dataclasses.replace(resolve_behavior(opts), worker_imitation_on=on)
    wm = resolve("tiny")
    env = mmdirector.make_env("empty", resolution=wm.resolution)
    agent = Agent(wm, beh, env.num_rays)
    metrics = agent.train_step(synthetic_batch(wm, env.num_rays, np.random.default_rng(0)))
    assert "worker/arm_imitation_loss" in metrics
    assert ("worker/base_imitation_loss" in metrics) == (on == "all")


def test_worker_imitation_skips_perturbed_demo_steps():
    """is_expert false (a perturbation of `mmdirector demos arm_noise`): the worker does not imitate
    those steps; the manager still imitates the states they lead to."""
    torch.manual_seed(0)
    beh = resolve_behavior(TrainOptions(env="obstacle_base", agent="mmdirector", preset="cpu"))
    beh = dataclasses.replace(beh, units=32, layers=1, goal_units=32, goal_layers=1)
    wm = resolve("tiny")
    env = mmdirector.make_env("empty", resolution=wm.resolution)
    agent = Agent(wm, beh, env.num_rays)
    batch = synthetic_batch(wm, env.num_rays, np.random.default_rng(0))
    metrics = agent.train_step({**batch, "is_expert": np.ones_like(batch["is_demo"])})
    assert "worker/imitation_loss" in metrics and "manager/imitation_loss" in metrics
    metrics = agent.train_step({**batch, "is_expert": np.zeros_like(batch["is_demo"])})
    assert "worker/imitation_loss" not in metrics and "manager/imitation_loss" in metrics


def test_worker_imitation_on_is_validated():
    from mmdirector.behavior.config import BehaviorConfig
    from mmdirector.config import ConfigError
    with pytest.raises(ConfigError, match="worker_imitation_on"):
        BehaviorConfig(worker_imitation_on="base").validate()


@pytest.mark.parametrize("name", ["mmdirector", "director", "dreamerv2", "flat"])
def test_imitation_uses_the_inputs_the_policies_act_on(name, monkeypatch):
    """The worker imitates the demos from the inputs it gets in the environment: the demo's
    embodiment as mask only with a selector (all ones without), stg2 as goal without a manager,
    and with a manager a decoded goal code (acting, the worker never sees a raw deter state)."""
    torch.manual_seed(0)
    opts = TrainOptions(env="empty", agent=name, preset="tiny")
    beh = dataclasses.replace(resolve_behavior(opts), worker_imitation=1.0, worker_imitation_on="all")
    wm = resolve("tiny")
    env = mmdirector.make_env("empty", resolution=wm.resolution)
    agent = Agent(wm, beh, env.num_rays)
    agent.beh.stg2.normal_()
    seen = []
    imitate = agent.beh.worker.imitate
    monkeypatch.setattr(agent.beh.worker, "imitate", lambda inp, *a, **k: seen.append(inp) or imitate(inp, *a, **k))
    decoded = []
    decode = agent.beh.goal_ae.decode
    monkeypatch.setattr(agent.beh.goal_ae, "decode", lambda code: decoded.append(out := decode(code)) or out)
    agent.train_step(synthetic_batch(wm, env.num_rays, np.random.default_rng(0)))
    (inp,) = seen
    D = agent.beh.stg2.shape[-1]
    mask, goal = inp[:, -2:], inp[:, -2 - D:-2]
    if beh.selector:  # one-hot: the demo's embodiment, as the selector would choose it
        assert torch.all(mask.sum(-1) == 1) and 0 < mask[:, 1].sum() < len(mask)
    else:
        assert torch.all(mask == 1)
    assert torch.allclose(goal, agent.beh.stg2.expand_as(goal)) == (not beh.manager)
    if beh.manager:  # every goal row is an output of the goal decoder
        outputs = torch.cat([d.detach().reshape(-1, D) for d in decoded])
        assert torch.cdist(goal.detach(), outputs, compute_mode="donot_use_mm_for_euclid_dist").min(-1).values.max() < 1e-5
    env.close()


@pytest.mark.parametrize("threshold, arm", [(-1e9, True), (1e9, False)])
def test_select_rollouts_chooses_by_imagined_reachability(threshold, arm):
    """beh.select_rollouts = N: the embodiment follows N imagined arm rollouts, not the selector's
    policy: every rollout reachable (a reward threshold below any prediction) -> the arm, with the
    mean reachability reward 2; none reachable -> the base, -1."""
    torch.manual_seed(0)
    beh = dataclasses.replace(resolve_behavior(TrainOptions(env="empty", preset="tiny")), select_rollouts=3,
                              reward_threshold=threshold, collision_threshold=1e9)
    wm = resolve("tiny")
    env = mmdirector.make_env("empty", resolution=wm.resolution)
    agent = Agent(wm, beh, env.num_rays)
    obs, _ = env.reset(seed=0)
    carry = None
    for t in range(3):
        a, carry, out = agent.act(obs, carry, t == 0, greedy=True)
        assert out["arm_value"] == (2.0 if arm else -1.0)
        assert int(np.argmax(out["mask"])) == int(arm) == actions.GROUP[a]
        obs = env.step(a)[0]
    env.close()
    with pytest.raises(ConfigError, match="select_rollouts"):
        dataclasses.replace(beh, select_rollouts=-1).validate()
    with pytest.raises(ConfigError, match="select_greedy.*select_rollouts"):
        dataclasses.replace(beh, select_rollouts=0, select_greedy=True).validate()
    with pytest.raises(ConfigError, match="select_rollouts.*no selector"):
        dataclasses.replace(resolve_behavior(TrainOptions(agent="director", preset="tiny")), select_rollouts=3).validate()


def test_select_greedy_imagines_the_arm_with_the_modes(monkeypatch):
    """beh.select_greedy: the imagined arm rollouts of select_rollouts take the manager's and the
    worker's modes (no epsilon), as the arm acts in evaluation; without it they are drawn as in training."""
    beh = dataclasses.replace(resolve_behavior(TrainOptions(env="empty", preset="tiny")), select_rollouts=8)
    wm = resolve("tiny")
    env = mmdirector.make_env("empty", resolution=wm.resolution)
    obs, _ = env.reset(seed=0)
    for greedy in (False, True):
        torch.manual_seed(0)
        agent = Agent(wm, dataclasses.replace(beh, select_greedy=greedy), env.num_rays)
        first = []
        imagine = agent.beh.imagine
        monkeypatch.setattr(agent.beh, "imagine", lambda *a, **k: first.append((out := imagine(*a, **k))["action"][0].argmax(-1)) or out)
        agent.act(obs, None, True, greedy=True)
        (actions_0,) = first
        assert (len(torch.unique(actions_0)) == 1) == greedy  # 8 rollouts from one state: one first action iff greedy
    env.close()


def test_eval_sample_names_the_levels_that_sample_in_greedy_acting():
    """beh.eval_sample: in greedy (evaluation) acting every level takes its mode, so repeated calls
    on one state agree; a level named by eval_sample draws instead (Director's evaluation samples
    the manager's skill), the others still take their mode; an unknown level is refused by name."""
    wm = resolve("tiny")
    base = resolve_behavior(TrainOptions(env="empty", preset="tiny"))
    feat = torch.randn(64, Agent(wm, base, 4).wm.rssm.feat_dim)

    def act(eval_sample, greedy=True):
        torch.manual_seed(0)
        agent = Agent(wm, dataclasses.replace(base, eval_sample=eval_sample), 4)
        torch.manual_seed(1)
        return [agent.beh.act(feat, greedy) for _ in range(2)]

    (a1, m1, g1), (a2, m2, g2) = act("")
    assert torch.equal(a1, a2) and torch.equal(m1, m2) and torch.equal(g1, g2)
    (a1, m1, g1), (a2, m2, g2) = act("manager")
    assert torch.equal(m1, m2) and not torch.equal(g1, g2)  # the selector's mode, the manager's draws
    (a1, m1, g1), (a2, m2, g2) = act("selector, manager,worker")
    assert not torch.equal(m1, m2) and not torch.equal(a1, a2)
    assert dataclasses.replace(base, eval_sample="worker,manager").sampled_in_eval() == {"manager", "worker"}
    with pytest.raises(ConfigError, match="eval_sample.*'critic'.*selector, manager, worker"):
        dataclasses.replace(base, eval_sample="manager,critic").validate()


def _scripted_selections(monkeypatch, script, greedy, asked_again=None, **changes):
    """The embodiments run_episode selects (its trace) when the selector's own choice at step t is
    script[t] (decided again with a fixed mask, as arm_latch and arm_explore do, it takes that mask),
    under the tiny preset's behaviour with `changes` and no selector epsilon. The world model
    steps once per observation: each decision is on the posterior of the latest observe, and
    observe gets the previous step's posterior with the action executed last; asked_again (a list)
    collects one entry per decision on an already decided state."""
    from mmdirector.train.episodes import run_episode
    wm = resolve("tiny")
    beh = dataclasses.replace(resolve_behavior(TrainOptions(env="empty", preset="tiny")), epsilon_selector=0.0, **changes)
    torch.manual_seed(0)
    env = mmdirector.make_env("empty", resolution=wm.resolution, max_steps=len(script))
    agent = Agent(wm, beh, env.num_rays)
    act, own = agent.beh.act, []

    def scripted(feat, greedy, mask=None):
        if mask is None:
            own.append(True)
            mask = torch.eye(2)[[script[len(own) - 1]]]
        return act(feat, greedy, mask)
    monkeypatch.setattr(agent.beh, "act", scripted)
    observe, decide, posts, decided = agent.observe, agent.decide, [], []

    def observed(obs, carry, first):
        if posts:  # the carry: the last posterior and the one-hot of the last decision (the action executed)
            assert carry[0] is posts[-1] and int(carry[1].argmax()) == decided[-1][1]
        posts.append(observe(obs, carry, first))
        return posts[-1]

    def recorded(post, *args, **kwargs):
        assert post is posts[-1], "decided on a state other than the latest observation's"
        if asked_again is not None and decided and decided[-1][0] is post:
            asked_again.append(len(decided))
        out = decide(post, *args, **kwargs)
        decided.append((post, out[0]))
        return out
    monkeypatch.setattr(agent, "observe", observed)
    monkeypatch.setattr(agent, "decide", recorded)
    out = run_episode(env, agent, seed=0, greedy=greedy)
    env.close()
    assert len(posts) == len(out["trace"]["action"])  # one world-model step per executed action
    assert all(actions.GROUP[a] == s for a, s in zip(out["trace"]["action"], out["trace"]["selected"]))
    return out["trace"]["selected"].tolist()


def test_arm_latch_holds_the_first_arm_selection_in_evaluation(monkeypatch):
    """beh.arm_latch: in a greedy (evaluation) episode the selector's first arm selection holds to
    the episode's end, the worker only acts with the arm from there; without it, or in a
    training-sample episode, the selector's mask is taken at every step (paper). An agent
    without a selector refuses the option by name."""
    script = [0, 0, 1, 0, 0, 1, 0, 0]  # the selector's own choices: arm at steps 2 and 5 only
    selections = lambda latch, greedy: _scripted_selections(monkeypatch, script, greedy, arm_latch=latch)
    assert selections(True, greedy=True) == [0, 0, 1, 1, 1, 1, 1, 1]
    assert selections(False, greedy=True) == script
    assert selections(True, greedy=False) == script
    with pytest.raises(ConfigError, match="arm_latch.*no selector"):
        dataclasses.replace(resolve_behavior(TrainOptions(agent="director", preset="tiny")), arm_latch=True).validate()


def test_arm_explore_extends_arm_stages_in_collection_only(monkeypatch):
    """beh.arm_explore = N: in a training-sample episode, where the selector hands an arm stage of
    2 or more steps back to the base, the arm acts for up to N more steps of the episode (asked
    again with the arm's mask); a 1-step arm selection, a greedy (evaluation) episode and N = 0
    keep the selector's mask at every step. Refused without a selector, and below 0."""
    stages = [0, 1, 1, 0, 0, 0, 1, 0, 1, 1, 0]  # the selector's own choices at each step
    selections = lambda n, greedy, script=stages: _scripted_selections(monkeypatch, script, greedy, arm_explore=n)
    again = []
    assert _scripted_selections(monkeypatch, stages, False, again, arm_explore=2) == [0, 1, 1, 1, 1, 0, 1, 0, 1, 1, 0]
    assert len(again) == 2  # two added (each from the state before its observation), then the budget is spent
    assert selections(3, greedy=False) == [0, 1, 1, 1, 1, 1, 1, 0, 1, 1, 0]  # the third one: the stage goes on
    assert selections(2, greedy=True) == stages
    assert selections(0, greedy=False) == stages
    single = [0, 1, 0, 0, 1, 0, 0]  # 1-step arm selections (an epsilon draw, mostly) are not extended
    assert selections(5, greedy=False, script=single) == single
    with pytest.raises(ConfigError, match="arm_explore.*no selector"):
        dataclasses.replace(resolve_behavior(TrainOptions(agent="director", preset="tiny")), arm_explore=2).validate()
    with pytest.raises(ConfigError, match="arm_explore.*>= 0"):
        dataclasses.replace(resolve_behavior(TrainOptions(env="empty", preset="tiny")), arm_explore=-1).validate()


def test_evaluation_episodes_replay_from_their_seeds_and_leave_the_stream():
    """evaluation_episodes (Trainer.evaluate's episodes): each episode's draws follow its own seed,
    so an episode replays alone exactly as it ran second in a list, and the caller's random stream
    is left as it was. With every level sampling, unseeded episodes differ from draw to draw."""
    from mmdirector.train.episodes import evaluation_episodes, run_episode
    wm = resolve("tiny")
    beh = dataclasses.replace(resolve_behavior(TrainOptions(env="empty", preset="tiny")),
                              eval_sample="selector,manager,worker")
    env = mmdirector.make_env("empty", resolution=wm.resolution, max_steps=8)
    torch.manual_seed(0)
    agent = Agent(wm, beh, env.num_rays)
    state = torch.get_rng_state()
    both = evaluation_episodes(env, agent, [5, 6])
    assert torch.equal(state, torch.get_rng_state())
    (alone,) = evaluation_episodes(env, agent, [6])
    trace = lambda ep: (ep["trace"]["selected"].tolist(), ep["trace"]["action"].tolist())
    assert trace(alone) == trace(both[1])
    draws = []
    for s in (1, 2):
        torch.manual_seed(s)
        draws.append(trace(run_episode(env, agent, 6, greedy=True)))
    assert draws[0] != draws[1]
    env.close()


@pytest.mark.parametrize("name, uses_goals", [("de", False), ("no", False), ("mmdirector", True)])
def test_stage_goals_reach_the_policies_only_with_demos_as_goals(name, uses_goals):
    """de and no (demos_as_goals=false): changing stg1 / stg2 changes no output of any level, nor
    the manager's imitation; mmdirector's selector and manager see them."""
    torch.manual_seed(0)
    beh = dataclasses.replace(resolve_behavior(TrainOptions(env="empty", agent=name, preset="tiny")), manager_imitation=1.0)
    assert beh.demos_as_goals == uses_goals
    agent = Agent(resolve("tiny"), beh, 0)
    h = agent.beh
    with torch.no_grad():  # output layers start at zero: random weights make every input count
        for p in h.parameters():
            p.normal_(0, 0.3)
    feat = torch.randn(8, agent.wm.rssm.feat_dim)
    mask = torch.tensor([[1.0, 0.0], [0.0, 1.0]]).repeat(4, 1)

    def outputs():
        code_in = torch.cat([feat, h.manager_goal(mask), mask], -1)
        return (h.selector.logits(h.selector_inputs(feat)), h.selector.value("reach", h.selector_inputs(feat)),
                h.manager.logits(code_in))

    before = outputs()
    h.stg1.normal_()
    h.stg2.normal_()
    after = outputs()
    same = [torch.allclose(a, b) for a, b in zip(before, after)]
    assert same == [not uses_goals] * 3



def test_recipes_pick_the_loss_terms_and_the_preset_the_sizes():
    paper = resolve_behavior(TrainOptions(agent="mmdirector", preset="cpu", recipe="paper"))
    assisted = resolve_behavior(TrainOptions(agent="mmdirector", preset="cpu", recipe="assisted"))
    # sizes and the optimiser settings that go with them: the preset's, under either recipe
    for k in ("units", "layers", "starts", "goal_units", "goal_layers", "goal_kl_target", "slow_every"):
        assert getattr(paper, k) == getattr(assisted, k), k
    # the paper's losses: no imitation in Empty, its selector actor, collisions over the whole rollout
    assert (paper.manager_imitation, paper.worker_imitation, paper.actor_lr) == (0.0, 0.0, 1e-4)
    assert paper.selector_actor == "paper" and not paper.collision_until_success and paper.collision_coef == -0.1
    assert (assisted.manager_imitation, assisted.worker_imitation, assisted.worker_imitation_on, assisted.actor_lr) == \
        (1.0, 1.0, "all", 3e-4)
    # imitation only where the paper uses it: the manager in ObstacleBase, the modified model's arm actions
    ob = {a: resolve_behavior(TrainOptions(env="obstacle_base", agent=a, preset="cpu", recipe="paper"))
          for a in ("mmdirector", "director", "de", "dreamerv2", "dreamerv2_relaxed")}
    assert [ob[a].manager_imitation for a in ob] == [1.0, 1.0, 1.0, 0.0, 0.0] and ob["dreamerv2_relaxed"].collision_coef == -0.01
    modified = resolve_behavior(TrainOptions(agent="modified", preset="cpu", recipe="paper"))
    assert modified.worker_imitation == 1.0 and modified.worker_imitation_on == "arm" and modified.separate_networks
    assert modified.stage_goal_by_selection and modified.manager_imitation == 0.0
    # the default recipe and the run folder carry it
    assert TrainOptions().recipe == "assisted"
    assert TrainOptions(recipe="paper").run_dir == "runs/empty_mmdirector_cpu_paper_s0"
    with pytest.raises(ConfigError, match="recipe.*'bogus'"):
        TrainOptions(recipe="bogus").validate()


def test_old_run_folders_get_the_recipe_their_imitation_shows(tmp_path):
    """A run folder made before recipe= existed: assisted where the worker imitated all demo
    actions (behavior.json), paper otherwise or without a behavior.json."""
    import json
    from mmdirector import config
    from mmdirector.experiments.runs import load_run
    from mmdirector.train.options import load_run_options
    from mmdirector.train.configuration import infer_recipe, ours_choices
    for name, behavior, expected in (("a", {"worker_imitation": 1.0, "worker_imitation_on": "all"}, "assisted"),
                                     ("p", {"worker_imitation": 0.0, "worker_imitation_on": "all"}, "paper"),
                                     ("m", {"worker_imitation": 1.0, "worker_imitation_on": "arm"}, "paper"),
                                     ("n", None, "paper")):
        folder = tmp_path / name
        folder.mkdir()
        given = config.to_dict(TrainOptions(run=str(folder)))
        del given["recipe"]
        (folder / "config.json").write_text(json.dumps(given))
        if behavior is not None:
            (folder / "behavior.json").write_text(json.dumps(behavior))
        assert load_run_options(str(folder)).recipe == expected, name
        assert load_run(str(tmp_path), str(folder)).recipe == expected, name
        assert infer_recipe(behavior) == expected
    # a folder that names its recipe keeps it
    (tmp_path / "n" / "config.json").write_text(json.dumps(config.to_dict(TrainOptions(recipe="assisted"))))
    assert load_run_options(str(tmp_path / "n")).recipe == "assisted"
    ours = {name for name, _, _ in ours_choices(resolve_behavior(TrainOptions(recipe="paper")))}
    assert {"mu_predefined", "epsilon_worker", "return_norm_floor"} <= ours
    assert not ours & {"selector_actor", "collision_until_success", "select_rollouts"}  # the paper's rule there
    assisted = {name for name, _, _ in ours_choices(resolve_behavior(TrainOptions(recipe="assisted")))}
    assert {"selector_actor", "collision_until_success"} <= assisted


def test_split_networks_route_by_the_given_embodiment():
    """SplitActorCritic takes each sample's embodiment as an argument, not from its inputs."""
    torch.manual_seed(0)
    beh = resolve_behavior(TrainOptions(agent="modified", preset="tiny"))
    worker = Agent(resolve("tiny"), beh, 0).beh.worker
    with torch.no_grad():
        for p in worker.parts[1].parameters():  # the arm network differs from the base one
            p.normal_(0, 0.5)
    x = torch.randn(4, worker.parts[0].actor.hidden[0][0].in_features)
    base, arm = (worker.parts[e].logits(x) for e in (0, 1))
    routed = worker.logits(x, embodiment=torch.tensor([0, 1, 1, 0]))
    assert torch.equal(routed[[0, 3]], base[[0, 3]]) and torch.equal(routed[[1, 2]], arm[[1, 2]])
    with pytest.raises(ValueError, match="give the embodiment"):
        worker.logits(x)
    with pytest.raises(ConfigError, match="separate_networks"):
        dataclasses.replace(beh, selector=False, stage_goal_by_selection=False).validate()
