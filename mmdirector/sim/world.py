"""The PyBullet world: scene, kinematic robot, collision queries, cameras and the 2-D laser.

One `World` owns one DIRECT PyBullet client (no GUI, TinyRenderer on the CPU), so several worlds
can live in one process. The robot is kinematic: `set_state` places it; nothing is simulated.
"""
from __future__ import annotations

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils import bullet_client

from mmdirector.sim import robot
from mmdirector.sim.scenes import Scene

DEPTH_FAR = 6.0  # depth images map 0..DEPTH_FAR metres to 0..255
RAY_RANGE = 4.0  # laser range [m]; rays report distance / RAY_RANGE in [0, 1]
RAY_FOV = 2.1  # laser beams span -RAY_FOV..RAY_FOV rad around the base's heading
HEAD_TILT = -0.45  # rad, fixed: the goal is in view from the start areas and the hand at the goal
GOAL_RADIUS = 0.05


def _yaw_quat(yaw):
    return (0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2)))


class World:
    def __init__(self, scene: Scene, resolution: int = 64, camera: str = "head", num_rays: int = 0):
        if camera not in ("head", "third_person"):
            raise ValueError(f"camera must be 'head' or 'third_person', got {camera!r}")
        self.scene = scene
        self.resolution = int(resolution)
        self.camera = camera
        self.num_rays = int(num_rays)
        self.goal = np.asarray(scene.goal, dtype=np.float64)
        c = self.client = bullet_client.BulletClient(connection_mode=p.DIRECT)
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.floor = c.loadURDF("plane100.urdf")
        # A checkerboard floor makes the base's own motion visible even in the empty scene.
        c.changeVisualShape(self.floor, -1, textureUniqueId=c.loadTexture("checker_blue.png"),
                            rgbaColor=scene.floor_rgba)
        goal_vis = c.createVisualShape(p.GEOM_SPHERE, radius=GOAL_RADIUS, rgbaColor=[0.02, 0.02, 0.02, 1])
        self.goal_body = c.createMultiBody(0, -1, goal_vis, self.goal.tolist())
        self.scene_body = self._build_obstacles(scene.obstacles)
        self.robot = c.loadURDF(robot.urdf_path(), [0, 0, 0], useFixedBase=True,
                                flags=p.URDF_ENABLE_CACHED_GRAPHICS_SHAPES)
        names = {c.getJointInfo(self.robot, j)[1].decode(): j for j in range(c.getNumJoints(self.robot))}
        self._torso = names["torso_lift_joint"]
        self._joints = [names["arm_lift_joint"], names["arm_flex_joint"], names["wrist_flex_joint"]]
        self._state_joints = [self._torso] + self._joints
        self._cid = c._client  # raw pybullet calls in the hot loop skip BulletClient's wrapper
        self.link_index = {c.getJointInfo(self.robot, j)[12].decode(): j for j in range(c.getNumJoints(self.robot))}
        fov = robot.CAMERA_FOV_DEG
        self._proj = c.computeProjectionMatrixFOV(fov, 1.0, 0.05, DEPTH_FAR)
        self._near, self._far = 0.05, DEPTH_FAR
        self._state = None
        ang = np.linspace(-RAY_FOV, RAY_FOV, max(self.num_rays, 1)) if self.num_rays else np.zeros(0)
        self._ray_dirs = np.stack([np.cos(ang), np.sin(ang)], -1)  # (N, 2) in the base frame
        # Beams start where they leave the base cylinder, so the laser never sees its own robot base.
        lx = robot.LASER[0]
        r = robot.BASE_RADIUS + 0.01
        proj = self._ray_dirs[:, 0] * lx
        self._ray_start = -proj + np.sqrt(proj ** 2 - lx ** 2 + r ** 2)  # (N,) distance from the laser

    def _build_obstacles(self, obstacles):
        """All obstacles as the links of one static multibody: one collision query covers them."""
        if not obstacles:
            return None
        c = self.client
        cols, viss = [], []
        for o in obstacles:
            if o.kind == "box":
                cols.append(c.createCollisionShape(p.GEOM_BOX, halfExtents=o.size))
                viss.append(c.createVisualShape(p.GEOM_BOX, halfExtents=o.size, rgbaColor=o.rgba))
            elif o.kind == "cylinder":
                cols.append(c.createCollisionShape(p.GEOM_CYLINDER, radius=o.size[0], height=o.size[1]))
                viss.append(c.createVisualShape(p.GEOM_CYLINDER, radius=o.size[0], length=o.size[1],
                                                rgbaColor=o.rgba))
            else:
                raise ValueError(f"scene {self.scene.name!r}: unknown obstacle kind {o.kind!r}")
        first, rest = obstacles[0], obstacles[1:]
        n = len(rest)
        return c.createMultiBody(
            0, cols[0], viss[0], first.position, first.quaternion,
            linkMasses=[0] * n, linkCollisionShapeIndices=cols[1:], linkVisualShapeIndices=viss[1:],
            linkPositions=[np.subtract(o.position, first.position).tolist() for o in rest],
            linkOrientations=[o.quaternion for o in rest],
            linkInertialFramePositions=[[0, 0, 0]] * n, linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=[0] * n, linkJointTypes=[p.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n,
            baseInertialFramePosition=[0, 0, 0], baseInertialFrameOrientation=[0, 0, 0, 1],
        ) if n else c.createMultiBody(0, cols[0], viss[0], first.position, first.quaternion)

    # ----------------------------------------------------------------------------------- state
    def set_state(self, base_pose, q):
        """Place the robot at base_pose (x, y, yaw) with arm joints q (lift, flex, wrist)."""
        key = (float(base_pose[0]), float(base_pose[1]), float(base_pose[2]), float(q[0]), float(q[1]), float(q[2]))
        if key == self._state:
            return
        cid = self._cid
        p.resetBasePositionAndOrientation(self.robot, [key[0], key[1], 0.0], _yaw_quat(key[2]), physicsClientId=cid)
        p.resetJointStatesMultiDof(self.robot, self._state_joints, [[0.5 * key[3]], [key[3]], [key[4]], [key[5]]],
                                   physicsClientId=cid)
        self._state = key

    def collides(self, base_pose, q) -> bool:
        """Would the robot at (base_pose, q) intersect the scene's obstacles? (Moves the robot.)"""
        if self.scene_body is None:
            return False
        self.set_state(base_pose, q)
        return len(p.getClosestPoints(self.robot, self.scene_body, 0.0, physicsClientId=self._cid)) > 0

    def link_position(self, name):
        return np.array(self.client.getLinkState(self.robot, self.link_index[name])[4])

    # ---------------------------------------------------------------------------- sensing
    def head_camera(self, base_pose, lift):
        """Eye, target and up vector of the head camera (fixed tilt HEAD_TILT)."""
        x, y, yaw = base_pose
        c, s = np.cos(yaw), np.sin(yaw)
        eye = np.array([x + c * robot.CAMERA_X, y + s * robot.CAMERA_X, robot.camera_height(lift)])
        ct, st = np.cos(HEAD_TILT), np.sin(HEAD_TILT)
        fwd = np.array([ct * c, ct * s, st])
        up = np.array([-st * c, -st * s, ct])
        return eye, eye + fwd, up

    def render(self, base_pose, q, width=None, height=None, eye=None, target=None, up=(0, 0, 1), fov=None):
        """RGB (H, W, 3) uint8 and depth (H, W, 1) uint8 (0..255 = 0..DEPTH_FAR m) from the
        robot's camera (default) or from an explicit eye/target."""
        self.set_state(base_pose, q)
        w = int(width or self.resolution)
        h = int(height or self.resolution)
        if eye is None:
            if self.camera == "head":
                eye, target, up = self.head_camera(base_pose, q[0])
            else:
                eye, target = self.scene.overview_eye, self.scene.overview_target
        view = p.computeViewMatrix(list(map(float, eye)), list(map(float, target)), list(map(float, up)))
        proj = self._proj if (fov is None and w == h) else p.computeProjectionMatrixFOV(
            fov or robot.CAMERA_FOV_DEG, w / h, self._near, self._far)
        _, _, rgba, zbuf, _ = p.getCameraImage(w, h, view, proj, renderer=p.ER_TINY_RENDERER,
                                               flags=p.ER_NO_SEGMENTATION_MASK, shadow=0, physicsClientId=self._cid)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[..., :3]
        z = np.asarray(zbuf, dtype=np.float32).reshape(h, w)
        dist = self._far * self._near / (self._far - (self._far - self._near) * z)
        depth = np.clip(np.rint(dist * (255.0 / self._far)), 0, 255).astype(np.uint8)[..., None]
        return np.ascontiguousarray(rgb), depth

    def rays(self, base_pose):
        """The 2-D laser: (N,) float32 distances / RAY_RANGE in [0, 1], beams over -2.1..2.1 rad."""
        if self.num_rays == 0:
            return np.zeros(0, np.float32)
        x, y, yaw = base_pose
        c, s = np.cos(yaw), np.sin(yaw)
        origin = np.array([x + c * robot.LASER[0], y + s * robot.LASER[0]])
        d = np.stack([c * self._ray_dirs[:, 0] - s * self._ray_dirs[:, 1],
                      s * self._ray_dirs[:, 0] + c * self._ray_dirs[:, 1]], -1)
        start = np.empty((len(d), 3))
        end = np.empty((len(d), 3))
        start[:, :2] = origin + d * self._ray_start[:, None]
        end[:, :2] = origin + d * RAY_RANGE
        start[:, 2] = end[:, 2] = robot.LASER[2]
        hits = p.rayTestBatch(start, end, numThreads=1, physicsClientId=self._cid)
        frac = np.fromiter((h[2] if h[0] >= 0 else 1.0 for h in hits), np.float64, len(hits))
        dist = self._ray_start / RAY_RANGE + frac * (1.0 - self._ray_start / RAY_RANGE)
        return dist.astype(np.float32)

    def goal_in_view(self, base_pose, q) -> bool:
        """Is the goal inside the head camera's field of view and not hidden behind anything?"""
        eye, target, up = self.head_camera(base_pose, q[0])
        fwd = target - eye
        left = np.cross(up, fwd)
        v = self.goal - eye
        depth = float(v @ fwd)
        half = np.tan(np.radians(robot.CAMERA_FOV_DEG) / 2)
        if depth <= 0.05 or abs(v @ left) / depth > half or abs(v @ up) / depth > half:
            return False
        self.set_state(base_pose, q)
        end = self.goal - v / np.linalg.norm(v) * (GOAL_RADIUS + 0.005)
        hit = self.client.rayTest(eye.tolist(), end.tolist())[0]
        return hit[0] < 0

    def close(self):
        try:
            self.client.disconnect()
        except Exception:  # already disconnected
            pass
