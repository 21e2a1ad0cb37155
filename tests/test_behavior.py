"""Behaviour: predictive reachability, the reward table, mu, returns, masking, the abstract
manager trajectory, and the actor-critic modes."""
import dataclasses

import numpy as np
import pytest
import torch

from mmdirector.behavior.actor_critic import ActorCritic, QSelector
from mmdirector.behavior.config import EVALUATION_OPTIONS, BehaviorConfig
from mmdirector.behavior.hierarchy import Hierarchy, abstract_rewards, worker_windows
from mmdirector.behavior.rewards import (bootstrap_base, cosine_max, lambda_return, predictive_reachability,
                                         reachability_reward, selector_mu)
from mmdirector.config import ConfigError
from mmdirector.sim import actions
from mmdirector.worldmodel.model import WorldModel
from mmdirector.worldmodel.presets import resolve
from scripts_loader import load_script

CFG = dataclasses.replace(BehaviorConfig(), units=16, layers=1)


def test_predictive_reachability_thresholds():
    H1 = 19
    r = torch.zeros(H1, 6)
    c = torch.zeros(H1, 6)
    r[5, 0] = 0.71                      # 0: one reward above 0.7, no collision -> reachable
    r[5, 1] = 0.70                      # 1: exactly at the threshold is not above it
    r[18, 2] = 0.9                      # 2: success at the last imagined step counts
    r[3, 3], c[10, 3] = 0.9, 0.30       # 3: a collision signal of exactly 0.3 is not below it
    r[3, 4], c[10, 4] = 0.9, 0.299      # 4: just below the collision threshold
    r[0, 5] = 0.8                       # 5: the start state itself is part of the rollout
    got = predictive_reachability(r, c, 0.7, 0.3)
    assert got.tolist() == [True, False, True, False, True, True]


def test_predictive_reachability_until_success():
    """With until_success only collisions up to the first predicted success veto the arm."""
    r = torch.zeros(19, 5)
    c = torch.zeros(19, 5)
    r[4, 0], c[9, 0] = 0.9, 0.8         # 0: collision after the goal was reached
    r[4, 1], c[4, 1] = 0.9, 0.8         # 1: collision at the success step itself
    r[4, 2], c[2, 2] = 0.9, 0.8         # 2: collision before success
    r[4, 3], r[12, 3], c[9, 3] = 0.9, 0.9, 0.8  # 3: between two successes: the first one counts
    c[9, 4] = 0.8                       # 4: no success at all
    assert predictive_reachability(r, c, 0.7, 0.3, until_success=True).tolist() == [True, False, False, True, False]
    assert predictive_reachability(r, c, 0.7, 0.3).tolist() == [False, False, False, False, False]


def test_reachability_reward_table():
    arm = torch.tensor([True, True, False, False])
    reach = torch.tensor([True, False, True, False])
    assert reachability_reward(arm, reach).tolist() == [2.0, -1.0, 0.0, 0.0]


def test_bootstrap_base_adds_the_next_states_best_q_to_base_selections_only():
    arm = torch.tensor([True, False, False, False])
    r = torch.tensor([2.0, 0.0, 0.0, 0.0])
    q_next = torch.tensor([[5.0, 9.0], [1.0, 3.0], [-2.0, -1.0], [4.0, -1.0]])
    assert bootstrap_base(r, arm, q_next, 0.5).tolist() == [2.0, 1.5, -0.5, 2.0]
    assert bootstrap_base(r, arm, q_next, 0.0).tolist() == [2.0, 0.0, 0.0, 0.0]  # the paper's one-step value


