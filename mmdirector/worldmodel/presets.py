"""World-model options and the named size presets `paper`, `cpu` and `tiny`.

A preset fixes every size (resolution included) and the replay batch shape; a command applies
`wm.<field>=value` overrides on top of it (`resolve`). The `cpu` sizes come from
benchmarks/wm_update.py on the 2-core development machine (results/wm_update.md).
"""
from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field

from mmdirector.config import ConfigError


@dataclass(frozen=True)
class WorldModelConfig:
    # sizes
    resolution: int = 64  # images are resized to resolution x resolution before the CNN
    deter: int = 1024
    stoch: int = 32
    classes: int = 32
    hidden: int = 1024
    cnn_depth: int = 64
    mlp_layers: int = 4
    mlp_units: int = 512
    act: str = "elu"
    unimix: float = 0.0
    # replay batch
    batch_size: int = 16
    seq_len: int = 64
    # loss (paper eq. 2: squared errors + beta * KL)
    kl_scale: float = 1.0  # beta
    kl_balance: float = 0.8
    kl_adaptive: bool = False  # Director: adapt beta multiplicatively towards kl_target
    kl_target: float = 3.5
    free_nats: float = 0.0
    image_scale: float = 1.0
    vector_scale: float = 1.0
    reward_scale: float = 1.0
    collision_scale: float = 1.0
    # optimiser (Director: Adam 1e-4, eps 1e-6, clip 100, decoupled weight decay 1e-2)
    lr: float = 1e-4
    eps: float = 1e-6
    grad_clip: float = 100.0
    weight_decay: float = 1e-2
    # execution
    amp: bool = False  # bf16 autocast (CPU and CUDA)
    compile: bool = False  # torch.compile the per-step networks (slow to start)

    def validate(self):
        positive = ["resolution", "deter", "stoch", "classes", "hidden", "cnn_depth", "mlp_units",
                    "batch_size", "seq_len", "lr", "eps", "grad_clip"]
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"option {name!r} must be positive, got {getattr(self, name)}")
        if self.resolution < 16:
            raise ConfigError(f"option 'resolution' must be >= 16, got {self.resolution}")
        if self.act not in ("elu", "silu"):
            raise ConfigError(f"option 'act' must be elu or silu, got {self.act!r}")
        if not 0.0 <= self.kl_balance <= 1.0:
            raise ConfigError(f"option 'kl_balance' must be in [0, 1], got {self.kl_balance}")
        if not 0.0 <= self.unimix < 1.0:
            raise ConfigError(f"option 'unimix' must be in [0, 1), got {self.unimix}")
        if self.mlp_layers < 1:
            raise ConfigError(f"option 'mlp_layers' must be >= 1, got {self.mlp_layers}")


PRESETS = {
    # Director's defaults (docs/reference.md section 2): 64 px, deter 1024, 32 x 32 latents, CNN depth 64.
    "paper": WorldModelConfig(),
    # The largest model that pre-trains on the Empty demos within 30 minutes on 2 CPU cores
    # (measured: results/wm_update.md).
    "cpu": WorldModelConfig(resolution=64, deter=512, stoch=32, classes=16, hidden=512, cnn_depth=16,
                            mlp_layers=2, mlp_units=256, batch_size=16, seq_len=32, lr=3e-4),
    # Unit tests: milliseconds per update.
    "tiny": WorldModelConfig(resolution=16, deter=32, stoch=4, classes=4, hidden=32, cnn_depth=4,
                             mlp_layers=1, mlp_units=32, batch_size=4, seq_len=8, lr=1e-3),
}


def _optional_fields(cls, name):
    """A dataclass with the fields of `cls`, each Optional and None by default (= keep the preset's)."""
    hints = typing.get_type_hints(cls)
    fields = [(f.name, typing.Optional[hints[f.name]],
               field(default=None, metadata={"help": "default: the preset's value"}))
              for f in dataclasses.fields(cls)]
    return dataclasses.make_dataclass(name, fields, frozen=True)


# `wm.<field>=value` on the command line: every WorldModelConfig field, None = the preset's value.
WorldModelOverrides = _optional_fields(WorldModelConfig, "WorldModelOverrides")
WorldModelOverrides.__module__ = __name__


def resolve(preset: str, overrides=None) -> WorldModelConfig:
    """The preset's WorldModelConfig with the non-None fields of `overrides` applied, validated."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; valid: {', '.join(PRESETS)}")
    cfg = PRESETS[preset]
    if overrides is not None:
        changes = {k: v for k, v in dataclasses.asdict(overrides).items() if v is not None}
        cfg = dataclasses.replace(cfg, **changes)
    cfg.validate()
    return cfg
