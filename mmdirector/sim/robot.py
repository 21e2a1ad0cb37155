"""An HSR-like mobile manipulator built from primitive shapes.

Dimensions and joint limits follow the public HSR-B description (docs/reference.md section 3).
The robot is kinematic: a state is a base pose (x, y, yaw) and three arm joints
(arm_lift, arm_flex, wrist_flex); arm_roll and wrist_roll are fixed at 0.

Frames: the base frame sits on the floor at the base centre, x forward, y left, z up.
arm_flex and wrist_flex rotate about -y, so every arm configuration keeps the hand in the
sagittal plane y = FLEX_OFFSET[1]. `fingertip_position` is the analytic forward kinematics used
by the environment, the reachability oracle and the expert; a test checks it against PyBullet.
"""
from __future__ import annotations

import hashlib
import math
import os
import tempfile

import numpy as np

ROBOT_VERSION = "hsr-like-1"

BASE_RADIUS = 0.215
BASE_HEIGHT = 0.20
LIFT_Z = 0.340  # arm_lift joint above the floor
FLEX_OFFSET = np.array([0.141, 0.078, 0.0])  # arm_flex joint from the lift link
UPPER_ARM = np.array([0.005, 0.0, 0.345])  # arm_roll (= wrist_flex) from the flex link
HAND = np.array([0.012, 0.0, 0.1405 + 0.095])  # fingertip midpoint from the wrist_flex joint
PALM = np.array([0.012, 0.0, 0.1405])
LASER = np.array([0.1675, 0.0, 0.184])
CAMERA_Z0 = 0.97  # head camera height with the torso down
CAMERA_X = 0.05
CAMERA_FOV_DEG = 60.0

JOINT_NAMES = ("arm_lift", "arm_flex", "wrist_flex")
JOINT_LOW = np.array([0.0, -2.62, -1.92])
JOINT_HIGH = np.array([0.69, 0.0, 1.22])
# Stowed: lift down, upper arm vertical, hand pointing forward (HSR's neutral pose with arm_roll = 0).
STOWED = np.array([0.0, 0.0, -np.pi / 2])
# The lowest the wrist or fingertips may go: a workspace limit like a joint limit (no signal).
MIN_HAND_Z = 0.03


def wrap_angle(angle):
    """An angle (or array of angles, radians) wrapped to [-pi, pi): the base's yaw and yaw
    differences everywhere (environment, expert, oracle, scripts)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def _rot_y(angle, v):
    """Rotate vector(s) v (..., 3) in the x-z plane by `angle` about +y (broadcasts)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[0] + s * v[2], np.zeros_like(c * v[0]), -s * v[0] + c * v[2]], axis=-1)


def arm_points(q):
    """Shoulder, wrist and fingertip midpoint in the base frame.

    q: (..., 3) joints (lift, flex, wrist). Returns three arrays (..., 3).
    """
    q = np.asarray(q, dtype=np.float64)
    lift, flex, wrist = q[..., 0], q[..., 1], q[..., 2]
    shoulder = np.stack(np.broadcast_arrays(FLEX_OFFSET[0], FLEX_OFFSET[1], LIFT_Z + lift), axis=-1)
    elbow = shoulder + _rot_y(-flex, UPPER_ARM)
    elbow[..., 1] = FLEX_OFFSET[1]
    tip = elbow + _rot_y(-(flex + wrist), HAND)
    tip[..., 1] = FLEX_OFFSET[1]
    return shoulder, elbow, tip


def fingertip_position(q):
    """Fingertip midpoint (..., 3) in the base frame for joints q (..., 3)."""
    return arm_points(q)[2]


def arm_heights_and_tip(q):
    """Scalar fast path for one configuration (the environment's hot loop): elbow height,
    fingertip height, and the fingertip (3,) in the base frame."""
    lift, flex, wrist = float(q[0]), float(q[1]), float(q[2])
    t1, psi = -flex, -(flex + wrist)
    c1, s1, cp, sp = math.cos(t1), math.sin(t1), math.cos(psi), math.sin(psi)
    ex = FLEX_OFFSET[0] + UPPER_ARM[0] * c1 + UPPER_ARM[2] * s1
    ez = LIFT_Z + lift - UPPER_ARM[0] * s1 + UPPER_ARM[2] * c1
    tx = ex + HAND[0] * cp + HAND[2] * sp
    tz = ez - HAND[0] * sp + HAND[2] * cp
    return ez, tz, np.array([tx, FLEX_OFFSET[1], tz])


def camera_height(lift):
    """The head camera rises with the torso, which lifts by half of arm_lift."""
    return CAMERA_Z0 + 0.5 * lift


def base_to_world(base_pose, p):
    """Points p (..., 3) from the base frame at base_pose (x, y, yaw) to the world frame."""
    x, y, yaw = base_pose
    c, s = np.cos(yaw), np.sin(yaw)
    p = np.asarray(p, dtype=np.float64)
    return np.stack([x + c * p[..., 0] - s * p[..., 1], y + s * p[..., 0] + c * p[..., 1], p[..., 2]], axis=-1)


