"""Building blocks of the world model: dense layers with LayerNorm, an MLP, a CNN image encoder
and its mirror-image decoder.

As in Director, every hidden layer is Linear (no bias) -> LayerNorm -> activation; the last
layer of a head is a plain Linear. Images enter as (..., C, H, W) floats in [0, 1]; the encoder
is Director's stack of 4x4 stride-2 "valid" convolutions (64 px -> 31 -> 14 -> 6 -> 2), the
decoder mirrors it with transposed convolutions back to the exact input size. Both keep their
maps channels-last in memory (2-3x faster convolutions on CPU, and what tensor cores want); the
tensors are still indexed (N, C, H, W).
"""
from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

ACTIVATIONS = {"elu": nn.ELU, "silu": nn.SiLU}


def activation(name: str) -> nn.Module:
    if name not in ACTIVATIONS:
        raise ValueError(f"unknown activation {name!r}; valid: {', '.join(ACTIVATIONS)}")
    return ACTIVATIONS[name]()


def dense(in_dim: int, out_dim: int, act: str) -> nn.Sequential:
    """Linear -> LayerNorm -> activation (Director's hidden layer)."""
    return nn.Sequential(nn.Linear(in_dim, out_dim, bias=False), nn.LayerNorm(out_dim, eps=1e-3),
                         activation(act))


class MLP(nn.Module):
    """`layers` hidden dense layers of `units`, then an optional linear output of `out_dim`.

    (..., in_dim) -> (..., out_dim), or (..., units) when out_dim is None.
    """

    def __init__(self, in_dim: int, out_dim: int | None, layers: int, units: int, act: str):
        super().__init__()
        mods = []
        for i in range(layers):
            mods.append(dense(in_dim if i == 0 else units, units, act))
        self.hidden = nn.Sequential(*mods)
        last = units if layers else in_dim
        self.out = nn.Linear(last, out_dim) if out_dim is not None else None
        self.out_dim = out_dim if out_dim is not None else last

    amp = False  # bf16 autocast around this MLP alone, its output back in fp32 (set_amp: the behaviour networks)

    def forward(self, x):
        if self.amp:
            with torch.autocast(device_type=x.device.type, dtype=torch.bfloat16):
                y = self._forward(x)
            return y.float()
        return self._forward(x)

    def _forward(self, x):
        if isinstance(x, Concat):
            if len(self.hidden):  # the first dense layer projects each part at its own shape
                linear, norm, act = self.hidden[0]
                x = act(norm(x.project(linear.weight)))
                for layer in list(self.hidden)[1:]:
                    x = layer(x)  # (..., units)
            else:
                x = x.full()
        else:
            x = self.hidden(x)  # (..., units)
        return self.out(x) if self.out is not None else x  # (..., out_dim)


