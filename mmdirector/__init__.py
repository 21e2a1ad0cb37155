"""MMDirector: predictive reachability for embodiment selection in mobile manipulation."""
__version__ = "0.1.0"


def _register_envs():
    """gymnasium ids mmdirector/Empty-v0, ... (the env itself, and PyBullet, load on gym.make).
    Without gymnasium (a learner-only machine: world model, behaviour and agent need neither it
    nor PyBullet) there is nothing to register."""
    try:
        import gymnasium
    except ImportError:
        return
    from mmdirector.sim.scenes import SCENES
    for s in SCENES.values():
        if s.env_id not in gymnasium.registry:
            gymnasium.register(id=s.env_id, entry_point="mmdirector.sim.env:MMDirectorEnv", kwargs={"scene": s.name})


_register_envs()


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
