"""The paper's published numbers that the report sets beside ours (Table II and the failure analysis
of the Evaluation Results, Empty; see docs/reference.md section 1). None: not evaluated in the paper."""
from __future__ import annotations

ENV_TITLES = {"empty": "Empty", "obstacle_base": "Obstacle for base", "obstacle_arm": "Obstacle for arm",
              "room": "Room"}
AGENT_TITLES = {"mmdirector": "MMDirector", "director": "Director", "dreamerv2": "Dreamer",
                "director_relaxed": "Director (collision -0.01)", "dreamerv2_relaxed": "Dreamer (collision -0.01)",
                "de": "DE", "dg": "DG", "no": "NO", "flat": "flat (no manager)", "explore": "exploration reward",
                "modified": "modified MMDirector"}

_ENVS = ("empty", "obstacle_base", "obstacle_arm", "room")

# Table II, left: average proportion of arm selections with a 2-D base-goal distance < 0.8 m
ARM_NEAR_SHARE = {
    "mmdirector": dict(zip(_ENVS, (1.0, 1.0, 1.0, 1.0))),
    "director": dict(zip(_ENVS, (0.485, 0.120, 0.326, 0.373))),
    "dreamerv2": dict(zip(_ENVS, (0.696, 0.044, 0.248, None))),
}

# Table II, right: average ratio of the first arm selection to the trajectory length, and (in the
# paper's brackets) the number of trajectories averaged
FIRST_ARM_RATIO = {
    "mmdirector": dict(zip(_ENVS, ((0.843, 300), (0.864, 300), (0.843, 300), (0.655, 300)))),
    "director": dict(zip(_ENVS, ((0.518, 300), (0.142, 200), (0.372, 200), (0.383, 300)))),
    "dreamerv2": dict(zip(_ENVS, ((0.802, 300), (0.158, 100), (0.146, 200), None))),
}

# Evaluation Results, Empty: 56 failures of MMDirector after 2M steps
FAILURES = {("mmdirector", "empty"): {"failures": 56, "arm_failed": 36, "base_failed": 15, "wrong_selection": 5}}

NEAR_GOAL_M = 0.8  # "near the goal": 2-D base-goal distance below 0.8 m


# The paper runs Director and Dreamer in ObstacleBase with the collision coefficient -0.1 and -0.01
# and does not say which of the two its Table II shows: its one number stands beside both rows.
_SAME_PAPER_ROW = {"director_relaxed": "director", "dreamerv2_relaxed": "dreamerv2"}


def share(agent: str, env: str):
    return ARM_NEAR_SHARE.get(_SAME_PAPER_ROW.get(agent, agent), {}).get(env)


def ratio(agent: str, env: str):
    """(ratio, trajectories) or None."""
    return FIRST_ARM_RATIO.get(_SAME_PAPER_ROW.get(agent, agent), {}).get(env)
