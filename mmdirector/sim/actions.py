"""The predefined action table: a discrete index selects one array over
(base_forward [m], base_yaw [rad], arm_lift [m], arm_flex [rad], wrist_flex [rad]).

Every index belongs to exactly one embodiment (BASE or ARM), and each group has a "hold" index,
so a policy restricted to one embodiment can always stand still.

Step sizes. The base moves 0.08 m or turns 0.15 rad per step (0.16 m/s and 0.3 rad/s at the
0.5 s control period, within the HSR's 0.22 m/s and 0.75 rad/s), so an episode from the far start
area takes about 40-60 steps. The arm has every sign combination of its three joints (26 arrays),
each joint stepping by at most 1/12 of its range. Any arm configuration on the action lattice is
therefore at most max_i |k_i| <= 12 steps from the stowed pose, which is what predictive
reachability (horizon 18) needs; tests/test_sim.py checks it from reachable base poses.
"""
from __future__ import annotations

import itertools

import numpy as np

from mmdirector.sim import robot

ACTION_TABLE_VERSION = "v1"
BASE, ARM = 0, 1
EMBODIMENTS = ("base", "arm")

BASE_STEP = 0.08
YAW_STEP = 0.15
# One step per joint, sized so that every joint reaches either limit from the stowed pose in at
# most MAX_ARM_STEPS steps. A joint whose step would cross its limit stays where it is, so the arm
# always sits on the lattice STOWED + k * ARM_STEP (k integer).
MAX_ARM_STEPS = 12
ARM_STEP = np.array([0.0575, 0.2184, 0.26])
assert np.all(np.maximum(robot.JOINT_HIGH - robot.STOWED, robot.STOWED - robot.JOINT_LOW) / ARM_STEP
              <= MAX_ARM_STEPS)


def _build():
    names, arrays, groups = [], [], []

    def add(name, vec, group):
        names.append(name)
        arrays.append(np.asarray(vec, dtype=np.float64))
        groups.append(group)

    add("base_hold", [0, 0, 0, 0, 0], BASE)
    add("forward", [BASE_STEP, 0, 0, 0, 0], BASE)
    add("backward", [-BASE_STEP, 0, 0, 0, 0], BASE)
    add("yaw_left", [0, YAW_STEP, 0, 0, 0], BASE)
    add("yaw_right", [0, -YAW_STEP, 0, 0, 0], BASE)
    add("arm_hold", [0, 0, 0, 0, 0], ARM)
    sign = {-1: "-", 0: "0", 1: "+"}
    for k in itertools.product((-1, 0, 1), repeat=3):
        if k == (0, 0, 0):
            continue
        name = "arm_" + "".join(f"{j}{sign[s]}" for j, s in zip(("L", "F", "W"), k))
        add(name, [0, 0, *(np.array(k) * ARM_STEP)], ARM)
    return tuple(names), np.stack(arrays), np.array(groups, dtype=np.int64)


NAMES, TABLE, GROUP = _build()
NUM_ACTIONS = len(NAMES)
BASE_HOLD = NAMES.index("base_hold")
ARM_HOLD = NAMES.index("arm_hold")
# (2, A) boolean masks: MASKS[m] marks the actions of embodiment m (the worker's mask).
MASKS = np.stack([GROUP == BASE, GROUP == ARM])
# Integer joint-lattice steps of every arm action, (A, 3) in {-1, 0, 1}.
LATTICE = np.round(TABLE[:, 2:] / ARM_STEP).astype(np.int64)


def lattice_offset(q) -> np.ndarray:
    """Arm joints (..., 3) -> their integer lattice offset from the stowed pose (..., 3)."""
    return np.round((np.asarray(q, dtype=np.float64) - robot.STOWED) / ARM_STEP).astype(np.int64)


def check_index(index) -> int:
    """Validate an action index and return it as int; raises ValueError naming the bad value."""
    try:
        i = int(index)
    except (TypeError, ValueError):
        raise ValueError(f"action must be an integer index in [0, {NUM_ACTIONS}), got {index!r}") from None
    if i != index and not (isinstance(index, np.ndarray) and index.shape == ()):
        raise ValueError(f"action must be an integer index in [0, {NUM_ACTIONS}), got {index!r}")
    if not 0 <= i < NUM_ACTIONS:
        raise ValueError(f"action index {i} is out of range: valid indices are 0..{NUM_ACTIONS - 1} "
                         f"({', '.join(NAMES[:6])}, ...)")
    return i


def embodiment_of(index) -> int:
    """BASE (0) or ARM (1) for an action index (the post-hoc classification for Director/DreamerV2)."""
    return int(GROUP[check_index(index)])


def index_of(name: str) -> int:
    if name not in NAMES:
        raise ValueError(f"unknown action name {name!r}; valid names: {', '.join(NAMES)}")
    return NAMES.index(name)


def arm_action_for(step) -> int:
    """The arm action index whose lattice step equals `step` (3 ints in {-1, 0, 1})."""
    step = tuple(int(s) for s in step)
    if step == (0, 0, 0):
        return ARM_HOLD
    for i in np.flatnonzero(GROUP == ARM):
        if tuple(LATTICE[i]) == step:
            return int(i)
    raise ValueError(f"no arm action moves the joints by lattice step {step}")
