"""World-model options and the named size presets `paper`, `cpu` and `tiny`.

A preset fixes every size (resolution included) and the replay batch shape; a command applies
`wm.<field>=value` overrides on top of it (`resolve`). The `cpu` sizes come from
benchmarks/wm_update.py on the 2-core development machine (results/wm_update.md).
"""
from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field

from mmdirector.config import ConfigError, option


AMP_VALUES = ("true", "false", "auto")  # wm.amp (a JSON true / false of older run folders reads as "true" / "false")


@dataclass(frozen=True)
class WorldModelConfig:
    # sizes
    resolution: int = option(64, "images are resized to resolution x resolution before the CNN")
    deter: int = option(1024, "RSSM deterministic state size (Director: 1024)")
    stoch: int = option(32, "RSSM stochastic state: number of categorical variables (Director: 32)")
    classes: int = option(32, "RSSM stochastic state: classes per variable (Director: 32)")
    hidden: int = option(1024, "RSSM hidden layer width (Director: 1024)")
    cnn_depth: int = option(64, "CNN encoder / decoder base channel count (Director: 64)")
    mlp_layers: int = option(4, "layers of the vector encoder and the prediction heads (Director: 4)")
    mlp_units: int = option(512, "units of the vector encoder and the prediction heads (Director: 512)")
    act: str = option("elu", "activation: elu (Director) or silu")
    unimix: float = option(0.0, "mix of the uniform distribution into the latent categoricals (0 = Director's)")
    # replay batch
    batch_size: int = option(16, "sequences per batch (Director: 16)")
    seq_len: int = option(64, "steps per sequence (Director: 64)")
    # loss (paper eq. 2: squared errors + beta * KL)
    kl_scale: float = option(1.0, "beta, the KL weight (paper eq. 2)")
    kl_balance: float = option(0.8, "KL balance between prior and posterior (Director: 0.8)")
    kl_adaptive: bool = option(False, "adapt beta multiplicatively towards kl_target (Director)")
    kl_target: float = option(3.5, "the KL target [nats] of kl_adaptive (Director: 3.5)")
    free_nats: float = option(0.0, "free nats of the KL (Director: 0)")
    image_scale: float = option(1.0, "weight of the image reconstruction loss")
    vector_scale: float = option(1.0, "weight of the proprioception / rays reconstruction loss")
    reward_scale: float = option(1.0, "weight of the task-reward predictor's squared error")
    collision_scale: float = option(1.0, "weight of the collision predictor's squared error")
    # optimiser (Director: Adam 1e-4, eps 1e-6, clip 100, decoupled weight decay 1e-2)
    lr: float = option(1e-4, "world-model Adam learning rate (Director: 1e-4)")
    eps: float = option(1e-6, "Adam epsilon (Director: 1e-6)")
    grad_clip: float = option(100.0, "global-norm gradient clip (Director: 100)")
    weight_decay: float = option(1e-2, "decoupled weight decay (Director: 1e-2)")
    # execution
    amp: str = option("auto", "bf16 autocast of the world model and of the behaviour networks: true, false or auto "
                      "(bf16 on CUDA and on CPUs with oneDNN bf16 kernels, fp32 elsewhere, where bf16 is slower); "
                      "a run stores what auto chose when it is created (worldmodel.json) and keeps it")
    compile: bool = option(False, "torch.compile the per-step networks (slow to start)")

    def validate(self):
        positive = ["resolution", "deter", "stoch", "classes", "hidden", "cnn_depth", "mlp_units",
                    "batch_size", "seq_len", "lr", "eps", "grad_clip"]
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"option 'wm.{name}' must be positive, got {getattr(self, name)}")
        if self.resolution < 16:
            raise ConfigError(f"option 'wm.resolution' must be >= 16, got {self.resolution}")
        if self.act not in ("elu", "silu"):
            raise ConfigError(f"option 'wm.act' must be elu or silu, got {self.act!r}")
        if not 0.0 <= self.kl_balance <= 1.0:
            raise ConfigError(f"option 'wm.kl_balance' must be in [0, 1], got {self.kl_balance}")
        if not 0.0 <= self.unimix < 1.0:
            raise ConfigError(f"option 'wm.unimix' must be in [0, 1), got {self.unimix}")
        if str(self.amp).lower() not in AMP_VALUES:
            raise ConfigError(f"option 'wm.amp' must be one of {', '.join(AMP_VALUES)}, got {self.amp!r}")
        if self.mlp_layers < 1:
            raise ConfigError(f"option 'wm.mlp_layers' must be >= 1, got {self.mlp_layers}")


PRESETS = {
    # Director's defaults (docs/reference.md section 2): 64 px, deter 1024, 32 x 32 latents, CNN depth 64.
    "paper": WorldModelConfig(),
    # The largest model that pre-trains on the Empty demos within 30 minutes on 2 CPU cores
    # (measured: results/wm_update.md).
    "cpu": WorldModelConfig(resolution=64, deter=512, stoch=32, classes=16, hidden=512, cnn_depth=16,
                            mlp_layers=2, mlp_units=256, batch_size=16, seq_len=32, lr=3e-4),
    # Unit tests: milliseconds per update.
    # (amp false: the tests give the same numbers on every CPU kind)
    "tiny": WorldModelConfig(resolution=16, deter=32, stoch=4, classes=4, hidden=32, cnn_depth=4,
                             mlp_layers=1, mlp_units=32, batch_size=4, seq_len=8, lr=1e-3, amp="false"),
}


def optional_fields(cls, name, only=None, note="default: the preset's value"):
    """A dataclass with the fields of `cls` (those named in `only`, if given), each Optional and
    None by default (= keep the preset's, or what `note` says), with the field's help and the note."""
    hints = typing.get_type_hints(cls)
    fields = [(f.name, typing.Optional[hints[f.name]],
               field(default=None, metadata={"help": (f.metadata.get("help", "") + "; " if f.metadata.get("help") else "")
                                                     + note}))
              for f in dataclasses.fields(cls) if only is None or f.name in only]
    return dataclasses.make_dataclass(name, fields, frozen=True)


# `wm.<field>=value` on the command line: every WorldModelConfig field, None = the preset's value.
WorldModelOverrides = optional_fields(WorldModelConfig, "WorldModelOverrides")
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
