"""Probe episodes: negatives for evaluating the world model's reward and collision predictors.

A probe has the demonstrations' two-stage form and labels (it loads with the same loader, demo
labels included) but ends without success:

  near_miss     (every scene) the base stops where the oracle says the goal is NOT reachable, just
                outside the arm's band (0.85-1.0 m from the goal) or at 0.45-0.70 m with the arm's
                plane turned 0.3-0.6 rad away from the goal; the arm stage then makes its best
                collision-free attempt (the oracle's lattice path to the closest configuration it
                can reach) and ends short of the 0.1 m success radius.
  far_miss      (every scene; not in the default mix, `mmdirector demos probe_kinds=...`) the same
                with the base stopped well out of reach (1.1-2.2 m from the goal), aimed at it: the
                arm stretched towards a goal it cannot reach, where an RL world model of
                ObstacleBase imagined success (studies/sweep_obase_u2/).
  arm_contact   (scenes with obstacles) the base stops beside an obstacle, the arm's plane aimed at
                it; the arm moves along a straight lattice path to a configuration inside it and the
                episode ends at the first step that touches it (collision = 1 at the last step).
  base_contact  (scenes with obstacles) the base drives straight into an obstacle; the base stage
                ends at the contact step (the base stays where it was, collision = 1). The arm
                stage is a single arm_hold: the format needs one, and the contact is the point.

Positions near obstacles are drawn with a preference for the stretch between the start and the
goal, where the demonstrations' states lie.
"""
from __future__ import annotations

import numpy as np

from mmdirector.demos import planner
from mmdirector.demos.expert import ARRIVE_TOLERANCE, PATH_NOISE, STOP_ANGLES, STOP_CLEARANCE, choose_near
from mmdirector.demos.rollout import FORWARD, ExpertFailure, Rollout
from mmdirector.sim import actions, robot
from mmdirector.sim.reachability import aim_yaw

NEAR_MISS_FAR = (0.85, 1.0)  # [m] base-goal distance just beyond the arm's reach
NEAR_MISS_BAND = (0.45, 0.70)  # [m] inside the band, but misaimed by ...
NEAR_MISS_YAW = (0.3, 0.6)  # [rad] ... this much
FAR_MISS = (1.1, 2.2)  # [m] base-goal distance of the far misses
ARM_CONTACT_CLEARANCE = (0.06, 0.35)  # [m] base clearance of arm-contact poses (an obstacle within reach)
BASE_CONTACT_CLEARANCE = (0.10, 0.30)  # [m] where the base starts its straight drive into an obstacle
TASK_REGION_SCALE = 0.6  # [m] length scale of the preference for the start-goal stretch


KINDS = ("near_miss", "far_miss", "arm_contact", "base_contact")


def probe_kinds(scene) -> tuple:
    """The default mix of a scene (far_miss only on request)."""
    return ("near_miss", "arm_contact", "base_contact") if scene.obstacles else ("near_miss",)


def check_probe_kinds(scene, kinds) -> tuple:
    """kinds (names) checked against the scene: a tuple, or ValueError naming the bad one."""
    for kind in kinds:
        if kind not in KINDS:
            raise ValueError(f"unknown probe kind {kind!r}; valid kinds: {', '.join(KINDS)}")
        if kind.endswith("_contact") and not scene.obstacles:
            raise ValueError(f"probe kind {kind!r} needs obstacles; {scene.name} has none")
    return tuple(kinds)


