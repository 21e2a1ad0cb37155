"""Director's goal autoencoder: deter (D) -> G x C categorical code (straight-through) -> deter.

The manager chooses codes; the decoder turns them into latent subgoals in deter space. Trained on
replay posterior deters, independently of the policies: squared reconstruction error (summed over
D) + kl_scale * KL(q(z | s) || uniform). With kl_target > 0 the scale adapts as in Director:
x 1.1 while the KL is more than 10 % above kl_target nats, / 1.1 while more than 10 % below,
clipped to [1e-5, 1] (a buffer, so it is checkpointed).
"""
from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from mmdirector.worldmodel.networks import MLP, straight_through_onehot


class GoalAutoencoder(nn.Module):
    def __init__(self, deter_dim: int, groups: int, classes: int, units: int, layers: int, lr: float,
                 kl_scale: float, kl_target: float = 0.0):
        super().__init__()
        self.groups, self.classes, self.kl_target = groups, classes, kl_target
        self.register_buffer("kl_scale", torch.tensor(float(kl_scale)))
        self.encoder = MLP(deter_dim, groups * classes, layers, units, "elu")
        self.decoder = MLP(groups * classes, deter_dim, layers, units, "elu")
        nn.init.zeros_(self.encoder.out.weight)  # codes start uniform
        nn.init.zeros_(self.encoder.out.bias)
        self.opt = torch.optim.Adam(self.parameters(), lr=lr, eps=1e-6)

    def encode(self, deter: torch.Tensor) -> torch.Tensor:
        """(..., D) -> log-probs (..., G, C)."""
        return self.encoder(deter).unflatten(-1, (self.groups, self.classes)).float().log_softmax(-1)

    def sample(self, logits: torch.Tensor) -> torch.Tensor:
        """Straight-through one-hot sample (..., G, C)."""
        return straight_through_onehot(logits)

    def decode(self, code: torch.Tensor) -> torch.Tensor:
        """(..., G, C) one-hot codes -> subgoal (..., D)."""
        return self.decoder(code.flatten(-2))

    def loss(self, deter: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """deter (N, D) detached -> scalar loss and metrics."""
        logits = self.encode(deter)  # (N, G, C)
        recon = self.decode(self.sample(logits))  # (N, D)
        rec = (recon - deter).square().sum(-1).mean()
        kl = (logits.exp() * (logits + math.log(self.classes))).sum((-2, -1)).mean()
        return rec + self.kl_scale * kl, {"goal_rec": rec.item(), "goal_kl": kl.item(),
                                          "goal_kl_scale": self.kl_scale.item()}

    def update(self, deter: torch.Tensor) -> dict:
        loss, metrics = self.loss(deter.detach())
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.parameters(), 100.0)
        self.opt.step()
        if self.kl_target > 0:
            kl, t = metrics["goal_kl"], self.kl_target
            factor = 1.1 if kl > 1.1 * t else 1 / 1.1 if kl < 0.9 * t else 1.0
            self.kl_scale.copy_((self.kl_scale * factor).clamp(1e-5, 1.0))
        return metrics

    @torch.no_grad()
    def autoencode(self, deter: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The most likely code (..., G, C) of deter (..., D) and its decoding (..., D): the
        subgoal a manager that picks this code hands the worker."""
        code = F.one_hot(self.encode(deter).argmax(-1), self.classes).float()
        return code, self.decode(code)

    @torch.no_grad()
    def novelty(self, deter: torch.Tensor) -> torch.Tensor:
        """Director's exploration reward: reconstruction error of the most likely code. (..., D) -> (...)."""
        return (self.autoencode(deter)[1] - deter).square().mean(-1)

    @torch.no_grad()
    def relative_error(self, deter: torch.Tensor) -> float:
        """Squared reconstruction error of the most likely codes of deter (N, D) over the states'
        variance (both summed over D): 0 perfect, 1 no better than their mean."""
        variance = (deter - deter.mean(0)).square().sum(-1).mean()
        return float((self.autoencode(deter)[1] - deter).square().sum(-1).mean() / variance)

    def checkpoint_state(self) -> dict:
        return {"model": self.state_dict(), "opt": self.opt.state_dict()}

    def load_checkpoint_state(self, tree: dict):
        model = dict(tree["model"])
        model.setdefault("kl_scale", self.kl_scale.clone())  # checkpoints before the adaptive scale: fixed
        self.load_state_dict(model)
        self.opt.load_state_dict(tree["opt"])
