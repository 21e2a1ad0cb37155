"""Director's goal autoencoder: deter (D) -> G x C categorical code (straight-through) -> deter.

The manager chooses codes; the decoder turns them into latent subgoals in deter space. Trained on
replay posterior deters, independently of the policies: squared reconstruction error (summed over
D) + kl_scale * KL(q(z | s) || uniform).
"""
from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from mmdirector.worldmodel.networks import MLP


class GoalAutoencoder(nn.Module):
    def __init__(self, deter_dim: int, groups: int, classes: int, units: int, layers: int, lr: float,
                 kl_scale: float):
        super().__init__()
        self.groups, self.classes, self.kl_scale = groups, classes, kl_scale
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
        probs = logits.exp()
        onehot = F.one_hot(torch.distributions.Categorical(logits=logits).sample(), self.classes).float()
        return onehot + probs - probs.detach()

    def decode(self, code: torch.Tensor) -> torch.Tensor:
        """(..., G, C) one-hot codes -> subgoal (..., D)."""
        return self.decoder(code.flatten(-2))

    def loss(self, deter: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """deter (N, D) detached -> scalar loss and metrics."""
        logits = self.encode(deter)  # (N, G, C)
        recon = self.decode(self.sample(logits))  # (N, D)
        rec = (recon - deter).square().sum(-1).mean()
        kl = (logits.exp() * (logits + math.log(self.classes))).sum((-2, -1)).mean()
        return rec + self.kl_scale * kl, {"goal_rec": rec.item(), "goal_kl": kl.item()}

    def update(self, deter: torch.Tensor) -> dict:
        loss, metrics = self.loss(deter.detach())
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.parameters(), 100.0)
        self.opt.step()
        return metrics

    @torch.no_grad()
    def novelty(self, deter: torch.Tensor) -> torch.Tensor:
        """Director's exploration reward: reconstruction error of the most likely code. (..., D) -> (...)."""
        code = F.one_hot(self.encode(deter).argmax(-1), self.classes).float()
        return (self.decode(code) - deter).square().mean(-1)

    def checkpoint_state(self) -> dict:
        return {"model": self.state_dict(), "opt": self.opt.state_dict()}

    def load_checkpoint_state(self, tree: dict):
        self.load_state_dict(tree["model"])
        self.opt.load_state_dict(tree["opt"])