def world_to_base(base_pose, p):
    """Points p (..., 3) from the world frame to the frame of base_pose (x, y, yaw)."""
    pose = np.asarray(base_pose, dtype=np.float64)
    x, y, yaw = pose[..., 0], pose[..., 1], pose[..., 2]
    c, s = np.cos(yaw), np.sin(yaw)
    p = np.asarray(p, dtype=np.float64)
    dx, dy = p[..., 0] - x, p[..., 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p[..., 2] + 0 * dx], axis=-1)


def _box(name, size, xyz, rgba, rpy="0 0 0"):
    sx, sy, sz = size
    geo = f'<geometry><box size="{sx} {sy} {sz}"/></geometry>'
    return _link(name, geo, xyz, rgba, rpy)


def _cyl(name, radius, length, xyz, rgba, rpy="0 0 0"):
    geo = f'<geometry><cylinder radius="{radius}" length="{length}"/></geometry>'
    return _link(name, geo, xyz, rgba, rpy)


def _link(name, geo, xyz, rgba, rpy):
    x, y, z = xyz
    origin = f'<origin xyz="{x} {y} {z}" rpy="{rpy}"/>'
    return (f'<link name="{name}"><inertial><mass value="0.1"/><inertia ixx="1e-3" ixy="0" ixz="0" '
            f'iyy="1e-3" iyz="0" izz="1e-3"/></inertial>'
            f'<visual>{origin}{geo}<material name="{name}_m"><color rgba="{rgba}"/></material></visual>'
            f'<collision>{origin}{geo}</collision></link>')


def _joint(name, kind, parent, child, xyz, axis="0 0 1", limit=None):
    x, y, z = xyz
    lim = ""
    if limit is not None:
        lim = f'<limit lower="{limit[0]}" upper="{limit[1]}" effort="100" velocity="1"/>'
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x} {y} {z}" rpy="0 0 0"/><axis xyz="{axis}"/>{lim}</joint>')


def urdf_text() -> str:
    """The robot's URDF, generated from the constants above (one source of truth)."""
    white, grey, dark = "0.92 0.92 0.92 1", "0.55 0.55 0.6 1", "0.15 0.15 0.2 1"
    L = UPPER_ARM[2]
    parts = [
        '<?xml version="1.0"?><robot name="hsr_like">',
        _cyl("base_link", BASE_RADIUS, BASE_HEIGHT, (0, 0, 0.01 + BASE_HEIGHT / 2), white),
        # Torso column and head ride on a prismatic joint set to half of arm_lift.
        _box("torso_link", (0.14, 0.12, 0.62), (-0.06, -0.03, 0.31), grey),
        _joint("torso_lift_joint", "prismatic", "base_link", "torso_link", (0, 0, BASE_HEIGHT), "0 0 1", (0, 0.345)),
        _box("head_link", (0.10, 0.16, 0.12), (0.0, 0.0, 0.0), dark),
        _joint("head_joint", "fixed", "torso_link", "head_link", (CAMERA_X - 0.06, 0, CAMERA_Z0 - BASE_HEIGHT + 0.02)),
        _box("arm_lift_link", (0.10, 0.06, 0.10), (0.07, 0.06, 0.0), grey),
        _joint("arm_lift_joint", "prismatic", "base_link", "arm_lift_link", (0, 0, LIFT_Z), "0 0 1",
               (JOINT_LOW[0], JOINT_HIGH[0])),
        _box("arm_flex_link", (0.07, 0.07, L), (0.0, 0.0, L / 2), white),
        _joint("arm_flex_joint", "revolute", "arm_lift_link", "arm_flex_link", tuple(FLEX_OFFSET), "0 -1 0",
               (JOINT_LOW[1], JOINT_HIGH[1])),
        _box("wrist_flex_link", (0.06, 0.06, 0.10), (0.0, 0.0, 0.05), grey),
        _joint("wrist_flex_joint", "revolute", "arm_flex_link", "wrist_flex_link", tuple(UPPER_ARM), "0 -1 0",
               (JOINT_LOW[2], JOINT_HIGH[2])),
        _box("palm_link", (0.04, 0.10, 0.04), (0.0, 0.0, 0.0), dark),
        _joint("palm_joint", "fixed", "wrist_flex_link", "palm_link", tuple(PALM)),
        _box("finger_l_link", (0.02, 0.015, 0.085), (0.0, 0.0, 0.0), dark),
        _joint("finger_l_joint", "fixed", "palm_link", "finger_l_link", (0, 0.035, 0.0525)),
        _box("finger_r_link", (0.02, 0.015, 0.085), (0.0, 0.0, 0.0), dark),
        _joint("finger_r_joint", "fixed", "palm_link", "finger_r_link", (0, -0.035, 0.0525)),
        # A frame without geometry at the fingertip midpoint (checked against the analytic FK).
        '<link name="fingertip_link"><inertial><mass value="0.001"/><inertia ixx="1e-6" ixy="0" ixz="0" '
        'iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>',
        _joint("fingertip_joint", "fixed", "palm_link", "fingertip_link", (0, 0, HAND[2] - PALM[2])),
        "</robot>",
    ]
    return "".join(parts)


def urdf_path() -> str:
    """Write the URDF (named by a hash of its text) into a temporary folder and return its path."""
    text = urdf_text()
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    path = os.path.join(tempfile.gettempdir(), f"mmdirector_{ROBOT_VERSION}_{digest}.urdf")
    if not os.path.exists(path):
        tmp = f"{path}.{os.getpid()}.tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return path
