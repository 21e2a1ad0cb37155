"""The three-level policy: selector str(m | s, stg1, stg2), manager mgr(z | s, stg2, m) with the
goal autoencoder, worker wkr(a | s, sg, m), and their training on one shared imagined rollout.

Shapes: N imagination starts, H horizon, K subgoal period, J = H / K manager decisions,
F feature size (deter + stoch), D deter size, M = 2 embodiments, A actions.

One rollout per update: from every start the selector samples the mask m once, the manager a code
every K steps, the worker an action every step (all epsilon-greedy where the paper says so), and
the world model predicts the next state. The same rollout trains the worker (K-step windows, goal
fixed in each), the manager (every K-th state) and, through predictive reachability, the selector.
"""
from __future__ import annotations

import torch
from torch import nn

from mmdirector.behavior.actor_critic import ActorCritic, QSelector, SplitActorCritic
from mmdirector.behavior.goal_autoencoder import GoalAutoencoder
from mmdirector.behavior.rewards import bootstrap_base, cosine_max, predictive_reachability, reachability_reward, selector_mu
from mmdirector.sim import actions as action_table
from mmdirector.worldmodel.networks import Concat

M = 2


def worker_windows(x: torch.Tensor, K: int) -> torch.Tensor:
    """Cut a rollout (H+1, N, ...) into its J = H / K windows of K+1 states, each window's last
    state shared with the next one's first: -> (K+1, J*N, ...), window-major."""
    J = (x.shape[0] - 1) // K
    return torch.stack([x[j * K:(j + 1) * K + 1] for j in range(J)], 1).flatten(1, 2)


