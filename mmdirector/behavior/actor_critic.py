"""One imagined actor-critic, used three times (selector, manager, worker).

The actor is a product of G categoricals with C classes each (selector 1 x 2, manager 8 x 8
codes, worker 1 x A actions), optionally masked. Two kinds share the actor, its sampling and
imitation, the critics' slow targets and the optimiser steps (_Base):
  - ActorCritic (manager, worker): a dict of state-value critics, each with its own reward,
    scale, slow target and return normaliser; the actor's loss is
    -ln pi(a|s) * sg(sum_k scale_k * adv_k) - eta * H (the paper's manager/worker equation,
    Director's REINFORCE for discrete actions);
  - QSelector (selector): one state-action critic q(s, m) trained towards
    Q = mu * r + (1 - mu) * q_slow(s, m), and the actor's loss is -ln pi(m|s) * sg(q(s, m)) - eta * H
    (the paper's selector), or one of the two forms of cfg.selector_actor that keep the policy
    following q (docs/behavior.md).
No gradient flows through the world model: inputs are detached imagined states.
"""
from __future__ import annotations

import copy

import torch
from torch import nn
from torch.nn import functional as F

from mmdirector.behavior.rewards import lambda_return
from mmdirector.worldmodel.networks import MLP, Concat, categorical_index

NEG = -1e9  # masked logit (finite, so that entropies stay finite)


class ReturnNorm(nn.Module):
    """Running 5-95 percentile range of returns; returns are divided by max(floor, range)."""

    def __init__(self, decay: float, floor: float):
        super().__init__()
        self.decay, self.floor = decay, floor
        self.register_buffer("range", torch.zeros(()))
        self.register_buffer("count", torch.zeros(()))

    def update(self, ret: torch.Tensor):
        flat = ret.detach().float().flatten()
        r = torch.quantile(flat, 0.95) - torch.quantile(flat, 0.05) if flat.numel() > 1 else flat.abs().sum()
        d = self.decay if self.count > 0 else 0.0
        self.range.copy_(d * self.range + (1 - d) * r)
        self.count += 1

    def scale(self) -> torch.Tensor:
        return torch.clamp(self.range, min=self.floor)


