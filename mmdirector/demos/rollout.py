"""A recorded expert rollout: the environment stepped only through checked, predicted actions.

`Rollout` wraps one MMDirectorEnv. Before every action it predicts the next state from the action
table and asks the world whether the motion (at the environment's own substeps) would collide; a
step that would collide is refused with `ExpertFailure` unless contact is the point (probes). After
the step it checks that the environment did what was predicted, so a change in the simulator's
dynamics shows up as a counted failure rather than as silently wrong labels. Every step is
recorded; `episode(base_end)` returns the episode dict of docs/data_format.md.

Base motion: the base cannot move sideways, so `follow` turns toward the next waypoint and drives
forward (or backward for a short way back), re-aiming whenever the heading is off by more than
about half a yaw step.
"""
from __future__ import annotations

import numpy as np

from mmdirector.data.episodes import stage_labels
from mmdirector.demos import planner
from mmdirector.sim import actions, env as sim_env
from mmdirector.sim.robot import wrap_angle

FORWARD, BACKWARD = actions.index_of("forward"), actions.index_of("backward")
YAW_LEFT, YAW_RIGHT = actions.index_of("yaw_left"), actions.index_of("yaw_right")
HEADING_TOLERANCE = 0.6 * actions.YAW_STEP  # re-aim when the heading is off by more than this
WAYPOINT_RADIUS = 0.15  # [m] an intermediate waypoint counts as passed within this distance
REVERSE_RANGE = 0.25  # [m] a target this close behind the robot is approached backwards