def test_selector_discount_feeds_the_next_imagined_states_slow_q_into_the_base_reward():
    """beh.selector_discount: train_step hands the selector base rewards of reward_base + gamma *
    max_m q_slow(s_1, m), s_1 the rollout's state one step after its start; the arm's stay the
    paper's table; 0 keeps the base at reward_base."""
    wm = _world_model()
    start = {k: v.detach() for k, v in wm.rssm.initial(64).items()}
    start["deter"] = torch.randn_like(start["deter"])  # distinct starts: q_slow differs between states
    for discount in (0.0, 0.5):
        torch.manual_seed(1)
        h = Hierarchy(wm.rssm.feat_dim, wm.cfg.deter, dataclasses.replace(CFG, selector_discount=discount))
        slow = h.selector.slow["reach"]
        torch.nn.init.normal_(slow.out.weight)  # a slow critic whose best embodiment varies by state
        seen, update_q, imagine = [], h.selector.update_q, h.imagine

        def keep(*args, **kwargs):  # the rollout train_step imagines
            seen.append(imagine(*args, **kwargs))
            return seen[-1]

        def spy(inputs, actions, reward, mu):  # what the selector is handed, its slow q at the
            with torch.no_grad():               # rollout's first two states, then its real update
                q = [slow(h.selector_inputs(seen[0]["feat"][t])).float() for t in (0, 1)]
            seen.append((actions[:, 0, 1] > 0.5, reward, q))
            return update_q(inputs, actions, reward, mu)
        h.selector.update_q, h.imagine = spy, keep
        h.train_step(wm, start)
        _, (arm, r, q) = seen
        assert 0 < int(arm.sum()) < 64
        assert set(r[arm].tolist()) <= {2.0, -1.0}
        if discount == 0.0:
            assert torch.all(r[~arm] == 0.0)
            continue
        assert len(set(q[1].argmax(-1).tolist())) == 2  # max over embodiments, not one column
        assert torch.allclose(r[~arm], 0.5 * q[1].max(-1).values[~arm])
        assert not torch.allclose(r[~arm], 0.5 * q[0].max(-1).values[~arm])  # s_1, not the start
    with pytest.raises(ConfigError, match="selector_discount"):
        dataclasses.replace(BehaviorConfig(), selector_discount=1.0).validate()


def test_mu_formula():
    assert selector_mu(0.3, 0.01) == pytest.approx(0.2)
    assert selector_mu(0.3, 0.05) == 0.0  # clipped at 0
    assert selector_mu(1.5, 0.0) == 1.0  # clipped at 1


def test_lambda_return_matches_hand_computation():
    r = torch.tensor([[1.0], [0.0], [2.0]])
    v = torch.tensor([[0.5], [1.0], [0.0], [3.0]])
    g, lam = 0.9, 0.5
    R3 = 3.0
    R2 = 2.0 + g * ((1 - lam) * 3.0 + lam * R3)
    R1 = 0.0 + g * ((1 - lam) * 0.0 + lam * R2)
    R0 = 1.0 + g * ((1 - lam) * 1.0 + lam * R1)
    assert torch.allclose(lambda_return(r, v, g, lam)[:, 0], torch.tensor([R0, R1, R2]))


def test_cosine_max_is_one_only_at_the_goal():
    g = torch.tensor([1.0, 2.0, 0.5])
    assert cosine_max(g, g) == pytest.approx(1.0)
    assert cosine_max(2 * g, g) == pytest.approx(0.5)  # same direction, twice as long
    assert cosine_max(-g, g) == pytest.approx(-1.0)


def test_worker_windows_and_abstract_manager_trajectory():
    H, K, N = 18, 6, 2
    x = torch.arange(H + 1).float()[:, None].expand(H + 1, N)  # value = time index
    w = worker_windows(x, K)  # (K+1, J*N)
    assert w.shape == (K + 1, 3 * N)
    assert w[:, 0].tolist() == list(range(0, 7)) and w[:, N].tolist() == list(range(6, 13))
    assert w[:, 2 * N].tolist() == list(range(12, 19))
    m = abstract_rewards(x, K)  # per decision: sum of steps jK+1 .. (j+1)K
    assert m[:, 0].tolist() == [sum(range(1, 7)), sum(range(7, 13)), sum(range(13, 19))]


def test_masked_worker_never_emits_the_other_embodiment():
    ac = ActorCritic(8, 1, actions.NUM_ACTIONS, {"task": 1.0}, CFG, 1e-3)
    x = torch.randn(500, 8)
    for m in (actions.BASE, actions.ARM):
        allowed = torch.as_tensor(actions.MASKS[m]).expand(500, -1)
        for eps in (0.0, 0.5, 1.0):
            a = ac.sample(x, allowed, epsilon=eps)[:, 0].argmax(-1)
            assert np.all(actions.GROUP[a.numpy()] == m)