class Concat:
    """cat(parts, -1) laid out to a common shape, kept apart until a dense layer meets it.

    Each part is a tensor with a `spread`: a map along its leading axes only (windowing,
    broadcasting, indexing) onto the concatenation's leading shape. Such a map commutes with a
    dense layer's projection, so an MLP projects every part at its own, smaller shape and spreads
    the projections (`project`): the same sums as projecting the concatenation, in fewer FLOPs
    where a part repeats along the leading axes (the worker's windows: one goal per window, the
    rollout's states shared by two windows; the manager's one stage goal). Autograd sums the
    gradients of repeated rows the same way. `x[i]` indexes the leading axes of the result.
    """

    def __init__(self, parts, spreads=None, indices=()):
        self.parts = list(parts)
        self.spreads = list(spreads) if spreads is not None else [None] * len(self.parts)
        if len(self.spreads) != len(self.parts):
            raise ValueError(f"Concat: {len(self.parts)} parts but {len(self.spreads)} spreads")
        self.indices = tuple(indices)  # applied in turn to the leading axes of the laid-out result

    @property
    def device(self):
        return self.parts[0].device

    def __getitem__(self, index):
        return Concat(self.parts, self.spreads, self.indices + (index,))

    def _indexed(self, out):
        for index in self.indices:
            out = out[index]
        return out

    def _spread(self, values) -> list:
        return [spread(v) if spread is not None else v for v, spread in zip(values, self.spreads)]

    def _lay_out(self, values):
        out = None
        for v in self._spread(values):
            out = v if out is None else out + v  # broadcasts where a spread leaves an axis at 1
        return self._indexed(out)

    def project(self, weight):
        """cat(parts) @ weight.T (weight: (out, sum of the parts' widths)), one part at a time.
        Under autocast the partial products are summed in fp32, as one product's accumulator
        would, and the sum is rounded once to the autocast dtype, the dtype one product returns."""
        start, values, dtype = 0, [], None
        for p in self.parts:
            v = F.linear(p, weight[:, start:start + p.shape[-1]])
            if v.dtype in (torch.bfloat16, torch.float16):
                dtype, v = v.dtype, v.float()
            values.append(v)
            start += p.shape[-1]
        if start != weight.shape[1]:
            raise ValueError(f"Concat: parts {start} wide, the layer takes {weight.shape[1]}")
        out = self._lay_out(values)
        return out if dtype is None else out.to(dtype)

    def full(self) -> torch.Tensor:
        """The concatenation itself (..., sum of widths)."""
        laid = self._spread(self.parts)
        lead = torch.broadcast_shapes(*(v.shape[:-1] for v in laid))
        return self._indexed(torch.cat([v.expand(*lead, v.shape[-1]) for v in laid], -1))


def set_amp(module: nn.Module, on: bool):
    """bf16 autocast (on) or fp32 for every MLP inside module: their matmuls in bf16, their
    outputs and everything computed from them (losses, returns, normalisers) in fp32."""
    for m in module.modules():
        if isinstance(m, MLP):
            m.amp = bool(on)


class ChannelNorm(nn.Module):
    """LayerNorm over the channel axis of (N, C, H, W) maps (Director's norm on conv layers)."""

    def __init__(self, channels: int):
        super().__init__()
        self.norm = nn.LayerNorm(channels, eps=1e-3)

    def forward(self, x):
        x = x.permute(0, 2, 3, 1)  # (N, H, W, C)
        return self.norm(x).permute(0, 3, 1, 2)  # (N, C, H, W)


