"""The world model of the paper's equations 1 and 2: encoders, RSSM, decoders, reward and
collision predictors, the loss and the optimiser.

Observations x_t = (image, depth, proprio, rays). RGB and depth form one C = 4 channel image for
the CNN encoder and decoder; proprio and rays form one vector for an MLP encoder and decoder.
The predictors pre(r | s) and pre(c | s) are regressions trained with squared error, and their
gradients flow into the RSSM.

  loss = image_scale * ||rec(x) - x||^2 + vector_scale * ||rec(v) - v||^2
         + reward_scale * (r_hat - r)^2 + collision_scale * (c_hat - c)^2 + beta * KL_balanced

summed over pixels / vector entries, averaged over (B, T). Batches are dicts of tensors from
`mmdirector.data.replay.to_torch`: images stay uint8 until `preprocess` here.
"""
from __future__ import annotations

import contextlib
import warnings

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from mmdirector.sim import actions as action_table
from mmdirector.worldmodel.networks import MLP, ConvDecoder, ConvEncoder, init_weights, resize_images
from mmdirector.worldmodel.presets import WorldModelConfig
from mmdirector.worldmodel.rssm import RSSM, kl_balance

NUM_ACTIONS = action_table.NUM_ACTIONS
PROPRIO = 3 + NUM_ACTIONS
IMAGE_CHANNELS = 4  # RGB + depth