def abstract_rewards(x: torch.Tensor, K: int) -> torch.Tensor:
    """The manager's reward on the temporally abstracted trajectory: per decision j, the sum of the
    per-step rewards of states jK+1 .. (j+1)K. (H+1, N) -> (J, N)."""
    H, N = x.shape[0] - 1, x.shape[1]
    return x[1:].reshape(H // K, K, N).sum(1)


class Hierarchy(nn.Module):
    def __init__(self, feat_dim: int, deter_dim: int, cfg, device="cpu"):
        super().__init__()
        self.cfg = cfg
        A = action_table.NUM_ACTIONS
        D, F_ = deter_dim, feat_dim
        # the stage goals' width in the policies' inputs: without demos as goals (de, no) no stage
        # goal enters any policy, so the selector sees the state alone and the manager the state and mask
        G = D if cfg.demos_as_goals else 0
        self.goal_ae = GoalAutoencoder(D, cfg.code_groups, cfg.code_classes, cfg.goal_units or cfg.units,
                                       cfg.goal_layers or cfg.layers, cfg.goal_lr, cfg.goal_kl_scale, cfg.goal_kl_target)
        self.selector = QSelector(F_ + 2 * G, M, cfg, cfg.entropy_selector, slow_every=cfg.selector_slow_every)
        second = "progress" if cfg.manager_reward == "progress" else "explore"
        make_manager = lambda: ActorCritic(F_ + G + M, cfg.code_groups, cfg.code_classes, {
            "task": cfg.task_scale, "collision": cfg.collision_coef, second: cfg.progress_scale}, cfg, cfg.entropy_manager)
        make_worker = lambda: ActorCritic(F_ + D + M, 1, A, {
            "task": cfg.worker_task_scale, "collision": cfg.collision_coef, "goal": cfg.goal_scale}, cfg, cfg.entropy_worker)
        split = (lambda make: SplitActorCritic(make)) if cfg.separate_networks else (lambda make: make())
        self.manager = split(make_manager)
        self.worker = split(make_worker)
        self.register_buffer("stg1", torch.zeros(D))
        self.register_buffer("stg2", torch.zeros(D))
        self.register_buffer("action_masks", torch.as_tensor(action_table.MASKS))  # (M, A) bool
        self.l_rew = 0.0
        self.to(device)

    # ------------------------------------------------------------------------ inputs
    def _goals(self, n, device):
        return self.stg1.expand(n, -1), self.stg2.expand(n, -1)

    def selector_inputs(self, feat):
        """(N, F) -> (N, F + 2D): the state and the stage goals stg1, stg2; the state alone (N, F)
        without demos as goals."""
        if not self.cfg.demos_as_goals:
            return feat
        stg1, stg2 = self._goals(feat.shape[0], feat.device)
        return torch.cat([feat, stg1, stg2], -1)

    def allowed(self, mask):
        """Embodiment one-hot (N, M) -> allowed actions (N, A); an all-ones mask allows every action."""
        return (mask @ self.action_masks.float()) > 0

    def choose_mask(self, feat, epsilon, greedy):
        """(N, F) -> embodiment mask (N, M); all ones when there is no selector."""
        if not self.cfg.selector:
            return torch.ones(feat.shape[0], M, device=feat.device)
        return self.selector.sample(self.selector_inputs(feat), epsilon=epsilon, greedy=greedy)[:, 0]

    def manager_goal(self, mask):
        """The manager's stage goal (..., D): stg2 (paper), or with stage_goal_by_selection stg1
        while the base is selected and stg2 for the arm (the modified MMDirector); without demos
        as goals none (..., 0)."""
        if not self.cfg.demos_as_goals:
            return mask.new_zeros(*mask.shape[:-1], 0)
        if self.cfg.stage_goal_by_selection:
            return mask[..., :1] * self.stg1 + mask[..., 1:] * self.stg2
        return self.stg2.expand(*mask.shape[:-1], -1)

    def choose_subgoal(self, feat, mask, greedy):
        """(N, F), (N, M) -> code (N, G, C), subgoal (N, D); without a manager the subgoal is stg2."""
        n = feat.shape[0]
        if not self.cfg.manager:
            return None, self.stg2.expand(n, -1)
        code = self.manager.sample(torch.cat([feat, self.manager_goal(mask), mask], -1), greedy=greedy,
                                   embodiment=mask.argmax(-1))
        return code, self.goal_ae.decode(code)

    def choose_action(self, feat, subgoal, mask, epsilon, greedy):
        """-> one-hot action (N, A), restricted to the mask's embodiment."""
        allowed = self.allowed(mask)
        return self.worker.sample(torch.cat([feat, subgoal, mask], -1), allowed, epsilon, greedy,
                                  embodiment=mask.argmax(-1))[:, 0]

    @torch.no_grad()
    def act(self, feat, greedy: bool, mask: torch.Tensor | None = None):
        """One environment step (selector and manager decide every step, as in the paper).
        feat (N, F) -> action one-hot (N, A), mask (N, M), subgoal (N, D). mask (N, M) fixes the
        embodiment instead of the selector (diagnostics: drive the base, then force the arm)."""
        c = self.cfg
        # greedy (evaluation): every level takes its mode except those named by beh.eval_sample
        sample = c.sampled_in_eval() if greedy else frozenset()
        if mask is None:
            mask = self.choose_mask(feat, 0.0 if greedy else c.epsilon_selector, greedy and "selector" not in sample)
        _, subgoal = self.choose_subgoal(feat, mask, greedy and "manager" not in sample)
        action = self.choose_action(feat, subgoal, mask, 0.0 if greedy else c.epsilon_worker,
                                    greedy and "worker" not in sample)
        return action, mask, subgoal

    def reachable(self, reward: torch.Tensor, collision: torch.Tensor) -> torch.Tensor:
        """Predictive reachability with this configuration's thresholds: (H+1, N), (H+1, N) -> (N,) bool."""
        c = self.cfg
        return predictive_reachability(reward, collision, c.reward_threshold, c.collision_threshold,
                                       c.collision_until_success)

    # --------------------------------------------------------------------- imagination
    @torch.no_grad()
    def imagine(self, wm, start: dict, mask: torch.Tensor | None = None, greedy: bool = False) -> dict:
        """Roll out H steps from start states (N, ...). Returns feat (H+1, N, F), deter (H+1, N, D),
        action (H, N, A), mask (N, M), code (J, N, G, C) or None, subgoal (J, N, D),
        reward / collision (H+1, N) predictions. mask (N, M) fixes the embodiment instead of the
        selector (diagnostics: what would the arm do from here). greedy (beh.select_greedy): manager and
        worker take their modes without epsilon, as they act in evaluation; the world model's
        latent still samples."""
        c = self.cfg
        epsilon = 0.0 if greedy else c.epsilon_worker
        state = start
        feat = wm.rssm.feat(state)
        if mask is None:
            mask = self.choose_mask(feat, c.epsilon_selector_imagination, False)  # once per rollout
        feats, deters, acts, codes, goals = [feat], [state["deter"]], [], [], []
        for t in range(c.horizon):
            if t % c.subgoal_every == 0:
                code, subgoal = self.choose_subgoal(feat, mask, greedy)
                codes.append(code)
                goals.append(subgoal)
            action = self.choose_action(feat, subgoal, mask, epsilon, greedy)
            with wm.autocast():
                state = wm.rssm.img_step(state, action)
            feat = wm.rssm.feat(state).float()
            feats.append(feat)
            deters.append(state["deter"].float())
            acts.append(action)
        feat = torch.stack(feats)  # (H+1, N, F)
        with wm.autocast():
            reward, collision = wm.predict(feat)
        return {"feat": feat, "deter": torch.stack(deters), "action": torch.stack(acts), "mask": mask,
                "code": torch.stack(codes) if c.manager else None, "subgoal": torch.stack(goals),
                "reward": reward.float(), "collision": collision.float()}

    # ------------------------------------------------------------------------ training
    def train_step(self, wm, start: dict) -> dict:
        """Goal autoencoder + one imagined rollout training all three levels. start: detached
        posterior states flattened to (N, ...)."""
        metrics = {f"goal_ae/{k}": v for k, v in self.goal_ae.update(start["deter"].float()).items()}
        roll = self.imagine(wm, start)
        metrics["imag/reward_max"] = float(roll["reward"].max())
        metrics["imag/collision_max"] = float(roll["collision"].max())
        metrics.update(self.train_selector(roll))
        metrics.update(self.train_worker(roll))
        if self.cfg.manager:
            metrics.update(self.train_manager(roll))
        return metrics

    def train_selector(self, roll: dict) -> dict:
        """Predictive reachability of each start's rollout -> the reachability reward -> one step
        of the selector's q(s, m) and actor (without a selector: only the reachability metric)."""
        c = self.cfg
        mask, feat = roll["mask"], roll["feat"]
        reachable = self.reachable(roll["reward"], roll["collision"])
        metrics = {"imag/reachable": float(reachable.float().mean())}
        if not c.selector:
            return metrics
        arm = mask[:, 1] > 0.5
        r = reachability_reward(arm, reachable, c.reward_arm_reachable, c.reward_arm_unreachable, c.reward_base)
        if c.selector_discount:  # the base's reward bootstraps from the next imagined state
            with torch.no_grad():
                q_next = self.selector.value("reach", self.selector_inputs(feat[1]), slow=True)
            r = bootstrap_base(r, arm, q_next, c.selector_discount)
        mu = selector_mu(c.mu_predefined, self.l_rew, c.mu_loss_scale)
        sel = self.selector.update_q(self.selector_inputs(feat[0]), mask[:, None], r, mu)
        metrics.update({f"selector/{k}": v for k, v in sel.items() if not isinstance(v, list)})
        metrics["selector/q_base"], metrics["selector/q_arm"] = sel["q_mean"]
        metrics["selector/mu"] = mu
        metrics["selector/arm_share"] = float(arm.float().mean())
        metrics["selector/reachable_given_arm"] = float(reachable[arm].float().mean()) if arm.any() else 0.0
        return metrics

    def train_worker(self, roll: dict) -> dict:
        """The worker on the rollout's K-step windows, the goal fixed in each, bootstrapped against
        the window's goal."""
        c = self.cfg
        K, J, N = c.subgoal_every, c.horizon // c.subgoal_every, roll["mask"].shape[0]
        goal, mask = roll["subgoal"], roll["mask"]  # (J, N, D), (N, M)
        win = lambda x: worker_windows(x, K)  # (K+1, J*N, ...)
        w_goal = goal[None].expand(K + 1, J, N, goal.shape[-1]).flatten(1, 2)  # (K+1, J*N, D)
        w_mask = mask[None, None].expand(K + 1, J, N, M).flatten(1, 2)
        # cat([win(feat), w_goal, w_mask], -1), (K+1, J*N, F+D+M), with each part projected once
        # by the first layers: the rollout's H+1 states (not the windows' K+1 per window, whose
        # ends repeat), one goal per window, one mask per rollout (networks.Concat)
        w_inputs = Concat([roll["feat"], goal, mask], [win, lambda y: y.flatten(0, 1)[None],
                                                       lambda y: y[None].expand(J, *y.shape).flatten(0, 1)[None]])
        w_deter = win(roll["deter"])
        w_rewards = {"task": win(roll["reward"])[1:], "collision": win(roll["collision"])[1:],
                     "goal": cosine_max(w_deter[1:], w_goal[1:])}
        acts = worker_windows(torch.cat([roll["action"], roll["action"][-1:]]), K)[:-1]  # (K, J*N, A)
        allowed = self.allowed(w_mask[:-1].reshape(-1, M)).reshape(K, J * N, -1)
        wk = self.worker.update(w_inputs, acts[:, :, None], w_rewards, allowed, embodiment=w_mask[0].argmax(-1))
        return {f"worker/{k}": v for k, v in wk.items()}

    def train_manager(self, roll: dict) -> dict:
        """The manager on the temporally abstracted trajectory (every K-th state), its rewards
        summed over each window: task, collision, and progress (to its stage goal) or exploration."""
        c = self.cfg
        H, K = c.horizon, c.subgoal_every
        mask, deter, N = roll["mask"], roll["deter"], roll["mask"].shape[0]
        idx = torch.arange(0, H + 1, K)
        # cat([feat[idx], stage goal, mask], -1), (J+1, N, F+D+M), the goal and mask projected once per rollout
        m_inputs = Concat([roll["feat"][idx], self.manager_goal(mask), mask], [None, lambda y: y[None], lambda y: y[None]])
        window_sum = lambda x: abstract_rewards(x, K)  # (J, N)
        if c.manager_reward == "progress":
            second = {"progress": window_sum(cosine_max(deter, self.manager_goal(mask[None].expand(H + 1, N, M))))}
        else:
            second = {"explore": window_sum(self.goal_ae.novelty(deter))}
        m_rewards = {"task": window_sum(roll["reward"]), "collision": window_sum(roll["collision"]), **second}
        mg = self.manager.update(m_inputs, roll["code"], m_rewards, embodiment=mask.argmax(-1))
        return {f"manager/{k}": v for k, v in mg.items()}

    # ------------------------------------------------------------------------ imitation
    def imitation_step(self, post: dict, feat: torch.Tensor, batch: dict) -> dict:
        """Imitation losses on the demonstration rows of a world-model batch (modified MMDirector).

        post: detached posterior states (B, T, ...), feat (B, T, F), batch: the replay batch as
        tensors. At step t the demo's next action is action[t + 1] (index t + 1 holds a_t); the
        subgoal target is the posterior deter K steps ahead, clipped at the end of the episode
        segment inside the sequence. Worker: the demos' arm actions; manager: the goal code of
        that target state. With worker_imitation_on=all the worker imitates the base actions too.
        The worker skips the demo steps whose action was a perturbation, not the expert's
        (batch["is_expert"] false: `mmdirector demos arm_noise=...`); the manager's target states
        are the demo's states either way.
        Each policy sees the inputs it gets in `act`: the demo's embodiment as mask only when there
        is a selector (else all ones); with a manager, the K-step target as the goal autoencoder
        passes it on (the decoded most likely code: when acting the worker only ever sees decoded
        codes, and the raw deter is far from them), without one stg2."""
        c = self.cfg
        B, T = feat.shape[:2]
        demo = batch["is_demo"].bool()[:, :-1] & ~batch["is_first"].bool()[:, 1:]  # (B, T-1) a_t known
        if not demo.any():
            return {}
        seg = batch["is_first"].long().cumsum(1)  # (B, T) segment id
        t = torch.arange(T, device=feat.device).expand(B, T)
        last = torch.stack([torch.where(seg[b] == seg[b][:, None], t[b], -1).max(-1).values for b in range(B)])
        target = torch.minimum(t + c.subgoal_every, last)[:, :-1]  # (B, T-1)
        goal = post["deter"].gather(1, target[..., None].expand(-1, -1, post["deter"].shape[-1])).float()
        action = batch["action"][:, 1:].float()  # (B, T-1, A) a_t
        mask = batch["mask"][:, 1:].float()  # (B, T-1, M) its embodiment
        # The policies imitate from the inputs they get when acting (see act): without a selector
        # the mask is all ones, without a manager the worker's goal is stg2.
        if not c.selector:
            mask = torch.ones_like(mask)
        if c.manager:
            code, subgoal = self.goal_ae.autoencode(goal)  # the code a manager should pick, what the worker then gets
        else:
            code, subgoal = None, self.stg2.expand_as(goal)
        f = feat[:, :-1]
        metrics = {}
        if c.worker_imitation > 0:
            rows = demo & (mask[..., 1] > 0.5) if c.worker_imitation_on == "arm" else demo
            if "is_expert" in batch:
                rows = rows & batch["is_expert"].bool()[:, 1:]
            if rows.any():
                inp = torch.cat([f[rows], subgoal[rows], mask[rows]], -1)
                m = self.worker.imitate(inp, action[rows][:, None], c.worker_imitation, self.allowed(mask[rows]),
                                        embodiment=mask[rows].argmax(-1))
                metrics.update({f"worker/{k}": v for k, v in m.items()})
        if c.manager_imitation > 0 and c.manager:
            inp = torch.cat([f[demo], self.manager_goal(mask[demo]), mask[demo]], -1)
            m = self.manager.imitate(inp, code[demo], c.manager_imitation, embodiment=mask[demo].argmax(-1))
            metrics.update({f"manager/{k}": v for k, v in m.items()})
        return metrics

    # ------------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        return {"goal_ae": self.goal_ae.checkpoint_state(), "selector": self.selector.checkpoint_state(),
                "manager": self.manager.checkpoint_state(), "worker": self.worker.checkpoint_state(),
                "stg1": self.stg1.clone(), "stg2": self.stg2.clone(), "l_rew": torch.tensor(self.l_rew)}

    def load_checkpoint_state(self, tree: dict):
        for k in ("goal_ae", "selector", "manager", "worker"):
            getattr(self, k).load_checkpoint_state(tree[k])
        self.stg1.copy_(tree["stg1"])
        self.stg2.copy_(tree["stg2"])
        self.l_rew = float(tree["l_rew"])
