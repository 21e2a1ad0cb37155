"""The two-stage expert: a base stage to a pose the arm can reach from, then an arm stage.

The paper cut guided-policy-search behaviours into a base stage followed by an arm stage; this
expert produces that structure directly from privileged simulator state (base pose, the scene's
obstacles, the reachability oracle), using only the environment's discrete actions.

Base stage (base actions only). The stop position is drawn from `stop_candidates`: positions at
0.45-0.70 m from the goal (inside the arm's band, not at its edge: in Empty, plans with margin
exist from every direction up to 0.80 m and from none at 0.825 m) whose base clearance is at least
STOP_CLEARANCE and from which `oracle.plan_arm(margin=ARM_MARGIN)` succeeds, also when the heading
is off by half a yaw step (the base can only yaw on a 0.15 rad lattice). Among them the expert
prefers those nearest the start, drawing uniformly within CHOICE_SLACK of the nearest (seeded),
plans an A* path on the clearance grid with a seeded noisy cost field (path variety) and follows
it. At the end it turns to aim the arm's plane at the goal (aim_yaw plus a small seeded offset),
and verifies at the actual pose that the oracle finds an arm plan with margin; if not, it tries the
neighbouring headings and one or two steps forward or backward (`settle`).

Arm stage (arm actions only): the oracle's collision-free lattice path from the stowed arm,
computed at the actual final base pose, executed until the first success step (the episode's end).
With `arm_noise` p > 0 (ours, DART-style: Laskey et al. 2017, "DART: Noise Injection for Robust
Imitation Learning"), before each arm step the expert takes, with probability p (at most
ARM_NOISE_MAX times per demo), a random collision-free arm action one joint off its plan's next
one instead (`perturbation`), and replans from the configuration it reached
(`plan_arm(start=...)`): the demos then show how to finish from configurations the plan never
visits, where the learned arm stops one step short (studies/tools/near_misses.py, "steps left"). The
perturbed steps are marked in the demo's `expert` key (false), so that imitation skips them; the
world model learns from all steps.
Anything that goes wrong raises ExpertFailure with a reason; collect.py counts it and starts a new
attempt with a new seed (no silent retries).
"""
from __future__ import annotations

import numpy as np

from mmdirector.config import ConfigError
from mmdirector.demos.rollout import (BACKWARD, FORWARD, YAW_LEFT, YAW_RIGHT, ExpertFailure, Rollout, predict,
                                      robot_clearance)
from mmdirector.sim import actions, robot
from mmdirector.sim.reachability import aim_yaw
from mmdirector.sim.robot import wrap_angle

# [m] base-goal distances of stop candidates. Plans with margin exist in Empty from every direction
# up to 0.80 m; a band up to 0.775 m was tried and made things worse (studies/sweep_empty30k_r78/:
# 0.57 success on 200 episodes against 0.69, near share 0.67 against 0.97: the selector took the
# arm from farther out and kept it), so the expert stays inside the arm's band, not at its edge.
# Another band is a demo option (`mmdirector demos stop_band=0.45,0.775`), recorded in metadata.json.
STOP_BAND = (0.45, 0.70)
STOP_STEP = 0.025  # [m] spacing of the candidate radii
STOP_ANGLES = np.radians(np.arange(0, 360, 5))  # directions from the goal to the base
STOP_CLEARANCE = 0.08  # [m] the stopped base does not brush obstacles
ARM_MARGIN = 0.02  # [m] the arm plan ends this far inside the 0.1 m success radius
CHOICE_SLACK = 0.30  # [m] candidates this much farther from the start than the nearest are drawn too
PATH_NOISE = 0.6  # amplitude of the random cost field (1 = the free-space cost)
ARRIVE_TOLERANCE = 0.05  # [m] the base stops this close to the chosen position
YAW_JITTER = 0.04  # [rad] seeded offset of the final heading from aim_yaw
SETTLE_MOVES = ((), (FORWARD,), (BACKWARD,), (FORWARD, FORWARD), (BACKWARD, BACKWARD))
ARM_NOISE_MAX = 2  # perturbations per demo at most (arm_noise > 0)
ARM_ACTIONS = [i for i in range(actions.NUM_ACTIONS) if actions.GROUP[i] == actions.ARM and i != actions.ARM_HOLD]


