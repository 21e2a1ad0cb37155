"""The paper's four reaching environments as data: goal, obstacles, start areas, lengths.

Each scene is built from primitive shapes. The goal is a black sphere at a fixed place per scene.
Start areas ("near", "mid", "far"; "far" is the default, as in the paper's main experiments) are
boxes over (x, y, yaw) sampled uniformly at reset.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Obstacle:
    kind: str  # "box" (size = half extents) or "cylinder" (size = (radius, length))
    size: tuple
    position: tuple
    rgba: tuple
    quaternion: tuple = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Scene:
    name: str  # short name used on the command line
    env_id: str  # gymnasium id
    goal: tuple  # goal sphere centre (x, y, z) [m]
    obstacles: tuple = ()
    start_areas: dict = field(default_factory=dict)  # name -> ((x, y, yaw) low, (x, y, yaw) high)
    bounds: tuple = ((-3.8, 1.0), (-1.6, 1.6))  # (x range, y range) of the reachability map / planner
    rays: bool = False  # the 2-D laser is on by default where obstacles exist
    train_length: int = 80  # fixed length of training-collection episodes (~1.5x the longest demo)
    eval_length: int = 80  # time limit of evaluation episodes
    overview_eye: tuple = (-4.6, -2.6, 3.0)
    overview_target: tuple = (-1.4, 0.0, 0.3)
    floor_rgba: tuple = (1.0, 1.0, 1.0, 1.0)


def _stick(bottom, top, radius, rgba):
    """A cylinder from point `bottom` to point `top`."""
    bottom, top = np.asarray(bottom, float), np.asarray(top, float)
    axis = top - bottom
    length = float(np.linalg.norm(axis))
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis / length)
    w = 1.0 + float(np.dot(z, axis / length))
    q = np.array([*v, w])
    q /= np.linalg.norm(q)
    return Obstacle("cylinder", (radius, length), tuple((bottom + top) / 2), rgba, tuple(q))


def _table(x, y, sx, sy, height, rgba):
    """A table centred at (x, y) with top size (sx, sy) [m]: a top and four legs."""
    top = Obstacle("box", (sx / 2, sy / 2, 0.02), (x, y, height - 0.02), rgba)
    legs = tuple(Obstacle("box", (0.025, 0.025, (height - 0.04) / 2),
                          (x + ix * (sx / 2 - 0.05), y + iy * (sy / 2 - 0.05), (height - 0.04) / 2),
                          tuple(np.array(rgba) * (0.7, 0.7, 0.7, 1.0)))
                 for ix in (-1, 1) for iy in (-1, 1))
    return (top,) + legs


# Goals sit well away (> 0.2 m) from where the stowed hand travels (z = 0.67 m), so driving with
# the arm stowed never reaches the goal by accident: the arm stage is always needed.
GOAL_Z = 0.45

_FRONT_AREAS = {
    "far": ((-3.3, -0.5, -0.35), (-2.9, 0.5, 0.35)),
    "mid": ((-2.3, -0.5, -0.35), (-1.9, 0.5, 0.35)),
    "near": ((-1.5, -0.5, -0.35), (-1.1, 0.5, 0.35)),
}

EMPTY = Scene(
    name="empty", env_id="mmdirector/Empty-v0", goal=(0.0, 0.0, GOAL_Z),
    start_areas=_FRONT_AREAS, train_length=95, eval_length=95,  # longest demo 62
)

OBSTACLE_BASE = Scene(
    name="obstacle_base", env_id="mmdirector/ObstacleBase-v0", goal=(0.0, 0.0, GOAL_Z),
    # A low block between the start area and the goal: the base must drive around it, the camera
    # sees the goal over it, and the arm near the goal never meets it.
    obstacles=(Obstacle("box", (0.2, 0.55, 0.2), (-1.6, 0.0, 0.2), (0.85, 0.35, 0.2, 1.0)),),
    start_areas={
        "far": _FRONT_AREAS["far"],
        "mid": ((-2.5, -0.5, -0.35), (-2.1, 0.5, 0.35)),
        "near": ((-1.2, -0.5, -0.35), (-0.9, 0.5, 0.35)),
    },
    rays=True, train_length=125, eval_length=125,  # longest demo 83
)

OBSTACLE_ARM = Scene(
    name="obstacle_arm", env_id="mmdirector/ObstacleArm-v0", goal=(0.0, 0.0, GOAL_Z),
    obstacles=(
        # A block below the goal ...
        Obstacle("box", (0.15, 0.15, 0.16), (0.0, 0.0, 0.16), (0.3, 0.5, 0.85, 1.0)),
        # ... and a stick leaning diagonally over its front-left corner: arm motions from the
        # front-left pass through it (it blocks about a tenth of the base poses from which the
        # arm would reach the goal in the empty scene, some by the end pose, some by the path).
        _stick((-0.26, 0.30, 0.0), (-0.13, 0.17, 0.95), 0.03, (0.9, 0.75, 0.1, 1.0)),
    ),
    start_areas=_FRONT_AREAS, rays=True, train_length=85, eval_length=85,  # longest demo 56
)

_WALL = (0.85, 0.8, 0.7, 1.0)
ROOM = Scene(
    name="room", env_id="mmdirector/Room-v0", goal=(-0.10, 0.45, 0.85),
    obstacles=(
        # walls of a 5.2 m x 4.4 m room
        Obstacle("box", (2.6, 0.05, 0.5), (-1.4, 2.25, 0.5), _WALL),
        Obstacle("box", (2.6, 0.05, 0.5), (-1.4, -2.25, 0.5), _WALL),
        Obstacle("box", (0.05, 2.2, 0.5), (1.25, 0.0, 0.5), (0.75, 0.8, 0.85, 1.0)),
        Obstacle("box", (0.05, 2.2, 0.5), (-4.05, 0.0, 0.5), (0.75, 0.8, 0.85, 1.0)),
        # the goal's table (the goal is above its near-left corner) and other furniture
        *_table(0.35, 0.75, 1.0, 0.7, 0.72, (0.6, 0.4, 0.2, 1.0)),
        *_table(-1.6, 1.55, 0.8, 0.6, 0.7, (0.2, 0.35, 0.8, 1.0)),
        *_table(-2.2, -1.65, 0.7, 0.7, 0.5, (0.25, 0.65, 0.3, 1.0)),
        Obstacle("box", (0.2, 0.45, 0.5), (0.95, -1.5, 0.5), (0.75, 0.2, 0.2, 1.0)),  # shelf
        Obstacle("box", (0.3, 0.6, 0.225), (-3.6, 1.4, 0.225), (0.5, 0.3, 0.6, 1.0)),  # sofa
        Obstacle("box", (0.25, 0.2, 0.4), (-0.9, -1.95, 0.4), (0.95, 0.55, 0.1, 1.0)),  # cabinet
    ),
    start_areas={
        "far": ((-3.4, -0.7, 0.0), (-2.9, 0.1, 0.5)),
        "mid": ((-2.3, -0.5, 0.0), (-1.9, 0.3, 0.5)),
        "near": ((-1.3, -0.3, 0.0), (-1.0, 0.3, 0.5)),
    },
    bounds=((-4.0, 1.2), (-2.2, 2.2)), rays=True, train_length=85, eval_length=85,  # longest demo 56
    overview_eye=(-4.9, -3.2, 3.4), overview_target=(-1.3, 0.2, 0.2),
)

SCENES = {s.name: s for s in (EMPTY, OBSTACLE_BASE, OBSTACLE_ARM, ROOM)}

# ------------------------------------------------------------------------- your own scene
# A scene file is JSON with the fields of Scene (`name`, `goal`, `start_areas` required; the rest
# default as above) and `obstacles` as a list of {"kind", "size", "position", "rgba"[,
# "quaternion"]}; every command takes its path where it takes an environment name (env=my.json).
# docs/scenes.md walks through one (examples/scenes/kitchen.json).
_LOADED: dict = {}  # absolute path -> (mtime, Scene)
_OBSTACLE_KEYS = {"kind": None, "size": None, "position": 3, "rgba": 4, "quaternion": 4}


def _numbers(path, key, value, length=None) -> tuple:
    """value as a tuple of floats (of `length`), or a ValueError naming the file and key."""
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: {key!r} must be a list of numbers, got {value!r}") from None
    if length is not None and len(out) != length:
        raise ValueError(f"{path}: {key!r} must have {length} numbers, got {len(out)}")
    if not all(np.isfinite(out)):
        raise ValueError(f"{path}: {key!r} must be finite numbers, got {list(out)}")
    return out


def _obstacle(path, i, spec) -> Obstacle:
    where = f"obstacles[{i}]"
    if not isinstance(spec, dict):
        raise ValueError(f"{path}: {where} must be an object with kind, size, position, rgba")
    unknown = sorted(set(spec) - set(_OBSTACLE_KEYS))
    missing = sorted({"kind", "size", "position", "rgba"} - set(spec))
    if unknown or missing:
        raise ValueError(f"{path}: {where}: " + (f"unknown key {unknown[0]!r}" if unknown else f"missing key {missing[0]!r}")
                         + f"; its keys are {', '.join(_OBSTACLE_KEYS)}")
    sizes = {"box": 3, "cylinder": 2}  # box: half extents; cylinder: (radius, length)
    if not isinstance(spec["kind"], str) or spec["kind"] not in sizes:
        raise ValueError(f"{path}: {where}.kind must be box or cylinder, got {spec['kind']!r}")
    values = {k: _numbers(path, f"{where}.{k}", spec[k], sizes[spec["kind"]] if k == "size" else n)
              for k, n in _OBSTACLE_KEYS.items() if k in spec and k != "kind"}
    if min(values["size"]) <= 0:
        raise ValueError(f"{path}: {where}.size must be positive, got {list(values['size'])}")
    return Obstacle(spec["kind"], **values)


def load_scene(path: str) -> Scene:
    """A Scene from a JSON file (see above); ValueError naming the file and the offending key."""
    import json
    full = os.path.abspath(path)
    if not os.path.isfile(full):
        raise ValueError(f"{path}: no such scene file")
    mtime = os.path.getmtime(full)
    if full in _LOADED and _LOADED[full][0] == mtime:
        return _LOADED[full][1]
    try:
        with open(full) as f:
            spec = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{path}: a scene file holds one JSON object")
    fields = {f.name for f in Scene.__dataclass_fields__.values()}
    unknown = sorted(set(spec) - fields)
    if unknown:
        raise ValueError(f"{path}: unknown key {unknown[0]!r}; a scene's keys are {', '.join(sorted(fields))}")
    for key in ("name", "goal", "start_areas"):
        if key not in spec:
            raise ValueError(f"{path}: missing key {key!r}")
    name = spec["name"]
    if not isinstance(name, str) or not name.replace("_", "").isalnum() or name in SCENES:
        raise ValueError(f"{path}: 'name' must be letters, digits and _ and not a built-in scene "
                         f"({', '.join(SCENES)}), got {name!r}")
    areas = spec["start_areas"]
    if not isinstance(areas, dict) or "far" not in areas:
        raise ValueError(f"{path}: 'start_areas' must map area names to [[x, y, yaw] low, [x, y, yaw] high] "
                         "and include 'far' (the default start area)")
    if not isinstance(spec.get("obstacles", []), list):
        raise ValueError(f"{path}: 'obstacles' must be a list of objects with kind, size, position, rgba")
    values = {"name": name, "env_id": spec.get("env_id", f"mmdirector/{name}"),
              "goal": _numbers(path, "goal", spec["goal"], 3),
              "obstacles": tuple(_obstacle(path, i, o) for i, o in enumerate(spec.get("obstacles", []))),
              "start_areas": {}}
    for area, box in areas.items():
        if not isinstance(box, (list, tuple)) or len(box) != 2:
            raise ValueError(f"{path}: start_areas.{area} must be [[x, y, yaw] low, [x, y, yaw] high]")
        low, high = (_numbers(path, f"start_areas.{area}", b, 3) for b in box)
        if any(lo > hi for lo, hi in zip(low, high)):
            raise ValueError(f"{path}: start_areas.{area}: low {list(low)} above high {list(high)}")
        values["start_areas"][area] = (low, high)
    if "bounds" in spec:
        bounds = spec["bounds"]
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise ValueError(f"{path}: 'bounds' must be [[x low, x high], [y low, y high]]")
        values["bounds"] = tuple(_numbers(path, f"bounds[{i}]", b, 2) for i, b in enumerate(bounds))
    for key in ("train_length", "eval_length"):
        if key in spec:
            if not isinstance(spec[key], int) or isinstance(spec[key], bool) or spec[key] < 1:
                raise ValueError(f"{path}: {key!r} must be a positive whole number, got {spec[key]!r}")
            values[key] = spec[key]
    if "rays" in spec:
        if not isinstance(spec["rays"], bool):
            raise ValueError(f"{path}: 'rays' must be true or false, got {spec['rays']!r}")
        values["rays"] = spec["rays"]
    for key, n in (("overview_eye", 3), ("overview_target", 3), ("floor_rgba", 4)):
        if key in spec:
            values[key] = _numbers(path, key, spec[key], n)
    scene = Scene(**values)
    check_geometry(scene, path)
    _LOADED[full] = (mtime, scene)
    return scene


FLOOR_HALF = 100.0  # [m] the floor plane (pybullet_data's plane100: 200 m x 200 m about the origin)
HAND_RADIUS = 0.05  # [m] half the palm's width: a goal closer than this to an obstacle cannot be reached
START_SAMPLES = 5  # per axis of a start area: the grid of poses of which at least one must be free
GOAL_RADII = np.arange(0.3, 0.951, 0.05)  # [m] base-goal distances searched for a pose that reaches the goal
GOAL_ANGLES = 24  # directions around the goal searched at each distance


def check_geometry(scene: Scene, path: str = None):
    """ValueError naming the file (path, else the scene's name) and the key where the scene's
    geometry is impossible: bounds empty; a goal or a start area outside the bounds (the floor area
    of the reachability map and the planner), a goal below the floor or above the hand's reach;
    an obstacle off the floor; a goal inside an obstacle or within HAND_RADIUS of one; a start area
    where no pose of a START_SAMPLES grid over it is collision-free with the arm stowed; a goal
    that no free base pose reaches by `path_reachable` (a ring search around it, facing it). Every
    scene file passes it when loaded (`render`, `demos`, `train`, ... share it)."""
    from mmdirector.sim import robot
    where = path or scene.name
    (x0, x1), (y0, y1) = scene.bounds
    if not (x0 < x1 and y0 < y1):
        raise ValueError(f"{where}: 'bounds' {[list(b) for b in scene.bounds]} must be [[x low, x high], "
                         "[y low, y high]] with low < high")

    def inside(x, y):
        return x0 <= x <= x1 and y0 <= y <= y1
    gx, gy, gz = scene.goal
    if not inside(gx, gy):
        raise ValueError(f"{where}: 'goal' {list(scene.goal)} lies outside the floor area 'bounds' "
                         f"(x {x0:g} to {x1:g}, y {y0:g} to {y1:g})")
    top = robot.LIFT_Z + robot.JOINT_HIGH[0] + np.linalg.norm(robot.UPPER_ARM) + np.linalg.norm(robot.HAND) + 0.1
    if not 0.0 < gz <= top:
        raise ValueError(f"{where}: 'goal' {list(scene.goal)}: its height must be above the floor and within "
                         f"the hand's reach (0 < z <= {top:.2f} m)")
    for area, (low, high) in scene.start_areas.items():
        if not (inside(*low[:2]) and inside(*high[:2])):
            raise ValueError(f"{where}: start_areas.{area} {[list(low), list(high)]} lies outside the floor area "
                             f"'bounds' (x {x0:g} to {x1:g}, y {y0:g} to {y1:g})")
    for i, o in enumerate(scene.obstacles):
        if max(abs(o.position[0]), abs(o.position[1])) > FLOOR_HALF:
            raise ValueError(f"{where}: obstacles[{i}].position {list(o.position)} lies off the floor "
                             f"(|x|, |y| <= {FLOOR_HALF:g} m)")
        if np.linalg.norm(o.quaternion) < 1e-9:
            raise ValueError(f"{where}: obstacles[{i}].quaternion {list(o.quaternion)} is zero (no rotation: 0, 0, 0, 1)")
        gap = _distance_to(o, scene.goal)
        if gap <= 0.0:
            raise ValueError(f"{where}: 'goal' {list(scene.goal)} lies inside obstacles[{i}] ({o.kind} at "
                             f"{list(o.position)}): no hand can reach it")
        if gap < HAND_RADIUS:
            raise ValueError(f"{where}: 'goal' {list(scene.goal)} is {gap:.3f} m from obstacles[{i}] ({o.kind} at "
                             f"{list(o.position)}), less than the hand's radius {HAND_RADIUS} m: no hand can reach it")
    _check_scene_poses(scene, where)


def _distance_to(o: Obstacle, point) -> float:
    """The distance [m] from point to obstacle o's surface; <= 0 inside it."""
    x, y, z, w = np.asarray(o.quaternion, float) / np.linalg.norm(o.quaternion)
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    local = rot.T @ (np.asarray(point, float) - np.asarray(o.position, float))
    if o.kind == "box":
        out = np.abs(local) - np.asarray(o.size, float)
    else:  # cylinder along its local z: (radius, length)
        out = np.array([np.hypot(local[0], local[1]) - o.size[0], abs(local[2]) - o.size[1] / 2])
    outside = np.linalg.norm(np.maximum(out, 0.0))
    return float(outside if outside > 0 else out.max())


def _check_scene_poses(scene: Scene, where: str):
    """ValueError naming start_areas.<area> where no pose of a grid over the area is free, or the
    goal where no free base pose on GOAL_RADII x GOAL_ANGLES around it, facing it, is
    `path_reachable` (the oracle's own test: the arm reaches the goal by its own actions)."""
    from mmdirector.sim import robot
    from mmdirector.sim.reachability import ReachabilityOracle, aim_yaw
    from mmdirector.sim.world import World
    world = World(scene, resolution=8)
    try:
        if scene.obstacles:
            for area, (low, high) in scene.start_areas.items():
                axes = [np.linspace(lo, hi, START_SAMPLES if hi > lo else 1) for lo, hi in zip(low, high)]
                grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
                if all(world.collides(pose, robot.STOWED) for pose in grid):
                    raise ValueError(f"{where}: start_areas.{area} {[list(low), list(high)]}: the robot collides with "
                                     f"an obstacle at every pose of a {START_SAMPLES}^3 grid over it (no "
                                     "collision-free start)")
        oracle, goal = ReachabilityOracle(world), np.asarray(scene.goal, float)
        (x0, x1), (y0, y1) = scene.bounds
        r, a = np.meshgrid(GOAL_RADII, np.linspace(0, 2 * np.pi, GOAL_ANGLES, endpoint=False), indexing="ij")
        xy = goal[:2] + np.stack([r.ravel() * np.cos(a.ravel()), r.ravel() * np.sin(a.ravel())], -1)
        poses = [(x, y, aim_yaw((x, y), goal)) for x, y in xy if x0 <= x <= x1 and y0 <= y <= y1]
        poses = [p for p in poses if not world.collides(p, robot.STOWED)]
        if poses:  # the planner only where a collision-free IK solution exists, nearest first
            reach = oracle.reachable_many(poses)
            if any(oracle.path_reachable(p) for p, ok in zip(poses, reach) if ok):
                return
        raise ValueError(f"{where}: 'goal' {list(scene.goal)}: no collision-free base pose within "
                         f"{GOAL_RADII[0]:.2f}-{GOAL_RADII[-1]:.2f} m of it, facing it, reaches it with the arm "
                         "(path_reachable): move the goal or the obstacles near it")
    finally:
        world.close()


def is_scene_file(name: str) -> bool:
    return name.endswith(".json")


def scene_name(env: str) -> str:
    """The short name behind an environment name, id or scene file (for folder and run names);
    for a scene file that cannot be read its file name without .json, else env itself (the
    option's validation reports either)."""
    try:
        return get_scene(env).name
    except ValueError:
        return os.path.basename(env)[:-len(".json")] if is_scene_file(env) else env


def scene_tag(scene: Scene) -> str:
    """A cache key of what the oracle's maps depend on: the name, and a scene file's contents."""
    import hashlib
    return scene.name if scene.name in SCENES else f"{scene.name}/{hashlib.sha1(repr(scene).encode()).hexdigest()[:12]}"


def scene_option(value: str, key: str = "env", or_all: bool = False) -> Scene:
    """get_scene(value) for a command's option `key`: a ConfigError naming the option where value
    names no scene (or_all: the option also takes "all", which its caller handles)."""
    from mmdirector.config import ConfigError
    try:
        return get_scene(value)
    except ValueError as e:
        raise ConfigError(f"option {key!r}: {e}" + (" or all" if or_all and not is_scene_file(value) else "")) from None


def get_scene(name: str) -> Scene:
    """The scene for a short name, a gymnasium id or the path of a scene file (*.json); an
    unknown name lists the valid ones."""
    if is_scene_file(name):
        return load_scene(name)
    for s in SCENES.values():
        if name in (s.name, s.env_id):
            return s
    raise ValueError(f"unknown environment {name!r}; valid environments: {', '.join(SCENES)} "
                     f"(or their ids {', '.join(s.env_id for s in SCENES.values())}), or the path of a scene file "
                     "(*.json, docs/scenes.md)")