class _Base(nn.Module):
    """The actor and the critics' machinery shared by ActorCritic and QSelector."""
    critic_outputs = None  # outputs per critic: 1 (a state value) or the number of classes (q)

    def __init__(self, in_dim: int, groups: int, classes: int, critics: dict, cfg, entropy: float,
                 slow_every: int | None = None):
        """critics: {name: scale}; slow_every: updates between copies into the slow critics
        (default cfg.slow_every)."""
        super().__init__()
        self.slow_every = slow_every or cfg.slow_every
        self.groups, self.classes = groups, classes
        self.cfg, self.entropy_scale = cfg, entropy
        self.scales = dict(critics)
        self.actor = MLP(in_dim, groups * classes, cfg.layers, cfg.units, "elu")
        out = self.critic_outputs or classes
        self.critics = nn.ModuleDict({k: MLP(in_dim, out, cfg.layers, cfg.units, "elu") for k in critics})
        # Zero output layers: the policies start uniform and the critics at zero, so that early
        # exploration does not depend on the random initialisation.
        for net in [self.actor, *self.critics.values()]:
            nn.init.zeros_(net.out.weight)
            nn.init.zeros_(net.out.bias)
        self.slow = copy.deepcopy(self.critics).requires_grad_(False)
        self.norms = nn.ModuleDict({k: ReturnNorm(cfg.return_norm_decay, cfg.return_norm_floor) for k in critics})
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, eps=1e-6)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=cfg.critic_lr, eps=1e-6)
        self.register_buffer("updates", torch.zeros((), dtype=torch.long))

    # ------------------------------------------------------------------------------ policy
    def logits(self, inputs: torch.Tensor, mask: torch.Tensor | None = None, embodiment=None) -> torch.Tensor:
        """inputs (..., I), mask (..., C) bool of allowed classes -> log-probs (..., G, C).
        embodiment: SplitActorCritic's routing; one network ignores it."""
        logits = self.actor(inputs).unflatten(-1, (self.groups, self.classes)).float()  # (..., G, C)
        if mask is not None:
            logits = logits.masked_fill(~mask.unsqueeze(-2), NEG)
        return logits.log_softmax(-1)

    @torch.no_grad()
    def sample(self, inputs, mask=None, epsilon: float = 0.0, greedy: bool = False, embodiment=None) -> torch.Tensor:
        """One-hot action (..., G, C): the mode if greedy, else a sample; with probability epsilon
        (per group) a uniformly random allowed class instead (epsilon-greedy)."""
        logits = self.logits(inputs, mask)  # (..., G, C)
        index = logits.argmax(-1) if greedy else categorical_index(logits)
        if epsilon > 0:
            uniform = torch.zeros_like(logits) if mask is None else torch.where(
                mask.unsqueeze(-2), 0.0, NEG).expand_as(logits)
            rand = categorical_index(uniform)  # (..., G)
            explore = torch.rand(index.shape, device=index.device) < epsilon
            index = torch.where(explore, rand, index)
        return F.one_hot(index, self.classes).float()

    # ------------------------------------------------------------------------------ values
    def value(self, name: str, inputs: torch.Tensor, slow: bool = False) -> torch.Tensor:
        """The critic's output (..., critic_outputs)."""
        return (self.slow if slow else self.critics)[name](inputs).float()

    def imitate(self, inputs, actions, scale: float, mask=None, embodiment=None) -> dict:
        """Imitation (behaviour cloning) step: minimise scale * -ln pi(a | s) on demonstration
        inputs (N, I) and their actions (N, G, C) one-hot."""
        logp = (self.logits(inputs, mask) * actions).sum((-2, -1))  # (N,)
        loss = -scale * logp.mean()
        self._step_actor(loss)
        return {"imitation_loss": loss.item(), "imitation_logp": logp.mean().item()}

    def _step_critic(self, loss):
        self.critic_opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.critics.parameters(), self.cfg.grad_clip)
        self.critic_opt.step()
        self.updates += 1
        if int(self.updates) % self.slow_every == 0:
            self.slow.load_state_dict(self.critics.state_dict())

    def _step_actor(self, loss):
        self.actor_opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), self.cfg.grad_clip)
        self.actor_opt.step()

    # ------------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        return {"model": self.state_dict(), "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict()}

    def load_checkpoint_state(self, tree: dict):
        self.load_state_dict(tree["model"])
        self.actor_opt.load_state_dict(tree["actor_opt"])
        self.critic_opt.load_state_dict(tree["critic_opt"])


