"""MMDirector: predictive reachability for embodiment selection in mobile manipulation."""
import gymnasium as _gym

from mmdirector.sim.scenes import SCENES as _SCENES

__version__ = "0.1.0"

for _s in _SCENES.values():
    if _s.env_id not in _gym.registry:
        _gym.register(id=_s.env_id, entry_point="mmdirector.sim.env:MMDirectorEnv", kwargs={"scene": _s.name})


def make_env(name: str, **kwargs):
    """Make an environment by short name (empty, obstacle_base, obstacle_arm, room) or id."""
    from mmdirector.sim.env import MMDirectorEnv
    return MMDirectorEnv(scene=name, **kwargs)


def __getattr__(name):
    """mmdirector.Policy (a trained run acting from one's own code), imported on first use so that
    importing mmdirector does not import torch."""
    if name == "Policy":
        from mmdirector.policy import Policy
        return Policy
    raise AttributeError(f"module 'mmdirector' has no attribute {name!r}")