def test_update_reports_each_critics_share_of_the_advantage():
    """The actor's advantage is the sum over critics of scale * (return - value) / normaliser; the
    update reports each critic's normaliser and the std of its weighted share, so that how the
    critics weigh against each other (e.g. beh.worker_task_scale) can be read from the metrics:
    two critics with the same rewards and the same networks differ in share by their scale."""
    T, N, I = 6, 64, 8
    torch.manual_seed(0)
    ac = ActorCritic(I, 1, 4, {"task": 10.0, "goal": 1.0}, CFG, 1e-3)
    ac.critics["goal"].load_state_dict(ac.critics["task"].state_dict())  # the same value network
    ac.slow["goal"].load_state_dict(ac.slow["task"].state_dict())
    inputs = torch.randn(T + 1, N, I)
    acts = torch.nn.functional.one_hot(torch.randint(0, 4, (T, N)), 4).float()[:, :, None]
    reward = torch.rand(T, N) * 5
    m = ac.update(inputs, acts, {"task": reward, "goal": reward.clone()})
    assert m["task_return_scale"] == pytest.approx(m["goal_return_scale"]) and m["task_return_scale"] >= CFG.return_norm_floor
    assert m["task_advantage_std"] == pytest.approx(10 * m["goal_advantage_std"], rel=1e-5)
    assert m["advantage_std"] == pytest.approx(11 * m["goal_advantage_std"], rel=1e-5)  # the two shares add


def test_director_adaptive_entropy_holds_the_normalised_entropy_near_its_target():
    """entropy_target > 0 (Director's actent): one scale per group, from 1, x1.1 per update while
    the normalised entropy (over ln of the allowed classes) is below target / 1.1, /1.1 while it is
    above target * 1.1; a masked uniform policy has normalised entropy 1. The scales are buffers
    (checkpointed); the fixed default adds none, so earlier checkpoints load unchanged."""
    T, N, I, C = 4, 32, 8, actions.NUM_ACTIONS
    cfg = dataclasses.replace(CFG, entropy_target=0.5)
    ac = ActorCritic(I, 1, C, {"task": 1.0}, cfg, 1e-3)
    arm = torch.as_tensor(actions.MASKS[actions.ARM]).expand(T, N, -1)
    inputs, acts = torch.randn(T + 1, N, I), torch.zeros(T, N, 1, C)
    acts[..., 10] = 1.0
    m = ac.update(inputs, acts, {"task": torch.zeros(T, N)}, arm)
    assert m["entropy_normalised"] == pytest.approx(1.0, abs=1e-4)  # the zero-initialised actor: uniform over the arm
    assert m["entropy"] == pytest.approx(np.log(actions.MASKS[actions.ARM].sum()), rel=1e-4)
    assert ac.entropy_scales.tolist() == pytest.approx([1 / 1.1])  # above 0.55: the bonus shrinks
    with torch.no_grad():  # a near-deterministic actor: below 0.5 / 1.1, the bonus grows
        ac.actor.out.bias.fill_(0.0)
        ac.actor.out.bias[10] = 30.0
    for _ in range(3):
        m = ac.update(inputs, acts, {"task": torch.zeros(T, N)}, arm)
    assert m["entropy_normalised"] < 0.45 and ac.entropy_scales.tolist() == pytest.approx([1.1 ** 2], rel=1e-5)
    assert "entropy_scales" in ac.state_dict()
    manager = ActorCritic(I, 8, 8, {"task": 1.0}, cfg, 1e-3)  # the manager's 8 groups: a scale each
    assert manager.entropy_scales.shape == (8,)
    assert "entropy_scales" not in ActorCritic(I, 1, C, {"task": 1.0}, CFG, 1e-3).state_dict()
    with pytest.raises(ConfigError, match="entropy_target"):
        dataclasses.replace(CFG, entropy_target=1.0).validate()


def test_director_advantage_norm_standardises_the_summed_advantage():
    """advantage_norm (Director's advnorm, mean_std, decay 0.99, bias-corrected): the first batch
    comes out with mean 0 and std 1 whatever its scale; the moments are buffers."""
    cfg = dataclasses.replace(CFG, advantage_norm=True)
    ac = ActorCritic(8, 1, 4, {"task": 1.0}, cfg, 1e-3)
    adv = torch.randn(6, 64) * 0.05 + 3.0
    out = ac._normalise_advantage(adv)
    assert float(out.mean()) == pytest.approx(0.0, abs=1e-5) and float(out.std(unbiased=False)) == pytest.approx(1.0, rel=1e-4)
    assert int(ac.advantage_moments[2]) == 1 and "advantage_moments" in ac.state_dict()
    assert "advantage_moments" not in ActorCritic(8, 1, 4, {"task": 1.0}, CFG, 1e-3).state_dict()