class ActorCritic(_Base):
    """Manager and worker: state-value critics, one per reward, and the actor's REINFORCE step.
    With cfg.entropy_target > 0 the entropy bonus is Director's adaptive one (on the normalised
    entropy, one scale per group); with cfg.advantage_norm the summed advantage is normalised by
    its running mean and std (Director's advnorm). Both keep their state in buffers, so that a
    checkpoint resumes them."""
    critic_outputs = 1
    ENT_VEL, ENT_BAND, ENT_MIN, ENT_MAX = 0.1, 0.1, 1e-5, 1e2  # Director's actent: mult, vel 0.1, thres 0.1
    ADV_DECAY = 0.99  # Director's advnorm: mean_std, decay 0.99 (variance floored at 1e-16, its max 1e8)

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.cfg.entropy_target > 0:
            self.register_buffer("entropy_scales", torch.ones(self.groups))
        if self.cfg.advantage_norm:
            self.register_buffer("advantage_moments", torch.zeros(3, dtype=torch.float64))  # mean, mean square, steps

    def _entropy_bonus(self, logits, mask, metrics):
        """The entropy term the actor loss subtracts: the fixed scale times the entropy [nats],
        or the adaptive scales times the normalised entropy per group (the scales updated first,
        as Director does)."""
        ent = -(logits.exp() * logits).sum(-1)  # (T, N, G)
        if self.cfg.entropy_target <= 0:
            return self.entropy_scale * ent.sum(-1).mean()
        allowed = torch.full(ent.shape[:-1], float(self.classes), device=ent.device) if mask is None \
            else mask.sum(-1).float()  # (T, N): the classes the mask allows
        top = allowed.clamp(min=1.0).log().unsqueeze(-1)  # (T, N, 1); 0 where one class is allowed
        norm = torch.where(top > 0, ent / top.clamp(min=1e-8), torch.zeros_like(ent))  # (T, N, G) in [0, 1]
        with torch.no_grad():
            avg, target = norm.mean((0, 1)), self.cfg.entropy_target  # (G,)
            factor = torch.where(avg < target / (1 + self.ENT_BAND), 1 + self.ENT_VEL,
                                 torch.where(avg > target * (1 + self.ENT_BAND), 1 / (1 + self.ENT_VEL), 1.0))
            self.entropy_scales.copy_((self.entropy_scales * factor).clamp(self.ENT_MIN, self.ENT_MAX))
        metrics.update(entropy_normalised=avg.mean().item(), entropy_scale=self.entropy_scales.mean().item())
        return (self.entropy_scales * norm).sum(-1).mean()

    def _normalise_advantage(self, advantage):
        m, d = self.advantage_moments, self.ADV_DECAY
        x = advantage.double()
        m[0] = d * m[0] + (1 - d) * x.mean()
        m[1] = d * m[1] + (1 - d) * x.square().mean()
        m[2] += 1
        correction = 1 - d ** m[2]
        mean = m[0] / correction
        var = (m[1] / correction - mean.square()).clamp(min=1e-16)
        return ((x - mean) / var.sqrt()).to(advantage.dtype)

    def value(self, name: str, inputs: torch.Tensor, slow: bool = False) -> torch.Tensor:
        """State value (...,)."""
        return super().value(name, inputs, slow).squeeze(-1)

    def update(self, inputs, actions, rewards: dict, mask=None, embodiment=None) -> dict:
        """One actor and critic step on an imagined trajectory.

        inputs (T + 1, N, I) detached; actions (T, N, G, C) one-hot taken at steps 0..T-1;
        rewards {name: (T, N)} received on reaching steps 1..T; mask (T, N, C) or None.
        """
        metrics = {}
        advantage = 0.0
        critic_loss = 0.0
        for name, scale in self.scales.items():
            value = self.value(name, inputs[:-1])  # (T, N); before the critic's step, so also the baseline
            with torch.no_grad():
                target = lambda_return(rewards[name], self.value(name, inputs, slow=True), self.cfg.discount,
                                       self.cfg.lam)  # (T, N)
                self.norms[name].update(target)
                part = scale * (target - value.detach()) / self.norms[name].scale()  # this critic's share of the advantage
                advantage = advantage + part
            critic_loss = critic_loss + 0.5 * (value - target).square().mean()
            metrics[f"{name}_return"] = target.mean().item()
            metrics[f"{name}_reward"] = rewards[name].mean().item()
            # what the actor sees of this critic: its return normaliser and its weighted,
            # normalised advantage (how the critics weigh against each other, beyond their returns)
            metrics[f"{name}_return_scale"] = self.norms[name].scale().item()
            metrics[f"{name}_advantage_std"] = float(part.std()) if part.numel() > 1 else 0.0
        self._step_critic(critic_loss)
        if self.cfg.advantage_norm:
            advantage = self._normalise_advantage(advantage)
        logits = self.logits(inputs[:-1], mask)  # (T, N, G, C)
        logp = (logits * actions).sum((-2, -1))  # (T, N)
        ent = -(logits.exp() * logits).sum((-2, -1))  # (T, N)
        actor_loss = -(logp * advantage.detach()).mean() - self._entropy_bonus(logits, mask, metrics)
        self._step_actor(actor_loss)
        metrics.update(critic_loss=critic_loss.item(), actor_loss=actor_loss.item(), entropy=ent.mean().item(),
                       advantage_std=float(advantage.std()) if advantage.numel() > 1 else 0.0)
        return metrics