def conv_sizes(resolution: int, kernel: int = 4, stride: int = 2) -> list[int]:
    """Spatial sizes through the encoder: [resolution, ..., last], stopping while the map is >= 2.

    64 -> [64, 31, 14, 6, 2]; 32 -> [32, 15, 6, 2]; 16 -> [16, 7, 2].
    """
    sizes = [int(resolution)]
    while (sizes[-1] - kernel) // stride + 1 >= 2:
        sizes.append((sizes[-1] - kernel) // stride + 1)
    if len(sizes) < 2:
        raise ValueError(f"resolution {resolution} is too small for the CNN encoder (need >= {kernel + stride})")
    return sizes


class ConvEncoder(nn.Module):
    """(N, C, H, W) in [0, 1] -> (N, E) with E = last channels * last size ** 2.

    Stage i has depth * 2**i channels, kernel 4, stride 2, valid padding, ChannelNorm, activation.
    """

    def __init__(self, channels: int, resolution: int, depth: int, act: str):
        super().__init__()
        self.sizes = conv_sizes(resolution)
        mods, in_ch = [], channels
        for i in range(len(self.sizes) - 1):
            out_ch = depth * 2 ** i
            mods += [nn.Conv2d(in_ch, out_ch, 4, 2, bias=False), ChannelNorm(out_ch), activation(act)]
            in_ch = out_ch
        self.net = nn.Sequential(*mods).to(memory_format=torch.channels_last)
        self.out_channels = in_ch
        self.out_dim = in_ch * self.sizes[-1] ** 2

    def forward(self, x):
        x = (x - 0.5).contiguous(memory_format=torch.channels_last)  # (N, C, H, W) centred
        x = self.net(x)  # (N, C', h, w)
        return x.flatten(1)  # (N, E)


class ConvDecoder(nn.Module):
    """(N, F) -> (N, C, H, W) in [0, 1]: a linear layer to the encoder's last map, then transposed
    4x4 stride-2 convolutions whose output_padding restores each encoder size exactly; sigmoid."""

    def __init__(self, feat_dim: int, channels: int, resolution: int, depth: int, act: str):
        super().__init__()
        sizes = conv_sizes(resolution)
        stages = len(sizes) - 1
        self.start_ch = depth * 2 ** (stages - 1)
        self.start_size = sizes[-1]
        self.linear = nn.Linear(feat_dim, self.start_ch * self.start_size ** 2)
        mods, in_ch = [], self.start_ch
        for i in reversed(range(stages)):
            size_in, size_out = sizes[i + 1], sizes[i]
            pad = size_out - ((size_in - 1) * 2 + 4)  # 0 or 1: what the encoder's floor dropped
            last = i == 0
            out_ch = channels if last else depth * 2 ** (i - 1)
            mods.append(nn.ConvTranspose2d(in_ch, out_ch, 4, 2, output_padding=pad, bias=last))
            if not last:
                mods += [ChannelNorm(out_ch), activation(act)]
            in_ch = out_ch
        self.net = nn.Sequential(*mods).to(memory_format=torch.channels_last)

    def forward(self, feat):
        x = self.linear(feat)  # (N, C0 * s * s)
        x = x.reshape(-1, self.start_ch, self.start_size, self.start_size)  # (N, C0, s, s)
        x = x.contiguous(memory_format=torch.channels_last)
        return torch.sigmoid(self.net(x))  # (N, C, H, W)


def categorical_index(logits: torch.Tensor) -> torch.Tensor:
    """A sample of the categorical distribution whose log-probabilities (up to a constant) are
    `logits` (..., K) -> indices (...), by the Gumbel-max trick.

    The Gumbel noise is -log(-log U), U uniform: the same distribution as torch's
    -log(Exponential(1)) and Categorical.sample (multinomial), and several times faster than either
    on a CPU at the sizes of an update (benchmarks/sampling.py, results/sampling_*.md)."""
    logits = logits.detach().float()  # in fp32: bf16 noise would be coarse, capped and tie-prone
    u = torch.rand_like(logits).clamp_(min=torch.finfo(torch.float32).tiny)  # (..., K)
    return (logits - (-u.log()).log()).argmax(-1)  # (...)


def straight_through_onehot(logits: torch.Tensor) -> torch.Tensor:
    """A one-hot categorical sample (..., K) of log-probabilities `logits` (..., K) with
    straight-through gradients: forward value exactly the one-hot sample, gradient that of the
    probabilities (the RSSM's latents, the goal autoencoder's codes)."""
    probs = logits.softmax(-1)  # (..., K)
    onehot = F.one_hot(categorical_index(logits), logits.shape[-1]).to(probs.dtype)  # (..., K)
    return onehot + (probs - probs.detach())


def resize_images(x: torch.Tensor, resolution: int) -> torch.Tensor:
    """(N, C, H, W) -> (N, C, resolution, resolution), area-averaged when shrinking."""
    if x.shape[-1] == resolution and x.shape[-2] == resolution:
        return x
    mode = "area" if x.shape[-1] > resolution else "bilinear"
    return F.interpolate(x, size=(resolution, resolution), mode=mode)


def param_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def init_weights(module: nn.Module):
    """Truncated-normal fan-average init for dense and conv weights (Director's default), zero bias."""
    for m in module.modules():
        if isinstance(m, (nn.Linear, nn.Conv2d, nn.ConvTranspose2d)):
            fan_in, fan_out = nn.init._calculate_fan_in_and_fan_out(m.weight)
            std = math.sqrt(1.0 / ((fan_in + fan_out) / 2)) / 0.87962566103423978
            nn.init.trunc_normal_(m.weight, 0.0, std, -2 * std, 2 * std)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