def cpu_has_fast_bf16() -> bool:
    """Whether oneDNN has bf16 kernels for this CPU; without them bf16 convolutions fall back to
    PyTorch's reference kernels (results/train_iteration_amp/). The check is a private torch op:
    a build without it counts as no."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def amp_on(value, device) -> bool:
    """wm.amp's bf16 choice on `device`: true / false as given (a bool or its word); auto = bf16
    on CUDA and on CPUs with oneDNN bf16 kernels (cpu_has_fast_bf16), fp32 elsewhere."""
    word = str(value).lower()
    if word != "auto":
        return word == "true"
    kind = torch.device(device).type
    return kind == "cuda" or (kind == "cpu" and cpu_has_fast_bf16())


class WorldModel(nn.Module):
    def __init__(self, cfg: WorldModelConfig, num_rays: int, device="cpu"):
        super().__init__()
        self.cfg = cfg
        self.num_rays = int(num_rays)
        self.vector_dim = PROPRIO + self.num_rays
        c = cfg
        self.image_encoder = ConvEncoder(IMAGE_CHANNELS, c.resolution, c.cnn_depth, c.act)
        self.vector_encoder = MLP(self.vector_dim, None, c.mlp_layers, c.mlp_units, c.act)
        embed_dim = self.image_encoder.out_dim + self.vector_encoder.out_dim
        self.rssm = RSSM(embed_dim, NUM_ACTIONS, c.deter, c.stoch, c.classes, c.hidden, c.act, c.unimix)
        feat = self.rssm.feat_dim
        self.image_decoder = ConvDecoder(feat, IMAGE_CHANNELS, c.resolution, c.cnn_depth, c.act)
        self.vector_decoder = MLP(feat, self.vector_dim, c.mlp_layers, c.mlp_units, c.act)
        self.reward_head = MLP(feat, 1, c.mlp_layers, c.mlp_units, c.act)
        self.collision_head = MLP(feat, 1, c.mlp_layers, c.mlp_units, c.act)
        init_weights(self)
        self.register_buffer("kl_scale", torch.tensor(float(c.kl_scale)))  # beta (adaptive option)
        self.to(device)
        self.device = torch.device(device)
        self.amp = amp_on(c.amp, self.device)  # bf16 autocast (wm.amp, auto resolved for this device)
        self.opt = torch.optim.AdamW(self.parameters(), lr=c.lr, eps=c.eps, weight_decay=c.weight_decay)
        # Plain dicts so that neither the compiled wrappers nor the part lists enter the state_dict.
        self._nets = {"image_encoder": self.image_encoder, "image_decoder": self.image_decoder}
        if c.compile:
            self._compile()
        if self.amp and self.device.type == "cpu" and not cpu_has_fast_bf16():
            warnings.warn("wm.amp=true on a CPU without oneDNN bf16 support: the convolutions fall back to slow "
                          "reference kernels (measured here: a training iteration 5.8x slower, "
                          "results/train_iteration_amp/); set wm.amp=false", stacklevel=2)
        self._part_params = {
            "encoder": [*self.image_encoder.parameters(), *self.vector_encoder.parameters()],
            "rssm": list(self.rssm.parameters()),
            "decoder": [*self.image_decoder.parameters(), *self.vector_decoder.parameters()],
            "heads": [*self.reward_head.parameters(), *self.collision_head.parameters()]}

    # -------------------------------------------------------------------------- observing
    def preprocess(self, batch: dict) -> dict:
        """Replay batch -> model inputs on self.device.

        image (B, T, H, W, 3) uint8, depth (B, T, H, W, 1) uint8 -> pixels (B, T, C, R, R) in [0, 1];
        proprio (B, T, P), rays (B, T, N) -> vector (B, T, P + N); action (B, T, A); is_first (B, T).
        """
        dev = self.device
        image = torch.cat([batch["image"], batch["depth"]], -1).to(dev)  # (B, T, H, W, C) uint8
        B, T = image.shape[:2]
        pixels = image.permute(0, 1, 4, 2, 3).flatten(0, 1).float() / 255.0  # (B*T, C, H, W)
        pixels = resize_images(pixels, self.cfg.resolution).unflatten(0, (B, T))  # (B, T, C, R, R)
        rays = batch.get("rays")
        if rays is None:
            rays = torch.zeros(B, T, 0)
        vector = torch.cat([batch["proprio"].to(dev).float(), rays.to(dev).float()], -1)  # (B, T, P + N)
        if vector.shape[-1] != self.vector_dim:
            raise ValueError(f"batch has {vector.shape[-1] - PROPRIO} rays, the model was built for {self.num_rays}")
        return {"pixels": pixels, "vector": vector, "action": batch["action"].to(dev).float(),
                "is_first": batch["is_first"].to(dev).bool()}

    def encode(self, pixels: torch.Tensor, vector: torch.Tensor) -> torch.Tensor:
        """pixels (B, T, C, R, R), vector (B, T, P + N) -> embed (B, T, E)."""
        B, T = pixels.shape[:2]
        img = self._nets["image_encoder"](pixels.flatten(0, 1)).unflatten(0, (B, T))  # (B, T, E1)
        vec = self.vector_encoder(vector)  # (B, T, E2)
        return torch.cat([img, vec.to(img.dtype)], -1)  # (B, T, E)

    def observe(self, batch: dict, state: dict | None = None) -> dict:
        """Posterior states over a replay batch: deter (B, T, D), stoch (B, T, S, K), logits (B, T, S, K).

        `state` (B, ...) continues from an earlier call; otherwise sequences start from `initial`."""
        with self.autocast():
            post, _ = self._observe(self.preprocess(batch), state)
        return post

    def _observe(self, inputs: dict, state=None):
        embed = self.encode(inputs["pixels"], inputs["vector"])  # (B, T, E)
        return self.rssm.observe(embed, inputs["action"], inputs["is_first"], state)

    # ------------------------------------------------------------------------- predicting
    def predict(self, feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """feat (..., F) -> task reward (...), collision signal (...): raw regression values."""
        reward = self.reward_head(feat).squeeze(-1).float()  # (...)
        collision = self.collision_head(feat).squeeze(-1).float()  # (...)
        return reward, collision

    def decode(self, feat: torch.Tensor) -> dict:
        """feat (..., F) -> image (..., R, R, 3), depth (..., R, R, 1) in [0, 1], vector (..., P + N)."""
        lead = feat.shape[:-1]
        pixels = self._nets["image_decoder"](feat.reshape(-1, feat.shape[-1])).float()  # (N, C, R, R)
        pixels = pixels.permute(0, 2, 3, 1).reshape(*lead, *pixels.shape[2:], IMAGE_CHANNELS)  # (..., R, R, C)
        return {"image": pixels[..., :3], "depth": pixels[..., 3:],
                "vector": self.vector_decoder(feat).float()}

    def imagine(self, state: dict, actions: torch.Tensor) -> dict:
        """Open-loop prior rollout: state (B, ...), actions (B, H, A) one-hot -> states (B, H, ...)."""
        with self.autocast():
            return self.rssm.imagine(state, actions.to(self.device).float())

    # ---------------------------------------------------------------------------- training
    def loss(self, batch: dict) -> tuple[torch.Tensor, dict, dict]:
        """Paper eq. 2 over a batch -> (scalar loss, metric tensors, post states (B, T, ...))."""
        c = self.cfg
        inputs = self.preprocess(batch)
        post, prior = self._observe(inputs)
        feat = self.rssm.feat(post)  # (B, T, F)
        B, T = feat.shape[:2]
        rec = self._nets["image_decoder"](feat.flatten(0, 1)).float()  # (B*T, C, R, R)
        target = inputs["pixels"].flatten(0, 1)  # (B*T, C, R, R)
        # the per-step sum of squares averaged over (B, T), as one fused op: mse_loss(sum) has a single
        # backward kernel where (rec - target).square().sum() makes four passes over the images (ours)
        image_loss = F.mse_loss(rec, target, reduction="sum") / (B * T)  # ()
        vector_loss = (self.vector_decoder(feat).float() - inputs["vector"]).square().sum(-1)  # (B, T)
        reward, collision = self.predict(feat)  # (B, T) each
        reward_err = (reward - batch["reward"].to(self.device).float()).square()  # (B, T)
        collision_err = (collision - batch["collision"].to(self.device).float()).square()  # (B, T)
        kl_loss, kl = kl_balance(post["logits"], prior["logits"], c.kl_balance, c.free_nats)  # (B, T)
        loss = (c.image_scale * image_loss + c.vector_scale * vector_loss.mean()
                + c.reward_scale * reward_err.mean() + c.collision_scale * collision_err.mean()
                + self.kl_scale * kl_loss.mean())
        metrics = {"loss": loss, "image_loss": image_loss, "vector_loss": vector_loss.mean(),
                   "reward_loss": reward_err.mean(), "collision_loss": collision_err.mean(),
                   "kl": kl.mean(), "kl_loss": kl_loss.mean(), "kl_scale": self.kl_scale,
                   "post_entropy": _entropy(post["logits"]), "prior_entropy": _entropy(prior["logits"])}
        if "is_demo" in batch:
            demo = batch["is_demo"].to(self.device).bool()  # (B, T)
            if demo.any():
                metrics["l_rew"] = reward_err.detach()[demo].mean()  # paper: reward loss on demos
        return loss, metrics, post

    def train_step(self, batch: dict) -> tuple[dict, dict]:
        """One optimiser step on a replay batch -> (metrics {name: float}, detached post states).

        Metrics: the loss terms, KL, entropies, l_rew (demo rows), and global / per-part gradient norms."""
        self.train()
        with self.autocast():
            loss, metrics, post = self.loss(batch)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        for name, params in self._part_params.items():
            metrics[f"grad_norm/{name}"] = _grad_norm(params)
        metrics["grad_norm"] = torch.nn.utils.clip_grad_norm_(self.parameters(), self.cfg.grad_clip)
        self.opt.step()
        if self.cfg.kl_adaptive:
            self._adapt_kl_scale(metrics["kl"].detach())
        names = list(metrics)
        values = torch.stack([metrics[n].detach().float().reshape(()) for n in names]).tolist()
        return dict(zip(names, values)), {k: v.detach() for k, v in post.items()}

    def _adapt_kl_scale(self, kl):
        """Director's multiplicative rule: beta x 1.1 above target (+10 %), / 1.1 below (-10 %)."""
        t = self.cfg.kl_target
        factor = torch.where(kl > 1.1 * t, 1.1, torch.where(kl < 0.9 * t, 1 / 1.1, 1.0))
        self.kl_scale.copy_((self.kl_scale * factor).clamp(1e-5, 1.0))

    # ----------------------------------------------------------------------- demo statistics
    @torch.no_grad()
    def observe_episodes(self, episodes: list, chunk: int = 32) -> list:
        """Posterior states of whole episodes (full history as context).

        episodes: list of episode dicts (numpy, (L, ...)) -> list of states with (L, ...) tensors."""
        from mmdirector.data.replay import episodes_to_batch, to_torch
        self.eval()
        out = []
        for i in range(0, len(episodes), chunk):
            group = episodes[i:i + chunk]
            post = self.observe(to_torch(episodes_to_batch(group), self.device))  # (b, Lmax, ...)
            for j, ep in enumerate(group):
                length = len(ep["reward"])
                out.append({k: v[j, :length].float() for k, v in post.items()})
        return out

    @torch.no_grad()
    def stage_goals(self, demo_episodes: list) -> tuple[torch.Tensor, torch.Tensor]:
        """Stage goals in deter space: the means of the posterior deter at each demo's stage_ends.

        -> stg1 (D,) (end of the base stage), stg2 (D,) (end of the arm stage = final goal)."""
        posts = self.observe_episodes(demo_episodes)
        ends = [np.asarray(ep["stage_ends"]) for ep in demo_episodes]
        stg1 = torch.stack([p["deter"][int(e[0])] for p, e in zip(posts, ends)]).mean(0)  # (D,)
        stg2 = torch.stack([p["deter"][int(e[1])] for p, e in zip(posts, ends)]).mean(0)  # (D,)
        return stg1, stg2

    @torch.no_grad()
    def reward_loss_on_demos(self, demo_episodes: list) -> float:
        """l_rew: mean per-step squared error of the reward predictor on demo episodes, posterior states."""
        posts = self.observe_episodes(demo_episodes)
        errs = []
        for p, ep in zip(posts, demo_episodes):
            with self.autocast():
                reward, _ = self.predict(self.rssm.feat(p))  # (L,)
            errs.append((reward - torch.as_tensor(ep["reward"], device=reward.device)).square())
        return float(torch.cat(errs).mean())

    # -------------------------------------------------------------------------- state dicts
    def checkpoint_state(self) -> dict:
        return {"model": self.state_dict(), "optimizer": self.opt.state_dict()}

    def load_checkpoint_state(self, tree: dict):
        self.load_state_dict(tree["model"])
        self.opt.load_state_dict(tree["optimizer"])

    # ----------------------------------------------------------------------------- helpers
    def autocast(self):
        if not self.amp:
            return contextlib.nullcontext()
        return torch.autocast(device_type=self.device.type, dtype=torch.bfloat16)

    def _compile(self):
        """Compile the convolutional parts (most of the FLOPs); the RSSM's Python time loop stays
        eager so that compilation takes seconds, not minutes."""
        self._nets = {k: torch.compile(v) for k, v in self._nets.items()}


def _grad_norm(params) -> torch.Tensor:
    grads = [p.grad.detach().float().norm() for p in params if p.grad is not None]
    return torch.stack(grads).norm() if grads else torch.zeros(())


def _entropy(logits: torch.Tensor) -> torch.Tensor:
    """Mean entropy (nats, summed over S) of categorical log-probs (..., S, K)."""
    return -(logits.exp() * logits).sum((-2, -1)).mean().detach()
