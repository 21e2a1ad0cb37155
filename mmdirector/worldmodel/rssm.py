"""Recurrent state-space model (RSSM) with discrete latents, as in DreamerV2 / Director.

A state is a dict of tensors:
  deter  (..., D)     deterministic GRU state: the goal space of everything that compares states
  stoch  (..., S, K)  one-hot sample of S categorical variables with K classes (straight-through)
  logits (..., S, K)  the logits that stoch was drawn from

  dynamics model (prior)          img_step: (s_{t-1}, a_{t-1})      -> s_t
  representation model (post.)    obs_step: (s_{t-1}, a_{t-1}, e_t) -> s_t, with the prior's deter

Features for heads and policies: feat = concat(deter, flattened stoch), F = D + S * K.
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from mmdirector.worldmodel.networks import dense, straight_through_onehot


class LayerNormGRU(nn.Module):
    """Director's GRU cell: one linear layer over [input, deter], LayerNorm, update bias -1.

    (B, I), (B, D) -> (B, D). The recurrent state stays float32 under bf16 autocast.
    """

    def __init__(self, in_dim: int, deter: int):
        super().__init__()
        self.linear = nn.Linear(in_dim + deter, 3 * deter, bias=False)
        self.norm = nn.LayerNorm(3 * deter, eps=1e-3)

    def forward(self, x, deter):
        parts = self.norm(self.linear(torch.cat([x, deter.to(x.dtype)], -1))).float()  # (B, 3D)
        reset, cand, update = parts.chunk(3, -1)  # (B, D) each
        reset = torch.sigmoid(reset)
        cand = torch.tanh(reset * cand)
        update = torch.sigmoid(update - 1.0)
        return update * cand + (1.0 - update) * deter.float()  # (B, D) float32 even under autocast


class RSSM(nn.Module):
    def __init__(self, embed_dim: int, action_dim: int, deter: int, stoch: int, classes: int,
                 hidden: int, act: str = "elu", unimix: float = 0.0):
        super().__init__()
        self.deter_dim, self.stoch_dim, self.classes = deter, stoch, classes
        self.action_dim = action_dim
        self.unimix = unimix
        self.feat_dim = deter + stoch * classes
        self.img_in = dense(stoch * classes + action_dim, hidden, act)
        self.gru = LayerNormGRU(hidden, deter)
        self.img_out = nn.Sequential(dense(deter, hidden, act), nn.Linear(hidden, stoch * classes))
        self.obs_out = nn.Sequential(dense(deter + embed_dim, hidden, act), nn.Linear(hidden, stoch * classes))
        self.initial_deter = nn.Parameter(torch.zeros(deter))  # learned initial state (Director)

    # ------------------------------------------------------------------------------ states
    def initial(self, batch_size: int) -> dict:
        """The learned initial state, stoch = the prior's mode there. deter (B, D), stoch (B, S, K)."""
        deter = torch.tanh(self.initial_deter).expand(batch_size, -1)  # (B, D)
        logits = self.logits(self.img_out(deter))  # (B, S, K)
        stoch = F.one_hot(logits.argmax(-1), self.classes).to(logits.dtype)  # (B, S, K)
        return {"deter": deter, "stoch": stoch, "logits": logits}

    def feat(self, state: dict) -> torch.Tensor:
        """concat(deter, flattened stoch): (..., D), (..., S, K) -> (..., F)."""
        stoch = state["stoch"].flatten(-2)  # (..., S*K)
        return torch.cat([state["deter"], stoch.to(state["deter"].dtype)], -1)  # (..., F)

    # ------------------------------------------------------------------------------- steps
    def img_step(self, state: dict, action: torch.Tensor) -> dict:
        """Dynamics model (prior): state with (B, ...) tensors, action (B, A) one-hot -> prior state."""
        deter = self._deter_step(state, action)  # (B, D)
        logits = self.logits(self.img_out(deter))  # (B, S, K)
        return {"deter": deter, "stoch": self.sample(logits), "logits": logits}

    def obs_step(self, state: dict, action: torch.Tensor, embed: torch.Tensor,
                 is_first: torch.Tensor | None = None) -> tuple[dict, dict]:
        """Representation model: (B, ...) state, action (B, A) = a_{t-1}, embed (B, E), is_first (B,)
        bool -> (posterior, prior) states. Where is_first, the state restarts from `initial` with a
        zero action. Both share deter (the GRU step does not see x_t)."""
        post = self._post_step(state, action, embed, is_first)
        return post, self.prior(post["deter"])

    def _post_step(self, state, action, embed, is_first=None, initial=None) -> dict:
        if is_first is not None:
            init = self.initial(action.shape[0]) if initial is None else initial
            state, action = _reset(state, action, is_first, init)
        deter = self._deter_step(state, action)  # (B, D)
        x = torch.cat([deter, embed.to(deter.dtype)], -1)  # (B, D + E)
        logits = self.logits(self.obs_out(x))  # (B, S, K)
        return {"deter": deter, "stoch": self.sample(logits), "logits": logits}

    def prior(self, deter: torch.Tensor) -> dict:
        """The dynamics model's distribution at given deter states: (..., D) -> prior state (...)."""
        logits = self.logits(self.img_out(deter))  # (..., S, K)
        return {"deter": deter, "stoch": self.sample(logits), "logits": logits}

    def _deter_step(self, state: dict, action: torch.Tensor) -> torch.Tensor:
        stoch = state["stoch"].flatten(-2).to(action.dtype)  # (B, S*K)
        x = self.img_in(torch.cat([stoch, action], -1))  # (B, hidden)
        return self.gru(x, state["deter"])  # (B, D)

    # --------------------------------------------------------------------------- sequences
    def observe(self, embed: torch.Tensor, action: torch.Tensor, is_first: torch.Tensor,
                state: dict | None = None) -> tuple[dict, dict]:
        """embed (B, T, E), action (B, T, A) = a_{t-1}, is_first (B, T) -> post, prior with (B, T, ...).

        The prior's deter equals the posterior's; its logits are computed for all steps at once
        after the loop (one big matmul instead of T small ones)."""
        init = self.initial(embed.shape[0])
        state = init if state is None else state
        posts = []
        for t in range(embed.shape[1]):
            state = self._post_step(state, action[:, t], embed[:, t], is_first[:, t], init)
            posts.append(state)
        post = stack_states(posts)
        return post, self.prior(post["deter"])

    def imagine(self, state: dict, actions: torch.Tensor) -> dict:
        """Open-loop prior rollout: state (B, ...), actions (B, H, A) -> states (B, H, ...), where
        step h is the state reached by actions[:, h]."""
        states = []
        for h in range(actions.shape[1]):
            state = self.img_step(state, actions[:, h])
            states.append(state)
        return stack_states(states)

    # ----------------------------------------------------------------------- distributions
    def sample(self, logits: torch.Tensor) -> torch.Tensor:
        """One-hot categorical sample with straight-through gradients: (..., S, K) -> (..., S, K).

        Forward value: the one-hot sample; gradient: that of the probabilities."""
        return straight_through_onehot(logits)  # (..., S, K)

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """(..., S*K) -> (..., S, K) float32 log-probabilities, mixed with 'unimix' uniform."""
        logits = x.float().unflatten(-1, (self.stoch_dim, self.classes))  # (..., S, K)
        if self.unimix > 0:
            probs = (1 - self.unimix) * logits.softmax(-1) + self.unimix / self.classes
            return probs.log()
        return logits.log_softmax(-1)