def stop_radii(band=STOP_BAND):
    """Candidate base-goal distances [m]: band[0] to band[1] in steps of STOP_STEP."""
    return np.arange(band[0], band[1] + 1e-9, STOP_STEP)


class NoStopPosition(ConfigError):
    """No admissible stop position in the stop band: the expert cannot make a demonstration of
    the scene (a one-line error of `mmdirector demos`, naming the scene)."""


def stop_candidates(rollout: Rollout, band=STOP_BAND):
    """Admissible stop positions (C, 2) around the goal at base-goal distances in `band` [m]
    (see the module docstring)."""
    goal, oracle, world = rollout.goal, rollout.oracle, rollout.world
    r, a = np.meshgrid(stop_radii(band), STOP_ANGLES)
    pos = goal[:2] + np.stack([r.ravel() * np.cos(a.ravel()), r.ravel() * np.sin(a.ravel())], -1)
    pos = pos[rollout.grid.in_bounds(pos) & (rollout.grid.clearance_at(pos) >= STOP_CLEARANCE)]
    keep = []
    for p in pos:
        yaw = aim_yaw(p, goal)
        poses = [(p[0], p[1], yaw + d) for d in (0.0, -actions.YAW_STEP / 2, actions.YAW_STEP / 2)]
        keep.append(not world.collides(poses[0], robot.STOWED)
                    and all(oracle.plan_arm(pp, margin=ARM_MARGIN if i == 0 else 0.0) is not None
                            for i, pp in enumerate(poses)))
    if not any(keep):
        raise NoStopPosition(f"{rollout.env.scene.name}: no admissible stop position around the goal at "
                             f"{band[0]}-{band[1]} m (the demo option stop_band): no free base pose at those "
                             f"distances from which the arm reaches the goal collision-free; move the goal or "
                             f"the obstacles near it, or give another stop_band")
    return pos[np.array(keep)]


def choose_near(candidates, start, rng, slack=CHOICE_SLACK):
    """One of `candidates` (C, 2), uniformly among those within `slack` of the nearest to `start`."""
    d = np.linalg.norm(candidates - np.asarray(start)[:2], axis=1)
    pool = candidates[d <= d.min() + slack]
    return pool[rng.integers(len(pool))]


def settle(rollout: Rollout, yaw_offset: float):
    """Turn (and if needed nudge) the stopped base so that the arm can reach the goal with margin.

    Tries the nearest lattice heading to aim_yaw + yaw_offset, then its neighbours, each with the
    base moves of SETTLE_MOVES after the turn, shortest first; every tried motion is checked for
    collisions before any is executed. Returns the arm plan (action indices) at the reached pose.
    """
    pose0, q = rollout.pose, rollout.q
    target = aim_yaw(pose0[:2], rollout.goal) + yaw_offset
    k0 = int(np.rint(wrap_angle(target - pose0[2]) / actions.YAW_STEP))
    turns = sorted((k0 - 1, k0, k0 + 1), key=lambda k: abs(wrap_angle(pose0[2] + k * actions.YAW_STEP - target)))
    # Fewest extra base moves first, then the heading closest to the target.
    options = sorted(((k, m) for k in turns for m in SETTLE_MOVES), key=lambda km: (len(km[1]), turns.index(km[0])))
    for k, moves in options:
        seq = [YAW_LEFT if k > 0 else YAW_RIGHT] * abs(k) + list(moves)
        pose, free = pose0, True
        for a in seq:
            new, _ = predict(pose, q, a)
            if rollout.would_collide(pose, q, new, q, actions.BASE):
                free = False
                break
            pose = new
        if not free or robot_clearance(rollout.grid, pose) < STOP_CLEARANCE / 2:
            continue
        plan = rollout.oracle.plan_arm(pose, margin=ARM_MARGIN)
        if plan is None:
            continue
        for a in seq:
            rollout.step(a)
        # Recomputed at the pose actually reached (the same one: the dynamics are deterministic).
        plan = rollout.oracle.plan_arm(rollout.pose, margin=ARM_MARGIN)
        if plan is None:
            raise ExpertFailure("no_arm_plan_at_stop", "the reached pose differs from the predicted one")
        return plan
    raise ExpertFailure("no_arm_plan_at_stop", f"at {np.round(pose0, 3).tolist()}")