class ExpertFailure(Exception):
    """An attempt the expert gives up on. `reason` is a short key counted in metadata.json."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


def predict(pose, q, index):
    """Base pose (3,) and joints (3,) after action `index`, as the environment moves them
    (joint limits are not modelled: the expert only issues arm steps inside them)."""
    d = actions.TABLE[index]
    x, y, yaw = pose
    new_pose = np.array([x + d[0] * np.cos(yaw), y + d[0] * np.sin(yaw), wrap_angle(yaw + d[1])])
    return new_pose, q + d[2:]


class Rollout:
    def __init__(self, env, grid: planner.ClearanceGrid):
        self.env = env.unwrapped
        self.world = self.env.world
        self.oracle = self.env.oracle
        self.goal = self.env.goal
        self.grid = grid

    # ------------------------------------------------------------------------------ state
    @property
    def pose(self):
        return self.env.base_pose.copy()

    @property
    def q(self):
        return self.env.q.copy()

    @property
    def t(self) -> int:
        """Index of the latest recorded observation."""
        return len(self._obs) - 1

    def reset(self, seed: int):
        obs, info = self.env.reset(seed=int(seed))
        self._obs, self._actions, self._rewards, self._infos = [obs], [None], [0.0], [info]
        self._in_view = [self.env.goal_in_view()]
        return info

    # ------------------------------------------------------------------------------ steps
    def would_collide(self, pose, q, new_pose, new_q, group) -> bool:
        """Does the motion (pose, q) -> (new_pose, new_q) touch the scene at the env's substeps?"""
        n = sim_env.ARM_SUBSTEPS if group == actions.ARM else sim_env.BASE_SUBSTEPS
        delta = new_pose - pose
        delta[2] = wrap_angle(delta[2])
        return any(self.world.collides(pose + f * delta, q + f * (new_q - q)) for f in np.linspace(0, 1, n + 1)[1:])

    def step(self, index: int, allow_contact=False) -> dict:
        """Issue one action after checking it; returns the env's info dict."""
        group = int(actions.GROUP[index])
        pose, q = self.pose, self.q
        new_pose, new_q = predict(pose, q, index)
        hit = self.would_collide(pose, q, new_pose, new_q, group)
        if hit and not allow_contact:
            raise ExpertFailure(f"{actions.EMBODIMENTS[group]}_step_would_collide",
                                f"{actions.NAMES[index]} at {np.round(pose, 3).tolist()}")
        obs, reward, _, truncated, info = self.env.step(index)
        if truncated:
            raise ExpertFailure("truncated", f"the env's max_steps={self.env.max_steps} is too small")
        moved_as_predicted = np.allclose(self.pose, new_pose, atol=1e-9) and np.allclose(self.q, new_q, atol=1e-9)
        if info["collision"] != hit or (not hit and not moved_as_predicted):
            raise ExpertFailure("dynamics_mismatch", f"{actions.NAMES[index]} at step {self.t + 1}")
        self._obs.append(obs)
        self._actions.append(index)
        self._rewards.append(float(reward))
        self._infos.append(info)
        self._in_view.append(self.env.goal_in_view())
        return info

    def turn_to(self, yaw):
        """Yaw steps that bring the heading closest to `yaw` (the heading moves on a 0.15 rad lattice)."""
        k = int(np.rint(wrap_angle(yaw - self.pose[2]) / actions.YAW_STEP))
        for _ in range(abs(k)):
            self.step(YAW_LEFT if k > 0 else YAW_RIGHT)

    def plan_path(self, target, rng=None, noise=0.0):
        """Waypoints (M, 2) from the current base position to `target` (2,), last one exactly
        `target`; `noise` > 0 perturbs the cost field (seeded by rng) for path variety."""
        cost = self.grid.cost_field(rng, noise)
        cells = planner.astar(self.grid, self.pose[:2], target, cost)
        if cells is None:
            raise ExpertFailure("no_base_path", f"from {np.round(self.pose[:2], 2).tolist()} "
                                f"to {np.round(target, 2).tolist()}")
        waypoints = planner.shortcut(self.grid, cells, cost)[1:]
        if not len(waypoints):
            return np.asarray(target, dtype=np.float64)[None]
        waypoints[-1] = target
        return waypoints

    def follow(self, waypoints, tolerance=0.05):
        """Drive along waypoints (M, 2) until the base is within `tolerance` [m] of the last one;
        more than about three times the steps the path's length needs counts as stuck."""
        length = np.linalg.norm(np.diff(np.vstack([self.pose[:2], waypoints]), axis=0), axis=1).sum()
        budget = int(3 * length / actions.BASE_STEP) + 40
        i, used = 0, 0
        while True:
            pose = self.pose
            final = i == len(waypoints) - 1
            offset = waypoints[i] - pose[:2]
            dist = float(np.linalg.norm(offset))
            if final and dist <= tolerance:
                return
            if not final and dist < WAYPOINT_RADIUS:
                i += 1
                continue
            if used >= budget:
                raise ExpertFailure("base_stuck", f"{used} steps, still {dist:.2f} m from waypoint {i}")
            error = float(wrap_angle(np.arctan2(offset[1], offset[0]) - pose[2]))
            drive = FORWARD
            if final and dist < REVERSE_RANGE and abs(error) > np.pi / 2:
                error, drive = float(wrap_angle(error - np.pi)), BACKWARD
            if abs(error) > HEADING_TOLERANCE:
                self.step(YAW_LEFT if error > 0 else YAW_RIGHT)
            else:
                self.step(drive)
            used += 1

    # ---------------------------------------------------------------------------- episode
    def successes(self):
        return [bool(info["success"]) for info in self._infos]

    def episode(self, base_end: int) -> dict:
        """The recorded steps as an episode dict (docs/data_format.md) whose base stage ends at
        index `base_end`; is_terminal stays false (train mode: success does not end the env)."""
        length = len(self._obs)
        first = self._obs[0]
        num_rays = len(first["rays"]) if "rays" in first else 0
        action = np.zeros((length, actions.NUM_ACTIONS), np.float32)
        mask = np.zeros((length, len(actions.EMBODIMENTS)), np.float32)
        for t, a in enumerate(self._actions[1:], start=1):
            action[t, a] = 1.0
            mask[t, actions.GROUP[a]] = 1.0
        flags = np.zeros(length, bool)
        ep = {
            "image": np.stack([o["image"] for o in self._obs]),  # (L, H, W, 3)
            "depth": np.stack([o["depth"] for o in self._obs]),  # (L, H, W, 1)
            "proprio": np.stack([o["proprio"] for o in self._obs]).astype(np.float32),  # (L, P)
            "rays": np.stack([o.get("rays", np.zeros(num_rays, np.float32)) for o in self._obs]).astype(np.float32),
            "action": action,  # (L, A)
            "mask": mask,  # (L, M)
            "reward": np.array(self._rewards, np.float32),
            "collision": np.array([float(i["collision"]) for i in self._infos], np.float32),
            "is_first": flags.copy(), "is_last": flags.copy(), "is_terminal": flags.copy(),
            "priv_base_pose": np.stack([i["base_pose"] for i in self._infos]).astype(np.float32),
            "priv_ee_position": np.stack([i["ee_position"] for i in self._infos]).astype(np.float32),
            "priv_goal_in_view": np.array(self._in_view, bool),
        }
        ep["is_first"][0] = True
        ep["is_last"][-1] = True
        ep.update(stage_labels(length, base_end))
        return ep


def robot_clearance(grid, pose) -> float:
    """Clearance [m] of the base cylinder at pose (x, y, ...) to the scene's obstacles."""
    return float(grid.clearance_at(np.asarray(pose)[None, :2])[0])

