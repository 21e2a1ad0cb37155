"""The behaviour configuration of a run, in one place: named blocks composed in one order.

`resolve_behavior(opts)` builds a run's BehaviorConfig from, in this order (a later block wins):

1. BehaviorConfig's defaults (mmdirector/behavior/config.py; the paper's values, or Director's
   where the paper is silent, each "(ours)" where neither gives one);
2. BEHAVIOR_PRESETS[preset]: the policy sizes and the optimiser settings that go with them
   (units, layers, goal autoencoder shape, imagination starts, slow-critic period);
3. RECIPES[recipe]: which loss terms train the policies (imitation, the selector's actor
   objective, the collision rule, the actor learning rate);
4. VARIANTS[agent]["behavior"], then ENV_PROTOCOL[env][agent]: the baseline or ablation (the
   paper's Method Implementation), then the paper's per-environment protocol;
5. the command's `beh.*` overrides.

The world model's sizes are worldmodel/presets.py's (PRESETS, the same preset names). A run folder
stores the result (behavior.json) and evaluates with it whatever these blocks say later (the keys
a folder of the first run-folder format predates: mmdirector/runfolder.py, FORMAT1_BEHAVIOR).

VARIANTS entries: behaviour overrides, and whether the demonstrations enter the replay and
pre-training ("experience"); whether stg1/stg2 are policy inputs and the progress reward is
BehaviorConfig.demos_as_goals.
"""
from __future__ import annotations

import dataclasses

from mmdirector.behavior.config import BehaviorConfig
from mmdirector.config import ConfigError

# 2. Policy sizes per preset, and the optimiser settings that go with them (Director: 4 x 512
# MLPs; cpu and tiny: sized for 2 cores and for tests).
BEHAVIOR_PRESETS = {
    # paper, cpu: Director's goal autoencoder (4 x 512 MLPs, KL weight adapted towards 10 nats).
    # With the policies' 2 x 256 its relative reconstruction error of demo states was 0.5 and the
    # worker, imitating through it, played the demos' arm action at 43 % of the arm steps; with
    # Director's shape 0.3 and 99 % (studies/sweep_empty30k_v2/README.md).
    "paper": {"units": 512, "layers": 4, "goal_units": 512, "goal_layers": 4, "goal_kl_target": 10.0},
    # cpu: a quarter of the 16 x 32 posterior states as imagination starts (Director: all). 128
    # learned as well as 256 on Empty, seeds 0 and 1, paired 200-episode evaluations, for a third
    # fewer FLOPs per update (studies/imag_starts/README.md).
    "cpu": {"units": 256, "layers": 2, "starts": 128, "goal_units": 512, "goal_layers": 4, "goal_kl_target": 10.0},
    "tiny": {"units": 32, "layers": 1, "slow_every": 10},
}

# 4. The agents.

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
    # the paper's modified MMDirector: stage goal switched by the selection, imitation loss on the
    # demos' arm actions at the worker level, separate base and arm networks (manager and worker)
    "modified": {"behavior": {"stage_goal_by_selection": True, "worker_imitation": 1.0, "separate_networks": True},
                 "experience": True},
    # Director and DreamerV2 with the paper's relaxed collision coefficient -0.01 (ObstacleBase);
    # own names, so that both coefficients share one sweep folder and one report
    "director_relaxed": {"behavior": {"selector": False, "collision_coef": -0.01}, "experience": True},
    "dreamerv2_relaxed": {"behavior": {"selector": False, "manager": False, "collision_coef": -0.01},
                          "experience": True},
}

# The paper's per-environment protocol (ObstacleBase): the manager's imitation loss for the models
# that use demonstration experience and a manager (the paper gives no weight; 1.0 here), and
# Director and DreamerV2 run with the default collision coefficient -0.1 and also with -0.01.
ENV_PROTOCOL = {
    "obstacle_base": {"mmdirector": {"manager_imitation": 1.0}, "director": {"manager_imitation": 1.0},
                      "director_relaxed": {"manager_imitation": 1.0}, "de": {"manager_imitation": 1.0}},
}
# The runs a sweep adds in an environment (protocol=true): agent -> its second configuration.
PROTOCOL_RUNS = {"obstacle_base": {"director": "director_relaxed", "dreamerv2": "dreamerv2_relaxed"}}