def _world_model(num_rays=0):
    torch.manual_seed(0)
    return WorldModel(resolve("tiny"), num_rays)


def test_imagination_respects_the_mask_and_shapes():
    wm = _world_model()
    h = Hierarchy(wm.rssm.feat_dim, wm.cfg.deter, CFG)
    start = wm.rssm.initial(40)
    roll = h.imagine(wm, start)
    H = CFG.horizon
    assert roll["feat"].shape == (H + 1, 40, wm.rssm.feat_dim) and roll["action"].shape == (H, 40, actions.NUM_ACTIONS)
    assert roll["reward"].shape == (H + 1, 40) and roll["subgoal"].shape == (H // CFG.subgoal_every, 40, wm.cfg.deter)
    emb = roll["mask"].argmax(-1)  # (N,) the selector's choice, fixed for the whole rollout
    groups = torch.as_tensor(actions.GROUP)[roll["action"].argmax(-1)]  # (H, N)
    assert torch.all(groups == emb[None])
    # a given mask replaces the selector (the diagnostics' "what would the arm do from here")
    arm = torch.tensor([[0.0, 1.0]]).expand(40, 2)
    roll = h.imagine(wm, start, mask=arm)
    assert torch.equal(roll["mask"], arm)
    assert torch.all(torch.as_tensor(actions.GROUP)[roll["action"].argmax(-1)] == actions.ARM)
    # greedy (diagnostics): from one start state every rollout takes the same first subgoal and
    # action (the modes); sampled rollouts (training's) spread over the arm's actions
    greedy = h.imagine(wm, start, mask=arm, greedy=True)
    first = greedy["action"][0].argmax(-1)
    assert torch.all(first == first[0]) and torch.equal(greedy["code"][0], greedy["code"][0][:1].expand_as(greedy["code"][0]))
    assert len(torch.unique(roll["action"][0].argmax(-1))) > 1


def test_train_step_updates_every_level():
    wm = _world_model()
    h = Hierarchy(wm.rssm.feat_dim, wm.cfg.deter, CFG)
    before = {k: [p.clone() for p in getattr(h, k).parameters()] for k in ("selector", "manager", "worker", "goal_ae")}
    m = h.train_step(wm, {k: v.detach() for k, v in wm.rssm.initial(16).items()})
    for k, params in before.items():
        assert any(not torch.equal(a, b) for a, b in zip(params, getattr(h, k).parameters())), k
    for key in ("selector/q_arm", "worker/goal_reward", "manager/progress_return", "imag/reachable"):
        assert key in m and np.isfinite(m[key])


@pytest.mark.parametrize("changes", [{}, {"separate_networks": True, "stage_goal_by_selection": True},
                                     {"demos_as_goals": False, "manager_reward": "explore"}, {"manager": False}])
def test_worker_and_manager_updates_equal_those_on_the_laid_out_inputs(changes, monkeypatch):
    """The worker's and manager's inputs reach their first layers as networks.Concat (each part
    projected once, then windowed or broadcast): the updates equal those on the concatenated
    tensor, for one network, split networks, no stage goals and no manager."""
    import copy

    from mmdirector.worldmodel import networks
    wm = _world_model()
    cfg = dataclasses.replace(CFG, layers=2, **changes)  # two hidden layers: the first projects, the next follows
    cfg.validate()
    h = Hierarchy(wm.rssm.feat_dim, wm.cfg.deter, cfg)
    h.stg1.normal_(), h.stg2.normal_()
    for m in h.modules():  # output layers away from their zero start, so that every layer's gradient counts
        if isinstance(m, networks.MLP) and m.out is not None:
            torch.nn.init.normal_(m.out.weight, std=0.3)
    torch.manual_seed(1)
    roll = h.imagine(wm, {k: v.detach() for k, v in wm.rssm.initial(24).items()})
    roll["feat"] = roll["feat"] + torch.randn_like(roll["feat"])  # states that differ along the rollout
    twin, start = copy.deepcopy(h), copy.deepcopy(h)
    factored = {**h.train_worker(roll), **(h.train_manager(roll) if h.cfg.manager else {})}
    seen = {}  # the laid-out inputs (without their indexing), by their leading shape
    full = networks.Concat.full

    def recording_full(self):
        whole = full(networks.Concat(self.parts, self.spreads))
        seen.setdefault(whole.shape[:2], whole)
        return full(self)
    monkeypatch.setattr(networks.Concat, "full", recording_full)
    monkeypatch.setattr(networks.Concat, "project", lambda self, w: self.full() @ w.T)
    laid_out = {**twin.train_worker(roll), **(twin.train_manager(roll) if twin.cfg.manager else {})}
    # what the layers met is the concatenation the worker and manager are defined on
    K, H, N = cfg.subgoal_every, cfg.horizon, 24
    J, mask, goal = H // K, roll["mask"], roll["subgoal"]
    expect = {(K + 1, J * N): torch.cat([worker_windows(roll["feat"], K),
                                         goal[None].expand(K + 1, J, N, goal.shape[-1]).flatten(1, 2),
                                         mask[None, None].expand(K + 1, J, N, 2).flatten(1, 2)], -1)}
    if cfg.manager:
        m_mask = mask[None].expand(J + 1, N, 2)
        expect[(J + 1, N)] = torch.cat([roll["feat"][::K], h.manager_goal(m_mask), m_mask], -1)
    assert seen.keys() == expect.keys()
    for shape, x in expect.items():
        assert torch.equal(seen[shape], x), shape
    assert factored.keys() == laid_out.keys()
    for k in factored:
        assert factored[k] == pytest.approx(laid_out[k], rel=1e-4, abs=1e-5), k
    for (name, a), b in zip(h.named_parameters(), twin.parameters()):
        assert torch.allclose(a, b, atol=1e-5), name
    trained = lambda net: [p for level in ((net.worker, net.manager) if cfg.manager else (net.worker,))
                           for p in level.parameters() if p.requires_grad]
    moved = sum(not torch.equal(a, b) for a, b in zip(trained(h), trained(start)))
    assert moved > len(trained(start)) // 2  # the updates changed most weights, hidden layers included


def test_concat_is_the_concatenation_through_an_mlp():
    """networks.Concat through an MLP: its output and gradients equal the concatenated tensor's, also
    indexed and under bf16 autocast (there to bf16 rounding)."""
    from mmdirector.worldmodel import networks
    torch.manual_seed(0)
    H, K, N, F_, D, M = 18, 6, 5, 20, 12, 2
    J, win = H // K, lambda x: worker_windows(x, K)
    feat, goal, mask = torch.randn(H + 1, N, F_), torch.randn(J, N, D), torch.randn(N, M)
    parts = networks.Concat([feat, goal, mask], [win, lambda y: y.flatten(0, 1)[None],
                                                 lambda y: y[None].expand(J, *y.shape).flatten(0, 1)[None]])
    whole = torch.cat([win(feat), goal[None].expand(K + 1, J, N, D).flatten(1, 2),
                       mask[None, None].expand(K + 1, J, N, M).flatten(1, 2)], -1)
    assert torch.equal(parts.full(), whole) and torch.equal(parts[:-1][:, 2:4].full(), whole[:-1][:, 2:4])
    mlp = networks.MLP(F_ + D + M, 3, 2, 16, "elu")
    torch.nn.init.normal_(mlp.out.weight)
    for amp, tol in ((False, 1e-5), (True, 0.05)):
        networks.set_amp(mlp, amp)
        grads = []
        for x in (parts[:-1], whole[:-1]):
            mlp.zero_grad()
            y = mlp(x)
            y.square().sum().backward()
            grads.append((y.detach(), [p.grad.clone() for p in mlp.parameters()]))
        (y1, g1), (y2, g2) = grads
        assert y1.shape == (K, J * N, 3) and torch.allclose(y1, y2, atol=tol, rtol=tol), amp
        for a, b in zip(g1, g2):
            assert torch.allclose(a, b, atol=tol * max(1.0, float(b.abs().max())), rtol=tol), amp


def test_selector_q_learns_the_moving_average_target():
    ac = QSelector(4, 2, dataclasses.replace(CFG, critic_lr=1e-2), 1e-3, slow_every=1)
    x = torch.randn(64, 4)
    arm = torch.nn.functional.one_hot(torch.ones(64, dtype=torch.long), 2).float()[:, None]
    for _ in range(300):
        ac.update_q(x, arm, torch.full((64,), 2.0), mu=0.5)
    q_arm = ac.value("reach", x)[:, 1]
    assert torch.allclose(q_arm, torch.full_like(q_arm, 2.0), atol=0.2)


@pytest.mark.parametrize("form", ["paper", "baseline", "boltzmann"])
def test_saturated_selector_recovers_only_with_a_baseline_or_boltzmann(form):
    """After q(s, arm) flips from +2 to -1, a selector whose policy had saturated on the arm
    follows the critic back to the base only with the baseline or the boltzmann actor: with the
    paper's form the epsilon samples of the base carry weight sg(q(s, base)) = 0 and the arm
    samples' ln pi gradient has vanished (the degenerate case of the issue)."""
    torch.manual_seed(0)
    cfg = dataclasses.replace(CFG, critic_lr=1e-2, actor_lr=1e-2, selector_actor=form)
    ac = QSelector(4, 2, cfg, 0.0, slow_every=1)
    x = torch.randn(64, 4)
    onehot = lambda idx: torch.nn.functional.one_hot(idx, 2).float()[:, None]
    arm_rows = torch.ones(64, dtype=torch.long)
    for _ in range(400):  # the arm looks reachable everywhere: q(s, arm) -> 2, pi(arm) -> 1
        ac.update_q(x, onehot(arm_rows), torch.full((64,), 2.0), mu=0.5)
    pi_base = lambda: ac.logits(x)[:, 0, 0].exp().mean().item()
    assert pi_base() < 0.01
    eps_rows = (torch.arange(64) % 10 != 0).long()  # 10 % of the samples pick the base (epsilon)
    for _ in range(300):  # now the arm fails: reward -1 for arm, 0 for base
        ac.update_q(x, onehot(eps_rows), torch.where(eps_rows == 1, -1.0, 0.0), mu=0.5)
    assert (pi_base() > 0.9) == (form != "paper")


@pytest.mark.parametrize("form", ["paper", "baseline", "boltzmann"])
def test_selector_turns_to_the_arm_where_it_becomes_reachable(form):
    """The case seen in training: for long the arm is unreachable everywhere (q(s, arm) = -1), so the
    policy saturates on the base while epsilon keeps sampling the arm; then a few states (near the
    goal, 1 in 8) become reachable. The critic learns q(s, arm) > 0 there in any form, but the
    score-function actors have pushed the arm's logit far down on the epsilon samples and stay on
    the base at some of those states; the boltzmann actor agrees with its critic everywhere."""
    torch.manual_seed(0)
    cfg = dataclasses.replace(CFG, units=64, layers=2, critic_lr=3e-4, actor_lr=3e-4, selector_actor=form)
    ac = QSelector(4, 2, cfg, 3e-3, slow_every=1)
    x = torch.randn(64, 4)
    near = torch.arange(64) < 8
    x[near, 0] += 3.0
    onehot = lambda idx: torch.nn.functional.one_hot(idx, 2).float()[:, None]
    for phase, updates in ((1, 1000), (2, 500)):
        for _ in range(updates):
            arm = (torch.rand(64) < 0.5).long()  # epsilon 0.5 at imagination starts
            reachable = near & (phase == 2)
            ac.update_q(x, onehot(arm), torch.where(arm == 1, torch.where(reachable, 2.0, -1.0), 0.0), mu=0.3)
    q_arm = ac.value("reach", x)[:, 1]
    p_arm = ac.logits(x)[:, 0, 1].exp()
    assert (q_arm[near] > 0).all() and (q_arm[~near] < 0).all()  # the critic knows, whatever the actor
    assert bool(((p_arm > 0.5) == (q_arm > 0)).all()) == (form == "boltzmann")


def test_worker_task_scale_weighs_only_the_workers_task_critic():
    """beh.worker_task_scale: the worker's task critic weight (0: Director's worker), the manager's
    stays task_scale; the default gives both the same weight."""
    wm = _world_model()
    h = Hierarchy(wm.rssm.feat_dim, wm.cfg.deter, dataclasses.replace(CFG, worker_task_scale=0.0, task_scale=0.5))
    assert (h.worker.scales["task"], h.manager.scales["task"], h.worker.scales["goal"]) == (0.0, 0.5, 1.0)
    default = Hierarchy(wm.rssm.feat_dim, wm.cfg.deter, CFG)
    assert default.worker.scales["task"] == default.manager.scales["task"] == 1.0


def test_config_validation():
    with pytest.raises(ConfigError, match="horizon"):
        dataclasses.replace(BehaviorConfig(), horizon=17).validate()
    with pytest.raises(ConfigError, match="manager_reward"):
        dataclasses.replace(BehaviorConfig(), manager_reward="curiosity").validate()


def test_evaluation_options_name_what_changed_the_evaluation_policy():
    """The options the eval.jsonl row and <tag>_latest.json carry (and the report names): none for
    the default policy, each changed one by a key the report knows."""
    assert BehaviorConfig().evaluation_options() == {}
    changed = BehaviorConfig(eval_sample="worker, selector", arm_latch=True, select_rollouts=4).evaluation_options()
    assert changed == {"eval_sample": "selector,worker", "arm_latch": True, "select_rollouts": 4, "select_greedy": False}
    assert set(changed) == set(EVALUATION_OPTIONS)


def test_goal_autoencoder_adapts_its_kl_scale_and_loads_old_checkpoints():
    """Director's adaptive KL weight: it falls while the code's KL is below the target (here
    nearly uniform codes, far below 10 nats) and is checkpointed; a checkpoint from before the
    buffer existed loads with the fixed weight; goal_units / goal_layers size the MLPs."""
    from mmdirector.behavior.goal_autoencoder import GoalAutoencoder
    torch.manual_seed(0)
    x = torch.randn(64, 16)
    fixed = GoalAutoencoder(16, 4, 4, 32, 2, 1e-3, 1.0)
    adaptive = GoalAutoencoder(16, 4, 4, 32, 2, 1e-3, 1.0, kl_target=10.0)
    for _ in range(20):
        fixed.update(x)
        m = adaptive.update(x)
    assert fixed.kl_scale.item() == 1.0
    assert m["goal_kl"] < 9.0 and adaptive.kl_scale.item() == pytest.approx(1.1 ** -20, rel=1e-4)
    again = GoalAutoencoder(16, 4, 4, 32, 2, 1e-3, 1.0, kl_target=10.0)
    again.load_checkpoint_state(adaptive.checkpoint_state())
    assert again.kl_scale.item() == adaptive.kl_scale.item()
    old = adaptive.checkpoint_state()
    old["model"] = {k: v for k, v in old["model"].items() if k != "kl_scale"}
    fresh = GoalAutoencoder(16, 4, 4, 32, 2, 1e-3, 1.0, kl_target=10.0)
    fresh.load_checkpoint_state(old)  # strict otherwise: every weight is there
    assert fresh.kl_scale.item() == 1.0 and torch.equal(fresh.decoder.out.weight, adaptive.decoder.out.weight)
    cfg = dataclasses.replace(BehaviorConfig(), units=32, layers=1, goal_units=48, goal_layers=3)
    h = Hierarchy(40, 16, cfg)
    linears = [m for m in h.goal_ae.encoder.modules() if isinstance(m, torch.nn.Linear)]
    assert linears[0].out_features == 48 and len(linears) == 4  # 3 hidden layers + the output
    with pytest.raises(ConfigError, match="goal_units"):
        dataclasses.replace(BehaviorConfig(), goal_units=-1).validate()


def test_goal_autoencoder_sizes_script_fits():
    """studies/tools/goal_autoencoder_sizes.py: training lowers the held-out relative error of states
    that lie on a few clusters (which a 2 x 2 code can tell apart)."""
    mod = load_script("goal_autoencoder_sizes")
    torch.manual_seed(0)
    centres = 3 * torch.randn(4, 16)
    states = centres[torch.randint(4, (400,))] + 0.05 * torch.randn(400, 16)
    untrained, _ = mod.fit(states[:300], 32, 2, 0.01, 0, groups=2, classes=2)
    trained, m = mod.fit(states[:300], 32, 2, 0.01, 500, groups=2, classes=2, batch=64, lr=3e-3)
    before, after = untrained.relative_error(states[300:]), trained.relative_error(states[300:])
    assert before > 0.9 and after < 0.5 * before and "goal_kl" in m