class QSelector(_Base):
    """The selector: one state-action critic q(s, m) (C outputs) and its actor (cfg.selector_actor)."""

    def __init__(self, in_dim: int, classes: int, cfg, entropy: float, slow_every: int | None = None,
                 critic: str = "reach"):
        super().__init__(in_dim, 1, classes, {critic: 1.0}, cfg, entropy, slow_every)

    def value(self, name: str, inputs: torch.Tensor, slow: bool = False) -> torch.Tensor:
        """q values (..., C)."""
        return super().value(name, inputs, slow)

    def update_q(self, inputs, actions, reward, mu: float) -> dict:
        """One step of the selector's state-action critic and actor.

        inputs (N, I), actions (N, 1, C) one-hot, reward (N,) reachability reward, mu in [0, 1].
        """
        (name,) = self.scales
        onehot = actions[:, 0]  # (N, C)
        with torch.no_grad():
            q_slow = (self.value(name, inputs, slow=True) * onehot).sum(-1)  # (N,)
            target = mu * reward + (1 - mu) * q_slow  # (N,)
        q_all = self.value(name, inputs)  # (N, C)
        q = (q_all * onehot).sum(-1)
        critic_loss = 0.5 * (q - target).square().mean()
        self._step_critic(critic_loss)
        logits = self.logits(inputs)  # (N, 1, C)
        ent = -(logits.exp() * logits).sum((-2, -1))  # (N,)
        form = self.cfg.selector_actor
        if form == "boltzmann":  # cross-entropy to softmax(q / tau): follows the critic without saturating
            target_pi = (q_all.detach() / self.cfg.selector_temperature).softmax(-1)  # (N, C)
            policy_loss = -(target_pi * logits[:, 0]).sum(-1).mean()
        else:
            logp = (logits * actions).sum((-2, -1))  # (N,)
            weight = q.detach()  # the paper: -ln pi(m|s) sg(q(s, m)) - eta H
            if form == "baseline":  # minus sg(sum_m pi(m|s) q(s, m)): same expected gradient
                weight = weight - (logits.detach().exp()[:, 0] * q_all.detach()).sum(-1)
            policy_loss = -(logp * weight).mean()
        actor_loss = policy_loss - self.entropy_scale * ent.mean()
        self._step_actor(actor_loss)
        return {"critic_loss": critic_loss.item(), "actor_loss": actor_loss.item(), "entropy": ent.mean().item(),
                "q_mean": q_all.mean(0).tolist(), "target_mean": target.mean().item()}


class SplitActorCritic(nn.Module):
    """Fully separate networks per embodiment (the paper's modified MMDirector): the same
    interface as ActorCritic, each sample routed to the network of its `embodiment` (an index
    tensor of the inputs' leading shape: 0 base, 1 arm), which every call must give."""

    def __init__(self, make):
        super().__init__()
        self.parts = nn.ModuleList([make(), make()])  # base, arm

    @staticmethod
    def _route(embodiment):
        if embodiment is None:
            raise ValueError("SplitActorCritic: give the embodiment (0 base, 1 arm) of every sample")
        return embodiment

    @torch.no_grad()
    def sample(self, inputs, mask=None, epsilon=0.0, greedy=False, embodiment=None):
        which = self._route(embodiment)
        out = [p.sample(inputs, mask, epsilon, greedy) for p in self.parts]
        return torch.where((which == 1)[..., None, None], out[1], out[0])

    def logits(self, inputs, mask=None, embodiment=None):
        which = self._route(embodiment)
        out = [p.logits(inputs, mask) for p in self.parts]
        return torch.where((which == 1)[..., None, None], out[1], out[0])

    def update(self, inputs, actions, rewards, mask=None, embodiment=None):
        """Trajectories (T + 1, N, ...) are split by embodiment (N,) along N (fixed along T)."""
        which = self._route(embodiment)
        if isinstance(inputs, Concat):  # each network sees only its columns: lay them out once
            inputs = inputs.full()
        metrics = {}
        for e, part in enumerate(self.parts):
            cols = (which == e).nonzero().squeeze(-1)
            if len(cols) == 0:
                continue
            m = part.update(inputs[:, cols], actions[:, cols], {k: v[:, cols] for k, v in rewards.items()},
                            None if mask is None else mask[:, cols])
            metrics.update({f"{('base', 'arm')[e]}_{k}": v for k, v in m.items()})
        return metrics

    def imitate(self, inputs, actions, scale, mask=None, embodiment=None):
        which = self._route(embodiment)
        metrics = {}
        for e, part in enumerate(self.parts):
            rows = (which == e).nonzero().squeeze(-1)
            if len(rows):
                m = part.imitate(inputs[rows], actions[rows], scale, None if mask is None else mask[rows])
                metrics.update({f"{('base', 'arm')[e]}_{k}": v for k, v in m.items()})
        return metrics

    def checkpoint_state(self):
        return {"base": self.parts[0].checkpoint_state(), "arm": self.parts[1].checkpoint_state()}

    def load_checkpoint_state(self, tree):
        self.parts[0].load_checkpoint_state(tree["base"])
        self.parts[1].load_checkpoint_state(tree["arm"])