def kl_balance(post_logits: torch.Tensor, prior_logits: torch.Tensor, balance: float = 0.8,
               free_nats: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """KL balancing (DreamerV2): balance * KL(sg(post) || prior) + (1 - balance) * KL(post || sg(prior)).

    post_logits, prior_logits (..., S, K) log-probabilities -> (loss (...), kl value (...)), the
    KL summed over the S variables; free_nats clips each term from below (0 = off).
    """
    kl_dyn = categorical_kl(post_logits.detach(), prior_logits)  # (...) trains the prior
    kl_rep = categorical_kl(post_logits, prior_logits.detach())  # (...) trains the posterior
    if free_nats > 0:
        kl_dyn, kl_rep = kl_dyn.clamp(min=free_nats), kl_rep.clamp(min=free_nats)
    loss = balance * kl_dyn + (1 - balance) * kl_rep
    return loss, categorical_kl(post_logits, prior_logits).detach()


def categorical_kl(p_logits: torch.Tensor, q_logits: torch.Tensor) -> torch.Tensor:
    """KL(p || q) of S independent categoricals: (..., S, K) log-probs -> (...)."""
    p_logp = p_logits.log_softmax(-1)
    q_logp = q_logits.log_softmax(-1)
    return (p_logp.exp() * (p_logp - q_logp)).sum((-2, -1))


def stack_states(states: list[dict], dim: int = 1) -> dict:
    """List over time of states with (B, ...) tensors -> one state with (B, T, ...) tensors."""
    return {k: torch.stack([s[k] for s in states], dim) for k in states[0]}


def _reset(state: dict, action: torch.Tensor, is_first: torch.Tensor, init: dict):
    """Where is_first (B,): the initial state and a zero action."""
    is_first = is_first.bool()
    keep = (~is_first).to(action.dtype)  # (B,)
    state = {k: _blend(state[k], init[k], is_first) for k in init}
    return state, action * keep[:, None]


def _blend(x, init, is_first):
    """Where is_first (B,), take init (B, ...), else x (B, ...)."""
    mask = is_first.reshape(-1, *([1] * (x.dim() - 1)))
    return torch.where(mask, init.to(x.dtype), x)
