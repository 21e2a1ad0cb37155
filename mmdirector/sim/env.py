"""The gymnasium environment: an HSR-like robot reaching a goal sphere in one of four scenes.

Observation (dict):
  image   (H, W, 3) uint8   head camera RGB (or the fixed third-person camera)
  depth   (H, W, 1) uint8   depth, 0..255 for 0..6 m
  proprio (3 + A,) float32  arm joints scaled to [-1, 1], then the previous action one-hot
  rays    (N,) float32      2-D laser distances / 4 m (obstacle and room scenes; configurable)
No base pose and no goal position: reachability must come from the images.

Modes: "train" runs fixed-length episodes (training collection); "eval" ends an episode at
success or collision, or at the time limit.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import logger, spaces

from mmdirector.sim import actions, robot
from mmdirector.sim.scenes import get_scene
from mmdirector.sim.world import World

SUCCESS_RADIUS = 0.1
MIN_RESOLUTION = 8  # smaller camera images hold nothing to learn from (and 0 gave (0, 0, 3) images)
RESET_OPTIONS = ("base_pose",)  # what reset(options=...) takes
POSE_MARGIN = 1.0  # [m] how far outside the scene's bounds a base_pose given to reset may lie
ARM_SUBSTEPS = 3  # collision checks along an arm step, so the hand cannot tunnel through the stick
BASE_SUBSTEPS = 2


class MMDirectorEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, scene="empty", resolution=64, camera="head", rays=None, num_rays=32,
                 start_area="far", mode="train", max_steps=None, render_mode="rgb_array"):
        self.scene = get_scene(scene)
        if start_area not in self.scene.start_areas:
            raise ValueError(f"unknown start_area {start_area!r} for {self.scene.name}; valid: "
                             f"{', '.join(self.scene.start_areas)}")
        if mode not in ("train", "eval"):
            raise ValueError(f"mode must be 'train' or 'eval', got {mode!r}")
        if isinstance(resolution, bool) or int(resolution) != resolution or resolution < MIN_RESOLUTION:
            raise ValueError(f"resolution must be a whole number of pixels >= {MIN_RESOLUTION}, got {resolution!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.mode = mode
        self.start_area = start_area
        self.render_mode = render_mode
        use_rays = self.scene.rays if rays is None else bool(rays)
        self.num_rays = int(num_rays) if use_rays else 0
        default_len = self.scene.train_length if mode == "train" else self.scene.eval_length
        self.max_steps = int(max_steps or default_len)
        self.world = World(self.scene, resolution, camera, self.num_rays)
        self.goal = self.world.goal
        r = int(resolution)
        obs = {
            "image": spaces.Box(0, 255, (r, r, 3), np.uint8),
            "depth": spaces.Box(0, 255, (r, r, 1), np.uint8),
            "proprio": spaces.Box(-1.0, 1.0, (3 + actions.NUM_ACTIONS,), np.float32),
        }
        if self.num_rays:
            obs["rays"] = spaces.Box(0.0, 1.0, (self.num_rays,), np.float32)
        self.observation_space = spaces.Dict(obs)
        self.action_space = spaces.Discrete(actions.NUM_ACTIONS)
        self._oracle = None
        self.base_pose = np.zeros(3)
        self.q = robot.STOWED.copy()
        self.prev_action = None
        self.steps = 0
        self._ended = self._warned = False  # the episode has terminated or been truncated; step after it said

    # ------------------------------------------------------------------------------- gym API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        lo, hi = (np.asarray(v, dtype=np.float64) for v in self.scene.start_areas[self.start_area])
        pose = None
        unknown = sorted(map(str, set(options or {}) - set(RESET_OPTIONS)))
        if unknown:
            raise ValueError(f"reset: unknown option(s) {', '.join(map(repr, unknown))}; valid: "
                             f"{', '.join(RESET_OPTIONS)}")
        if options and "base_pose" in options:
            pose = self._check_pose(options["base_pose"])
            if self.world.collides(pose, robot.STOWED):
                raise ValueError(f"options['base_pose'] {pose.tolist()} collides with the scene")
        for _ in range(100):
            if pose is not None:
                break
            cand = self.np_random.uniform(lo, hi)
            if not self.world.collides(cand, robot.STOWED):
                pose = cand
        if pose is None:
            raise RuntimeError(f"{self.scene.name}: start area {self.start_area!r} has no collision-free pose")
        self.base_pose = pose
        self.q = robot.STOWED.copy()
        self.prev_action = None
        self.steps = 0
        self._ended = self._warned = False
        return self._obs(), self._info(collision=False, embodiment=None)

    def _check_pose(self, value) -> np.ndarray:
        """options['base_pose'] as an (x, y, yaw) array, or a ValueError naming it: three finite
        numbers, (x, y) within POSE_MARGIN of the scene's bounds."""
        try:
            pose = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"options['base_pose'] must be three numbers (x, y, yaw), got {value!r}") from None
        if pose.shape != (3,):
            raise ValueError(f"options['base_pose'] must be three numbers (x, y, yaw), got {value!r}")
        if not np.isfinite(pose).all():
            raise ValueError(f"options['base_pose'] {pose.tolist()} is not finite")
        (x0, x1), (y0, y1) = self.scene.bounds
        m = POSE_MARGIN
        if not (x0 - m <= pose[0] <= x1 + m and y0 - m <= pose[1] <= y1 + m):
            raise ValueError(f"options['base_pose'] {pose.tolist()} lies outside {self.scene.name}'s floor area "
                             f"(x {x0 - m:g} to {x1 + m:g}, y {y0 - m:g} to {y1 + m:g}: its bounds and {m:g} m)")
        return pose

    def step(self, action):
        if self._ended and not self._warned:  # as gymnasium's own envs: allowed, but said (once an episode)
            logger.warn("You are calling 'step()' even though this environment has already returned terminated = "
                        "True or truncated = True. You should always call 'reset()' once you receive "
                        "'terminated = True' or 'truncated = True' -- any further steps are undefined behavior.")
            self._warned = True
        index = actions.check_index(action)
        delta = actions.TABLE[index]
        embodiment = int(actions.GROUP[index])
        new_pose, new_q = self._propose(delta)
        collision = self._path_collides(new_pose, new_q, embodiment)
        if not collision:
            self.base_pose, self.q = new_pose, new_q
        self.prev_action = index
        self.steps += 1
        info = self._info(collision=collision, embodiment=embodiment)
        reward = 1.0 if info["success"] else 0.0
        terminated = self.mode == "eval" and (info["success"] or collision)
        truncated = self.steps >= self.max_steps and not terminated
        self._ended = self._ended or terminated or truncated
        return self._obs(), reward, terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            return None
        rgb, _ = self.world.render(self.base_pose, self.q, 256, 256, eye=self.scene.overview_eye,
                                   target=self.scene.overview_target)
        return rgb

    def close(self):
        self.world.close()

    # ----------------------------------------------------------------------------- dynamics
    def _propose(self, delta):
        """Next base pose and joints for an action array, before collision checks.

        A joint whose step would cross its limit does not move (the arm stays on the lattice);
        an arm move that would put the wrist or fingertips below MIN_HAND_Z is refused likewise.
        """
        x, y, yaw = self.base_pose
        pose = np.array([x + delta[0] * np.cos(yaw), y + delta[0] * np.sin(yaw), robot.wrap_angle(yaw + delta[1])])
        if not delta[2:].any():
            return pose, self.q
        q = self.q + delta[2:]
        out = (q < robot.JOINT_LOW - 1e-9) | (q > robot.JOINT_HIGH + 1e-9)
        q = np.where(out, self.q, q)
        elbow_z, tip_z, _ = robot.arm_heights_and_tip(q)
        if min(elbow_z, tip_z) < robot.MIN_HAND_Z:
            q = self.q.copy()
        return pose, q

    def _path_collides(self, pose, q, embodiment):
        if self.world.scene_body is None:
            return False
        n = ARM_SUBSTEPS if embodiment == actions.ARM else BASE_SUBSTEPS
        dpose, dq = _wrap_delta(pose - self.base_pose), q - self.q
        if not dpose.any() and not dq.any():
            return self.world.collides(pose, q)
        # the end pose first: most colliding steps are caught there with one query
        return any(self.world.collides(self.base_pose + f * dpose, self.q + f * dq) for f in _FRACTIONS[n])

    # -------------------------------------------------------------------------- observation
    def _obs(self):
        image, depth = self.world.render(self.base_pose, self.q)
        scaled = 2 * (self.q - robot.JOINT_LOW) / (robot.JOINT_HIGH - robot.JOINT_LOW) - 1
        prev = np.zeros(actions.NUM_ACTIONS, np.float32)
        if self.prev_action is not None:
            prev[self.prev_action] = 1.0
        obs = {"image": image, "depth": depth,
               "proprio": np.concatenate([scaled.astype(np.float32), prev])}
        if self.num_rays:
            obs["rays"] = self.world.rays(self.base_pose)
        return obs

    def ee_position(self):
        """Fingertip midpoint in the world frame."""
        tip = robot.arm_heights_and_tip(self.q)[2]
        x, y, yaw = self.base_pose
        c, s = np.cos(yaw), np.sin(yaw)
        return np.array([x + c * tip[0] - s * tip[1], y + s * tip[0] + c * tip[1], tip[2]])

    def _info(self, collision, embodiment):
        ee = self.ee_position()
        dist = float(np.linalg.norm(ee - self.goal))
        return {
            "base_pose": self.base_pose.copy(),
            "arm_joints": self.q.copy(),
            "ee_position": ee,
            "goal_position": self.goal.copy(),
            "goal_distance_2d": float(np.linalg.norm(self.base_pose[:2] - self.goal[:2])),
            "ee_goal_distance": dist,
            "success": dist < SUCCESS_RADIUS,
            "collision": bool(collision),
            "embodiment": embodiment,  # 0 base, 1 arm, None after reset
        }

    # ------------------------------------------------------------------------ ground truth
    @property
    def oracle(self):
        if self._oracle is None:
            from mmdirector.sim.reachability import ReachabilityOracle
            self._oracle = ReachabilityOracle(self.world)
        return self._oracle

    def reachable(self, base_pose) -> bool:
        """Is there a collision-free arm configuration from this base pose (base fixed) that puts
        the fingertip midpoint within 0.1 m of the goal?"""
        return self.oracle.reachable(base_pose)

    def reachable_many(self, base_poses):
        """`reachable` for an (N, 3) array of base poses at once (N,) bool."""
        return self.oracle.reachable_many(base_poses)

    def path_reachable(self, base_pose) -> bool:
        """As `reachable`, with a collision-free joint path from the stowed arm (action lattice)."""
        return self.oracle.path_reachable(base_pose)

    def reachability_map(self, **kwargs):
        return self.oracle.reachability_map(**kwargs)

    def goal_in_view(self) -> bool:
        return self.world.goal_in_view(self.base_pose, self.q)


_FRACTIONS = {n: [1.0] + [i / n for i in range(1, n)] for n in (ARM_SUBSTEPS, BASE_SUBSTEPS)}


def _wrap_delta(d):
    d = np.array(d, dtype=np.float64)
    d[2] = robot.wrap_angle(d[2])
    return d