def demo_episode(rollout: Rollout, candidates, rng, arm_noise: float = 0.0) -> dict:
    """One two-stage demonstration (episode dict, docs/data_format.md) or ExpertFailure.

    rng: numpy Generator seeding the start pose (env.reset), the stop choice and the path noise
    (and, with arm_noise > 0, the arm stage's perturbations; with 0 it draws exactly what it drew
    before the option existed, so a seed gives the same demos).
    """
    rollout.reset(int(rng.integers(2 ** 31)))
    target = choose_near(candidates, rollout.pose, rng)
    rollout.follow(rollout.plan_path(target, rng, PATH_NOISE), tolerance=ARRIVE_TOLERANCE)
    plan = settle(rollout, rng.uniform(-YAW_JITTER, YAW_JITTER))
    if any(rollout.successes()):
        raise ExpertFailure("success_during_base_stage")
    base_end = rollout.t
    perturbed = arm_stage(rollout, plan, rng, arm_noise)
    ep = rollout.episode(base_end)
    if arm_noise > 0:
        ep["expert"] = np.ones(len(ep["reward"]), bool)
        ep["expert"][perturbed] = False
    return ep


def perturbation(rollout: Rollout, rng, planned: int) -> int | None:
    """A random arm action one joint off the planned one (one joint's step sign changed: the kind
    of slip a learned arm policy makes, e.g. W+ dropped from L0F-W+), not arm_hold, that keeps
    the arm on the oracle's lattice (inside the joint limits, above the floor limit) and does not
    touch the scene; None if there is none."""
    pose, q = rollout.pose, rollout.q
    here = actions.lattice_offset(q)
    ok = [a for a in ARM_ACTIONS if (actions.LATTICE[a] != actions.LATTICE[planned]).sum() == 1
          and rollout.oracle.on_lattice(here + actions.LATTICE[a])
          and not rollout.would_collide(pose, q, *predict(pose, q, a), actions.ARM)]
    return int(ok[rng.integers(len(ok))]) if ok else None


def arm_stage(rollout: Rollout, plan: list, rng, p: float = 0.0) -> list:
    """The arm stage: the plan executed until the first success, with p > 0 with DART-style
    perturbations (module docstring; p = 0 draws nothing from rng). Returns the step indices
    (observation index t, whose action[t] led there) of the perturbed steps."""
    perturbed, plan = [], list(plan)
    for _ in range(actions.MAX_ARM_STEPS + 2 * ARM_NOISE_MAX + 1):
        a = None
        if p > 0 and plan and len(perturbed) < ARM_NOISE_MAX and rng.random() < p:
            a = perturbation(rollout, rng, plan[0])
        if a is not None:
            info = rollout.step(a)
            perturbed.append(rollout.t)
            if info["success"]:
                return perturbed
            start = actions.lattice_offset(rollout.q)
            plan = rollout.oracle.plan_arm(rollout.pose, margin=ARM_MARGIN, start=start)
            if plan is None:
                plan = rollout.oracle.plan_arm(rollout.pose, start=start)
            if plan is None:
                raise ExpertFailure("arm_noise_no_plan", f"after {actions.NAMES[a]} at {np.round(rollout.pose, 3).tolist()}")
            continue
        if not plan:
            break
        if rollout.step(plan.pop(0))["success"]:
            return perturbed
    raise ExpertFailure("arm_plan_without_success", f"arm stage ended at {np.round(rollout.pose, 3).tolist()}")
