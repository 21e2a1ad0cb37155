"""The world model (paper eq. 1 and 2): RSSM with discrete latents, encoders and decoders for
RGB + depth and proprio + rays, reward and collision predictors; size presets; pre-training.

  networks.py  MLP / CNN building blocks        rssm.py      RSSM, KL balancing
  model.py     WorldModel (loss, train_step)    presets.py   WorldModelConfig, paper / cpu / tiny
  evaluate.py  detection quality, figures       pretrain.py  the `mmdirector pretrain` command

Shapes: docs/shapes.md.
"""
from mmdirector.worldmodel.model import WorldModel
from mmdirector.worldmodel.presets import PRESETS, WorldModelConfig, resolve

__all__ = ["WorldModel", "WorldModelConfig", "PRESETS", "resolve"]
