"""Baselines and ablations as configurations of the same agent (the paper's Method Implementation).

Each entry: behaviour overrides, and whether the demonstrations enter the replay / pre-training
("experience") and whether stg1/stg2 are policy inputs and the progress reward ("goals").
"""
from __future__ import annotations

from mmdirector.config import ConfigError

VARIANTS = {
    # the reference: demos as experience and as goals
    "mmdirector": {"behavior": {}, "experience": True},
    # world model + manager/worker, no selector; embodiment read from the action index's group
    "director": {"behavior": {"selector": False}, "experience": True},
    # world model + flat policy; goal reward between the state and the final goal stg2
    "dreamerv2": {"behavior": {"selector": False, "manager": False}, "experience": True},
    # demos as experience only: no stage goals; the manager uses Director's exploration reward
    "de": {"behavior": {"demos_as_goals": False, "manager_reward": "explore"}, "experience": True},
    # demos as goals only: stg1/stg2 from encoding the demos, no demo sequence in replay or pre-training
    "dg": {"behavior": {}, "experience": False},
    # no demos for the policy: neither goals nor experience; exploration reward
    "no": {"behavior": {"demos_as_goals": False, "manager_reward": "explore"}, "experience": False},
    # ablation: MMDirector without the manager, the worker conditioned on stg2
    "flat": {"behavior": {"manager": False}, "experience": True},
    # ablation: exploration reward in place of the progress reward
    "explore": {"behavior": {"manager_reward": "explore"}, "experience": True},
}


def get_variant(name: str) -> dict:
    if name not in VARIANTS:
        raise ConfigError(f"unknown agent {name!r}; valid agents: {', '.join(VARIANTS)}")
    return VARIANTS[name]