# 3. The recipe: which loss terms train the policies, apart from the sizes (`recipe=` of train and
# sweep; the sizes and the optimiser settings that go with them are BEHAVIOR_PRESETS').
RECIPES = {
    # The paper's losses wherever the paper specifies them: imitation only where the paper uses it
    # (the modified model's worker on the demos' arm actions, the manager in ObstacleBase:
    # VARIANTS / ENV_PROTOCOL), the selector actor -ln pi(m|s) sg(q(s, m)) - eta H, and predictive
    # reachability counting the collisions of the whole rollout. What remains marked (ours) in
    # BehaviorConfig is listed by `ours_choices` (and in every report of such runs).
    "paper": {"selector_actor": "paper", "collision_until_success": False},
    # (ours) the recipe that learns in a 2-core budget (~2k updates where the paper has 2M
    # environment steps): the manager imitates the demos' subgoal codes and the worker all of
    # their actions (base too), with a 3x higher actor learning rate; studies/empty_mmdirector_default/.
    # Selector actor and collision rule stay at BehaviorConfig's (ours) defaults.
    "assisted": {"manager_imitation": 1.0, "worker_imitation": 1.0, "worker_imitation_on": "all", "actor_lr": 3e-4},
}
DEFAULT_RECIPE = "assisted"


def check_recipe(name: str, key: str = "recipe") -> str:
    if name not in RECIPES:
        raise ConfigError(f"option {key!r}: unknown recipe {name!r}; valid: {', '.join(RECIPES)}")
    return name


def infer_recipe(behavior: dict | None) -> str:
    """The recipe of a run folder made before `recipe=` existed, from its resolved behaviour
    options (behavior.json, None where the folder has none): assisted where the worker imitated
    all demo actions, paper otherwise (such runs kept the other BehaviorConfig defaults: their own
    behavior.json, not the recipe, says what they trained with)."""
    if not behavior:
        return "paper"
    imitates_all = behavior.get("worker_imitation", 0) > 0 and behavior.get("worker_imitation_on") == "all"
    return "assisted" if imitates_all else "paper"


# Options marked (ours) in BehaviorConfig that have a value which is the paper's rule (their help
# says so): at that value a run makes no choice of its own there.
PAPER_VALUES = {"selector_actor": "paper", "collision_until_success": False, "select_rollouts": 0,
                "arm_explore": 0, "arm_latch": False, "selector_discount": 0.0}


def ours_choices(behavior) -> list:
    """(option, value, help) of every behaviour option marked (ours) in BehaviorConfig whose value
    in `behavior` (a BehaviorConfig or its dict; BehaviorConfig's default where it lacks the key)
    is not the paper's rule (PAPER_VALUES): the choices of this implementation that a run still
    makes where the paper is silent or differs."""
    import dataclasses
    from mmdirector.behavior.config import BehaviorConfig
    values = behavior if isinstance(behavior, dict) else dataclasses.asdict(behavior)
    out = []
    for f in dataclasses.fields(BehaviorConfig):
        value = values.get(f.name, f.default)
        if f.metadata.get("help", "").startswith("(ours") and PAPER_VALUES.get(f.name, object()) != value:
            out.append((f.name, value, f.metadata["help"]))
    return out


def protocol_agents(env: str, agents) -> tuple:
    """agents, followed by the second configurations the environment's protocol runs beside them."""
    extra = PROTOCOL_RUNS.get(env, {})
    agents = tuple(agents)
    return agents + tuple(extra[a] for a in agents if a in extra and extra[a] not in agents)


def get_variant(name: str, env: str | None = None) -> dict:
    """The variant's settings, with the environment's protocol (if any) merged into its behaviour."""
    if name not in VARIANTS:
        raise ConfigError(f"unknown agent {name!r}; valid agents: {', '.join(VARIANTS)}")
    v = VARIANTS[name]
    extra = ENV_PROTOCOL.get(env, {}).get(name, {})
    return {**v, "behavior": {**v["behavior"], **extra}}


def resolve_behavior(opts) -> BehaviorConfig:
    """The run's BehaviorConfig from opts (TrainOptions: preset, recipe, agent, env, beh), the
    blocks composed in the order of the module docstring, validated."""
    cfg = dataclasses.replace(BehaviorConfig(), **BEHAVIOR_PRESETS[opts.preset])
    cfg = dataclasses.replace(cfg, **RECIPES[check_recipe(opts.recipe)])
    cfg = dataclasses.replace(cfg, **get_variant(opts.agent, opts.env)["behavior"])
    user = {k: v for k, v in dataclasses.asdict(opts.beh).items() if v is not None}
    cfg = dataclasses.replace(cfg, **user)
    cfg.validate()
    return cfg