def probe_episode(rollout: Rollout, kind: str, rng) -> dict:
    """One probe episode of `kind` (see the module docstring), or ExpertFailure."""
    rollout.reset(int(rng.integers(2 ** 31)))
    if kind in ("near_miss", "far_miss"):
        base_end = _near_miss_base(rollout, rng, far_miss=kind == "far_miss")
        _arm_attempt(rollout)
    elif kind == "arm_contact":
        base_end = _arm_contact_base(rollout, rng)
        _arm_into_obstacle(rollout, rng)
    elif kind == "base_contact":
        base_end = _base_into_obstacle(rollout, rng)
        rollout.step(actions.ARM_HOLD)
    else:
        raise ValueError(f"unknown probe kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    if any(rollout.successes()):
        raise ExpertFailure("probe_reached_goal", kind)
    return rollout.episode(base_end)


# ---------------------------------------------------------------------------------- base stages
def _near_miss_base(rollout: Rollout, rng, far_miss: bool = False) -> int:
    goal = rollout.goal
    far = far_miss or rng.random() < 0.5
    radius = rng.uniform(*(FAR_MISS if far_miss else NEAR_MISS_FAR if far else NEAR_MISS_BAND))
    offset = 0.0 if far else rng.choice((-1, 1)) * rng.uniform(*NEAR_MISS_YAW)
    pos = goal[:2] + radius * np.stack([np.cos(STOP_ANGLES), np.sin(STOP_ANGLES)], -1)
    pos = pos[rollout.grid.in_bounds(pos) & (rollout.grid.clearance_at(pos) >= STOP_CLEARANCE)]
    if not len(pos):
        raise ExpertFailure("probe_no_pose", f"{'far' if far_miss else 'near'}_miss at {radius:.2f} m")
    target = choose_near(pos, rollout.pose, rng)
    rollout.follow(rollout.plan_path(target, rng, PATH_NOISE), tolerance=ARRIVE_TOLERANCE)
    rollout.turn_to(aim_yaw(rollout.pose[:2], goal) + offset)
    if rollout.oracle.reachable(rollout.pose) or rollout.oracle.path_reachable(rollout.pose):
        raise ExpertFailure("probe_pose_reachable", f"{'far' if far_miss else 'near'}_miss at {np.round(rollout.pose, 3).tolist()}")
    return rollout.t


def _task_region_choice(rollout: Rollout, band, rng):
    """A grid cell centre (2,) whose clearance lies in `band`, drawn with weights favouring cells
    near the segment from the start to the goal."""
    grid = rollout.grid
    ok = (grid.clearance >= band[0]) & (grid.clearance <= band[1])
    if not ok.any():
        raise ExpertFailure("probe_no_pose", f"no cell with clearance in {band}")
    i, j = np.nonzero(ok)
    cells = np.stack([grid.xs[j], grid.ys[i]], -1)
    a, b = rollout.pose[:2], rollout.goal[:2]
    t = np.clip(((cells - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
    d = np.linalg.norm(cells - (a + t[:, None] * (b - a)), axis=1)
    w = np.exp(-d / TASK_REGION_SCALE)
    return cells[rng.choice(len(cells), p=w / w.sum())]


def _arm_contact_base(rollout: Rollout, rng) -> int:
    target = _task_region_choice(rollout, ARM_CONTACT_CLEARANCE, rng)
    rollout.follow(rollout.plan_path(target, rng, PATH_NOISE), tolerance=ARRIVE_TOLERANCE)
    point = planner.nearest_obstacle_point(rollout.grid.polygons, rollout.pose[:2])
    rollout.turn_to(aim_yaw(rollout.pose[:2], point))
    return rollout.t


def _base_into_obstacle(rollout: Rollout, rng, max_steps=12) -> int:
    target = _task_region_choice(rollout, BASE_CONTACT_CLEARANCE, rng)
    rollout.follow(rollout.plan_path(target, rng, PATH_NOISE), tolerance=ARRIVE_TOLERANCE)
    point = planner.nearest_obstacle_point(rollout.grid.polygons, rollout.pose[:2])
    offset = point - rollout.pose[:2]
    rollout.turn_to(np.arctan2(offset[1], offset[0]))
    for _ in range(max_steps):
        if rollout.step(FORWARD, allow_contact=True)["collision"]:
            return rollout.t
    raise ExpertFailure("probe_no_contact", f"base drove {max_steps} steps without touching")


# ----------------------------------------------------------------------------------- arm stages
def _arm_attempt(rollout: Rollout):
    """The oracle's collision-free path to (nearly) the closest lattice configuration it can find
    to the goal from the current pose; the probe's pose makes that a miss."""
    oracle, pose = rollout.oracle, rollout.pose
    g = robot.world_to_base(pose, rollout.goal)
    best = float(np.linalg.norm(oracle.lattice_tip - g, axis=1).min())
    for extra in (0.03, 0.08, 0.2, 0.5):
        # plan_arm accepts configurations within tolerance - margin of the goal
        plan = oracle.plan_arm(pose, margin=oracle.tolerance - best - extra)
        if plan:
            break
    else:
        raise ExpertFailure("probe_no_arm_motion", f"at {np.round(pose, 3).tolist()}")
    for a in plan:
        rollout.step(a)


def _arm_into_obstacle(rollout: Rollout, rng, choices=5):
    """Straight lattice path to one of the nearest (fewest steps) configurations that touch the
    scene; executed until the first contact."""
    oracle, pose = rollout.oracle, rollout.pose
    steps = np.abs(oracle.lattice).max(1)
    found = []
    for n in np.argsort(steps, kind="stable")[1:]:  # [0] is the stowed arm itself
        if steps[n] > actions.MAX_ARM_STEPS or len(found) >= choices:
            break
        path = oracle.straight_path(n) if rollout.world.collides(pose, oracle.lattice_q[n]) else None
        if path is not None:
            found.append(path)
    if not found:
        raise ExpertFailure("probe_no_contact", f"no arm configuration touches the scene from "
                            f"{np.round(pose, 3).tolist()}")
    path = oracle.lattice[found[rng.integers(len(found))]]
    for step in np.diff(path, axis=0):
        if rollout.step(actions.arm_action_for(step), allow_contact=True)["collision"]:
            return
    raise ExpertFailure("probe_no_contact", "the straight arm path ended without contact")

