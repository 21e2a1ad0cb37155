"""Simulation: kinematics, limits, the 12-step arm bound, collisions, success, determinism, API."""
import os

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mmdirector
from mmdirector.sim import actions, robot
from mmdirector.sim.env import SUCCESS_RADIUS
from mmdirector.sim.reachability import aim_error, aim_yaw, solve_ik

ENVS = ["empty", "obstacle_base", "obstacle_arm", "room"]


@pytest.fixture(scope="module")
def envs():
    made = {n: mmdirector.make_env(n, mode="train") for n in ENVS}
    yield made
    for e in made.values():
        e.close()


def test_stretched_reach_is_about_072():
    tip = robot.fingertip_position([0.0, -np.pi / 2, 0.0])
    assert abs(np.hypot(tip[0], tip[1]) - 0.72) < 0.01
    # the hand stays in the sagittal plane of the arm for any configuration
    q = np.random.default_rng(0).uniform(robot.JOINT_LOW, robot.JOINT_HIGH, (100, 3))
    assert np.allclose(robot.fingertip_position(q)[:, 1], robot.FLEX_OFFSET[1])


def test_analytic_fk_matches_pybullet(envs):
    world = envs["room"].world
    rng = np.random.default_rng(1)
    for _ in range(20):
        pose = rng.uniform([-3, -1, -np.pi], [0, 1, np.pi])
        q = rng.uniform(robot.JOINT_LOW, robot.JOINT_HIGH)
        world.set_state(pose, q)
        expected = robot.base_to_world(pose, robot.fingertip_position(q))
        assert np.allclose(world.link_position("fingertip_link"), expected, atol=1e-5)
    assert np.allclose(robot.world_to_base(pose, robot.base_to_world(pose, [0.3, -0.2, 0.5])), [0.3, -0.2, 0.5])


def test_joint_limits_hold_under_any_actions(envs):
    env = envs["empty"]
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    arm = np.flatnonzero(actions.GROUP == actions.ARM)
    for a in list(rng.choice(arm, 300)) + [actions.index_of("arm_L+F0W0")] * 15 + [actions.index_of("arm_L0F-W0")] * 15:
        env.step(a)
        assert np.all(env.q >= robot.JOINT_LOW - 1e-9) and np.all(env.q <= robot.JOINT_HIGH + 1e-9)
        _, elbow, tip = robot.arm_points(env.q)
        assert min(elbow[2], tip[2]) >= robot.MIN_HAND_Z - 1e-9
    # the arm stays on the action lattice anchored at the stowed pose
    k = (env.q - robot.STOWED) / actions.ARM_STEP
    assert np.allclose(k, np.round(k), atol=1e-6)


def test_action_table_groups_and_errors():
    assert actions.NUM_ACTIONS == len(actions.GROUP) == actions.TABLE.shape[0]
    assert actions.GROUP[actions.BASE_HOLD] == actions.BASE and actions.GROUP[actions.ARM_HOLD] == actions.ARM
    # base actions never move the arm and arm actions never move the base
    assert np.all(actions.TABLE[actions.GROUP == actions.BASE][:, 2:] == 0)
    assert np.all(actions.TABLE[actions.GROUP == actions.ARM][:, :2] == 0)
    assert np.all(actions.MASKS.sum(0) == 1)
    for bad in (-1, actions.NUM_ACTIONS, 2.5, "x"):
        with pytest.raises(ValueError, match="action"):
            actions.check_index(bad)


def test_out_of_range_action_raises(envs):
    env = envs["empty"]
    env.reset(seed=0)
    with pytest.raises(ValueError, match="out of range"):
        env.step(actions.NUM_ACTIONS)


def test_unknown_environment_lists_valid_names():
    with pytest.raises(ValueError, match="empty, obstacle_base, obstacle_arm, room"):
        mmdirector.make_env("kitchen")


KITCHEN = os.path.join(os.path.dirname(__file__), "..", "examples", "scenes", "kitchen.json")


def test_scene_file_builds_an_environment_with_an_oracle():
    """examples/scenes/kitchen.json (docs/scenes.md): every field read, an environment that resets
    inside its start area, steps, and whose oracle finds the goal reachable from some base poses
    in front of the counter and from none in the start area."""
    from mmdirector.sim.scenes import get_scene, scene_name
    scene = get_scene(KITCHEN)
    assert (scene.name, scene.goal, scene.train_length, scene.rays) == ("kitchen", (0.0, 0.3, 0.92), 100, True)
    assert [o.kind for o in scene.obstacles] == ["box", "box", "cylinder"] and scene.obstacles[2].size == (0.04, 0.9)
    assert scene.start_areas["near"] == ((-1.3, -0.3, -0.2), (-1.0, 0.3, 0.2)) and scene_name(KITCHEN) == "kitchen"
    env = mmdirector.make_env(KITCHEN, mode="eval")
    try:
        obs, info = env.reset(seed=3)
        low, high = scene.start_areas["far"]
        assert all(lo <= v <= hi for lo, v, hi in zip(low, info["base_pose"], high))
        assert obs["rays"].shape == (32,) and env.max_steps == 100
        obs, _, _, _, info = env.step(actions.NAMES.index("forward"))
        oracle = env.unwrapped
        assert oracle.reachable(np.array([-0.6, 0.3, 0.0])) and not oracle.reachable(np.array([-3.0, 0.0, 0.0]))
    finally:
        env.close()


@pytest.mark.parametrize("change, message", [
    ({"colour": 1}, "unknown key 'colour'"),
    ({"goal": None}, "missing key 'goal'"),
    ({"goal": [0, 0]}, "'goal' must have 3 numbers"),
    ({"name": "empty"}, "not a built-in scene"),
    ({"start_areas": {"near": [[0, 0, 0], [1, 1, 1]]}}, "include 'far'"),
    ({"start_areas": {"far": [[0, 0, 0], [-1, 1, 1]]}}, "start_areas.far: low"),
    ({"obstacles": [{"kind": "cone", "size": [1, 1], "position": [0, 0, 0], "rgba": [1, 1, 1, 1]}]},
     r"obstacles\[0\].kind must be box or cylinder"),
    ({"obstacles": [{"kind": "box", "size": [1, 1], "position": [0, 0, 0], "rgba": [1, 1, 1, 1]}]},
     r"obstacles\[0\].size' must have 3 numbers"),
    ({"train_length": 0}, "'train_length' must be a positive whole number"),
    ({"obstacles": 5}, "'obstacles' must be a list"),
    ({"obstacles": [{"kind": ["box"], "size": [1, 1, 1], "position": [0, 0, 0], "rgba": [1, 1, 1, 1]}]},
     r"obstacles\[0\].kind must be box or cylinder"),
])
def test_scene_file_errors_name_the_file_and_key(tmp_path, change, message):
    import json
    from mmdirector.sim.scenes import get_scene
    with open(KITCHEN) as f:
        spec = json.load(f)
    spec.update(change)
    spec = {k: v for k, v in spec.items() if v is not None}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(spec))
    with pytest.raises(ValueError, match=message) as e:
        get_scene(str(path))
    assert str(path) in str(e.value)
    with pytest.raises(ValueError, match="no such scene file"):
        get_scene(str(tmp_path / "missing.json"))
    (tmp_path / "latin1.json").write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(ValueError, match="latin1.json: not valid JSON"):
        get_scene(str(tmp_path / "latin1.json"))


def test_render_a_scene_file(tmp_path):
    """`mmdirector render env=FILE` names its pictures by the scene's name."""
    from mmdirector.cli import main
    assert main(["render", f"env={KITCHEN}", f"out={tmp_path}", "reachability=false", "steps=2", "resolution=16"]) == 0
    assert {"kitchen_overview.png", "kitchen_camera_rgb.png", "kitchen_episode.gif", "environments.png"} <= set(os.listdir(tmp_path))
    assert main(["render", f"env={tmp_path / 'missing.json'}", f"out={tmp_path}"]) == 2


def test_commands_report_a_bad_scene_file_by_option(tmp_path):
    """demos, pretrain and train name the option and the file; a file's message has no "or all";
    a scene file that cannot be read still names its folders (by its file name)."""
    import json
    from mmdirector.config import ConfigError
    from mmdirector.demos.collect import DemoOptions
    from mmdirector.sim.scenes import scene_name
    from mmdirector.train.options import TrainOptions
    from mmdirector.worldmodel.pretrain import PretrainOptions
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "bad", "goal": [0, 0], "start_areas": {"far": [[0, 0, 0], [1, 1, 1]]}}))
    with pytest.raises(ConfigError, match=f"^option 'env': {bad}: 'goal' must have 3 numbers, got 2$"):
        DemoOptions(env=str(bad)).validate()
    for opts in (PretrainOptions(env=str(bad)), TrainOptions(env=str(bad))):
        with pytest.raises(ConfigError, match=f"option 'env': {bad}: 'goal'"):
            opts.validate()
    assert scene_name(str(tmp_path / "gone" / "kitchen.json")) == "kitchen"


def test_wrap_angle_maps_into_minus_pi_to_pi():
    """robot.wrap_angle: the half-open range [-pi, pi), multiples of 2 pi removed, arrays too."""
    assert robot.wrap_angle(np.pi) == pytest.approx(-np.pi)
    assert robot.wrap_angle(-np.pi) == pytest.approx(-np.pi)
    assert robot.wrap_angle(0.3 + 6 * np.pi) == pytest.approx(0.3)
    out = robot.wrap_angle(np.array([3.5, -3.5, 0.0]))
    np.testing.assert_allclose(out, [3.5 - 2 * np.pi, 2 * np.pi - 3.5, 0.0])
    assert np.all((out >= -np.pi) & (out < np.pi))


def test_aim_error_is_the_wrapped_yaw_offset_from_aim_yaw():
    """aim_error: 0 at the yaw aim_yaw gives, the offset (turned left > 0) otherwise, wrapped to
    [-pi, pi); one pose or a batch."""
    goal = np.array([0.3, -0.2, 0.8])
    pos = np.array([1.0, 0.5])
    aim = aim_yaw(pos, goal)
    assert aim_error([*pos, aim], goal) == pytest.approx(0.0, abs=1e-12)
    assert aim_error([*pos, aim + 0.2], goal) == pytest.approx(0.2)
    assert aim_error([*pos, aim - 0.3 + 4 * np.pi], goal) == pytest.approx(-0.3)
    batch = np.array([[*pos, aim + 0.1], [-1.0, 2.0, aim_yaw(np.array([-1.0, 2.0]), goal) - 3.0]])
    np.testing.assert_allclose(aim_error(batch, goal), [0.1, -3.0])


def _sample_near_goal(env, rng, n, lo=0.25, hi=0.9):
    poses = []
    while len(poses) < n:
        d, ang = rng.uniform(lo, hi), rng.uniform(-np.pi, np.pi)
        pos = env.goal[:2] + d * np.array([np.cos(ang), np.sin(ang)])
        poses.append(np.array([*pos, aim_yaw(pos, env.goal) + rng.uniform(-0.15, 0.15)]))
    return poses


@pytest.mark.parametrize("name", ENVS)
def test_arm_reaches_in_at_most_12_steps_from_reachable_poses(envs, name):
    """Bound (b): from a base pose the oracle calls reachable (with a 2 cm margin for boundary
    cases), the arm reaches the goal from its stowed pose in <= 12 actions, in the environment."""
    env = envs[name]
    rng = np.random.default_rng(3)
    checked = 0
    for pose in _sample_near_goal(env, rng, 60):
        if env.world.collides(pose, robot.STOWED):
            continue
        q, err = env.oracle.ik(pose)
        if not (len(err) and err[0] <= SUCCESS_RADIUS - 0.02):
            continue
        plan = env.oracle.plan_arm(pose, max_steps=actions.MAX_ARM_STEPS)
        if plan is None:
            # only acceptable where the stick blocks every path (obstacle_arm)
            assert name == "obstacle_arm", f"{name}: reachable pose {pose} has no arm plan"
            continue
        assert len(plan) <= actions.MAX_ARM_STEPS
        env.reset(options={"base_pose": pose})
        for a in plan:
            assert actions.GROUP[a] == actions.ARM
            _, r, _, _, info = env.step(a)
            assert not info["collision"]
        assert info["success"] and r == 1.0
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("name", ["empty", "obstacle_base"])
def test_arm_plan_from_a_configuration_off_the_path(envs, name):
    """plan_arm(start=...): from an arm moved off the stowed pose (a few steps of a wrong joint
    combination), the oracle's path from that lattice configuration reaches the goal in the
    environment; from a configuration already at the goal the path is empty; an offset off the
    lattice is refused."""
    env = envs[name]
    rng = np.random.default_rng(5)
    detour = actions.index_of("arm_L+F0W+")
    checked = 0
    for pose in _sample_near_goal(env, rng, 40, 0.45, 0.7):
        if env.oracle.plan_arm(pose) is None:
            continue
        env.reset(options={"base_pose": pose})
        for _ in range(2):
            env.step(detour)
        start = actions.lattice_offset(env.q)
        assert np.any(start != 0)
        plan = env.oracle.plan_arm(pose, start=start)
        if plan is None:
            continue
        for a in plan:
            _, _, _, _, info = env.step(a)
            assert not info["collision"]
        assert info["success"]
        assert env.oracle.plan_arm(pose, start=actions.lattice_offset(env.q)) == []
        checked += 1
        if checked == 5:
            break
    assert checked == 5
    with pytest.raises(ValueError, match="not a lattice configuration"):
        env.oracle.plan_arm(pose, start=[99, 0, 0])


def test_success_criterion_is_01m(envs):
    env = envs["empty"]
    qs, err = solve_ik(np.array([[0.55, env.goal[2]]]))
    q = qs[0, np.argmin(err[0])]
    tip = robot.fingertip_position(q)
    assert abs(tip[2] - env.goal[2]) < 1e-4
    for offset, expected in ((SUCCESS_RADIUS - 0.005, 1.0), (SUCCESS_RADIUS + 0.005, 0.0)):
        # place the base (yaw 0) so that the fingertip lies `offset` in front of the goal
        target = env.goal - np.array([offset, 0.0, 0.0])
        env.reset(options={"base_pose": [target[0] - tip[0], target[1] - tip[1], 0.0]})
        env.q = q.copy()
        _, r, _, _, info = env.step(actions.BASE_HOLD)
        assert abs(info["ee_goal_distance"] - offset) < 1e-6
        assert r == expected and info["success"] == bool(expected)


def test_collision_with_block_stops_the_base(envs):
    env = envs["obstacle_base"]
    block = env.scene.obstacles[0]
    face = block.position[0] - block.size[0]
    env.reset(options={"base_pose": [face - 0.6, 0.0, 0.0]})
    hits = 0
    for _ in range(15):
        _, _, _, _, info = env.step(actions.index_of("forward"))
        hits += info["collision"]
        assert info["base_pose"][0] + robot.BASE_RADIUS <= face + 1e-6  # never passes through
    assert hits >= 5
    # rays see the block ahead: the middle beam is short
    obs, *_ = env.step(actions.BASE_HOLD)
    mid = len(obs["rays"]) // 2
    assert obs["rays"][mid] < 0.1 and obs["rays"].max() > 0.5


def test_collision_eval_mode_terminates_and_empty_never_collides():
    env = mmdirector.make_env("obstacle_base", mode="eval")
    block = env.scene.obstacles[0]
    env.reset(options={"base_pose": [block.position[0] - block.size[0] - 0.3, 0.0, 0.0]})
    for _ in range(10):
        _, _, term, _, info = env.step(actions.index_of("forward"))
        if info["collision"]:
            break
    assert info["collision"] and term
    env.close()
    empty = mmdirector.make_env("empty")
    empty.reset(seed=0)
    rng = np.random.default_rng(0)
    assert not any(empty.step(a)[4]["collision"] for a in rng.integers(0, actions.NUM_ACTIONS, 100))
    empty.close()


def test_train_mode_has_fixed_length():
    env = mmdirector.make_env("empty", max_steps=7)
    env.reset(seed=0)
    flags = [env.step(actions.BASE_HOLD)[2:4] for _ in range(7)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    env.close()


@pytest.mark.parametrize("name", ["empty", "room"])
def test_same_seed_same_episode(name):
    a, b = mmdirector.make_env(name), mmdirector.make_env(name)
    oa, _ = a.reset(seed=42)
    ob, _ = b.reset(seed=42)
    rng = np.random.default_rng(0)
    for act in rng.integers(0, actions.NUM_ACTIONS, 20):
        for k in oa:
            assert np.array_equal(oa[k], ob[k])
        oa = a.step(act)[0]
        ob = b.step(act)[0]
    oc, _ = a.reset(seed=43)
    assert not np.array_equal(oc["image"], b.reset(seed=42)[0]["image"])
    a.close()
    b.close()


@pytest.mark.parametrize("name", ENVS)
def test_observation_shapes_and_dtypes(envs, name):
    env = envs[name]
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert obs["image"].shape == (64, 64, 3) and obs["image"].dtype == np.uint8
    assert obs["depth"].shape == (64, 64, 1) and obs["depth"].dtype == np.uint8
    assert obs["proprio"].shape == (3 + actions.NUM_ACTIONS,) and obs["proprio"].dtype == np.float32
    assert ("rays" in obs) == (name != "empty")
    for key in ("base_pose", "ee_position", "goal_position", "goal_distance_2d", "success", "collision", "embodiment"):
        assert key in info
    obs, *_ = env.step(actions.index_of("arm_L+F-W+"))
    assert obs["proprio"][3 + actions.index_of("arm_L+F-W+")] == 1.0
    # the proprio never carries the base pose or the goal: it is the same at two base poses
    env.reset(options={"base_pose": [-3.0, 0.3, 0.1]})
    p1 = env.step(actions.BASE_HOLD)[0]["proprio"]
    env.reset(options={"base_pose": [-2.9, -0.3, -0.2]})
    assert np.array_equal(p1, env.step(actions.BASE_HOLD)[0]["proprio"])


def test_resolution_and_third_person_camera():
    env = mmdirector.make_env("empty", resolution=32, camera="third_person")
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (32, 32, 3)
    obs2, *_ = env.step(actions.index_of("forward"))
    assert obs2["image"].shape == (32, 32, 3)
    env.close()


@pytest.mark.parametrize("name", ENVS)
def test_gymnasium_env_checker(name):
    env = gym.make(mmdirector.sim.scenes.get_scene(name).env_id)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_async_vector_env():
    vec = gym.vector.AsyncVectorEnv([lambda: gym.make("mmdirector/Empty-v0"), lambda: gym.make("mmdirector/Empty-v0")])
    obs, _ = vec.reset(seed=[0, 1])
    assert obs["image"].shape == (2, 64, 64, 3)
    obs, r, term, trunc, _ = vec.step(np.array([1, 3]))
    assert obs["proprio"].shape == (2, 3 + actions.NUM_ACTIONS) and r.shape == (2,)
    vec.close()


def _brute_force(env, pose, n=(14, 40, 40)):
    """Best fingertip error over a dense joint grid, ignoring and respecting collisions."""
    grid = np.stack(np.meshgrid(*[np.linspace(lo, hi, k) for lo, hi, k in zip(robot.JOINT_LOW, robot.JOINT_HIGH, n)],
                                indexing="ij"), -1).reshape(-1, 3)
    g = robot.world_to_base(pose, env.goal)
    err = np.linalg.norm(robot.fingertip_position(grid) - g, axis=-1)
    best_any = err.min()
    free_ok = False
    for i in np.argsort(err):
        if err[i] > SUCCESS_RADIUS:
            break
        if not env.world.collides(pose, grid[i]):
            free_ok = True
            break
    return best_any, free_ok


@pytest.mark.parametrize("name", ["empty", "obstacle_arm"])
def test_oracle_agrees_with_brute_force(envs, name):
    env = envs[name]
    rng = np.random.default_rng(7)
    agree = boundary = 0
    for pose in _sample_near_goal(env, rng, 40, 0.2, 1.0):
        best_any, free_ok = _brute_force(env, pose)
        if abs(best_any - SUCCESS_RADIUS) < 0.01:  # boundary case: grid spacing decides it
            boundary += 1
            continue
        oracle = env.reachable(pose)
        assert oracle == free_ok, f"{name}: pose {pose}: oracle {oracle}, brute force {free_ok} (best {best_any:.3f})"
        agree += 1
    assert agree >= 25 and boundary <= 15


@pytest.mark.parametrize("name", ["empty", "obstacle_arm"])
def test_batched_oracle_gives_the_single_pose_answers(envs, name):
    env = envs[name]
    poses = np.array(_sample_near_goal(env, np.random.default_rng(3), 150, 0.2, 1.2))
    # the single-pose answer from ik(): every collision-free solution, best first
    single = np.array([len(err) > 0 and err[0] <= env.oracle.tolerance for _, err in map(env.oracle.ik, poses)])
    assert 10 <= single.sum() <= len(poses) - 10  # both answers occur
    assert (env.reachable_many(poses) == single).all()
    assert [env.reachable(p) for p in poses] == single.tolist()
    assert (env.oracle.reachable_many(poses, chunk=7) == single).all()  # chunking changes nothing
    assert env.reachable_many(np.zeros((0, 3))).shape == (0,)


def test_ik_solves_exactly_inside_the_workspace():
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.JOINT_LOW, robot.JOINT_HIGH, (30, 3))
    tips = robot.fingertip_position(q)
    _, err = solve_ik(tips[:, [0, 2]])
    best = err.min(-1)
    # exact up to numerics; a target on the joint-limit boundary may stop a few mm short
    assert np.mean(best < 1e-4) >= 0.95 and np.all(best < 5e-3)


def test_reachability_map_is_a_disk_in_empty(envs):
    env = envs["empty"]
    m = env.reachability_map(resolution=0.1, path=False)
    X, Y = np.meshgrid(m["xs"], m["ys"])
    d = np.hypot(X - env.goal[0], Y - env.goal[1])
    assert m["reachable"][(d > 0.15) & (d < 0.6)].all() and not m["reachable"][d > 0.9].any()


def test_reset_options_and_base_poses_are_checked(envs):
    env = envs["empty"]
    with pytest.raises(ValueError, match=r"reset: unknown option\(s\) 'bogus'; valid: base_pose"):
        env.reset(options={"bogus": 1})
    for pose, message in (([float("nan"), 0.0, 0.0], r"\[nan, 0.0, 0.0\] is not finite"),
                          ([50.0, 50.0, 0.0], r"\[50.0, 50.0, 0.0\] lies outside empty's floor area"),
                          ([-2.0, 0.0], r"must be three numbers \(x, y, yaw\), got \[-2.0, 0.0\]"),
                          ("here", r"must be three numbers")):
        with pytest.raises(ValueError, match=message):
            env.reset(options={"base_pose": pose})
    _, info = env.reset(options={"base_pose": [-2.0, 0.1, 0.2]})
    assert np.allclose(info["base_pose"], [-2.0, 0.1, 0.2])


@pytest.mark.parametrize("resolution", [0, 4, -1, 7.5])
def test_a_resolution_below_8_is_refused(resolution):
    with pytest.raises(ValueError, match=f"resolution must be a whole number of pixels >= 8, got {resolution}"):
        mmdirector.make_env("empty", resolution=resolution)


def test_stepping_after_truncation_warns_once():
    import warnings
    env = mmdirector.make_env("empty", mode="train", resolution=16, max_steps=2)
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.step(0)[3] is False and env.step(0)[3] is True and not caught
        env.step(0)
        env.step(0)
        assert len(caught) == 1 and "already returned terminated = True or truncated = True" in str(caught[0].message)
        env.reset(seed=0)
        env.step(0)
        assert len(caught) == 1
    env.close()


@pytest.mark.parametrize("change, message", [
    ({"goal": [float("nan"), 0.3, 0.92]}, r"'goal' must be finite numbers, got \[nan, 0.3, 0.92\]"),
    ({"goal": [50, 50, 0.92]}, r"'goal' \[50.0, 50.0, 0.92\] lies outside the floor area 'bounds'"),
    ({"goal": [0.0, 0.3, 2.5]}, r"'goal' \[0.0, 0.3, 2.5\]: its height must be above the floor and within the hand's"),
    ({"goal": [0.4, 0.3, 0.3]}, r"'goal' \[0.4, 0.3, 0.3\] lies inside obstacles\[0\] \(box at \[0.4, 0.3, 0.36\]\)"),
    ({"goal": [0.4, 0.3, 0.75]}, r"'goal' \[0.4, 0.3, 0.75\] is 0.030 m from obstacles\[0\] .* less than the hand's radius"),
    ({"goal": [-0.9, -0.7, 0.5]}, r"lies inside obstacles\[2\] \(cylinder"),
    ({"bounds": [[1, -1], [-1, 1]]}, r"'bounds' .* with low < high"),
    ({"start_areas": {"far": [[-10, -0.5, 0], [-9, 0.5, 0]]}}, r"start_areas.far .* lies outside the floor area"),
    ({"obstacles": [{"kind": "box", "size": [1, 1, 1], "position": [500, 0, 1], "rgba": [1, 1, 1, 1]}]},
     r"obstacles\[0\].position \[500.0, 0.0, 1.0\] lies off the floor"),
    ({"obstacles": [{"kind": "box", "size": [0.6, 0.9, 0.3], "position": [-3.1, 0, 0.3], "rgba": [1, 1, 1, 1]}]},
     r"start_areas.far .*: the robot collides with an obstacle at every pose"),
    ({"goal": [0.0, 0.3, 0.45], "obstacles": [  # walls 0.2 m around the goal: free, but no arm gets in
        {"kind": "box", "size": sz, "position": [x, y, 0.8], "rgba": [1, 1, 1, 1]}
        for sz, x, y in (([0.2, 0.01, 0.8], 0, 0.5), ([0.2, 0.01, 0.8], 0, 0.1), ([0.01, 0.2, 0.8], 0.2, 0.3),
                         ([0.01, 0.2, 0.8], -0.2, 0.3))]},
     r"'goal' \[0.0, 0.3, 0.45\]: no collision-free base pose within 0.30-0.95 m of it, facing it, reaches it"),
])
def test_scene_files_with_impossible_geometry_are_refused(tmp_path, change, message):
    """One clear error naming the file and the key, when the file is loaded: render, demos and
    train share it (a NaN or far-away goal rendered, an enclosed goal crashed only demos)."""
    import json
    from mmdirector.cli import main
    from mmdirector.sim.scenes import SCENES, check_geometry, get_scene
    spec = json.loads(open(KITCHEN).read()) | change
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(spec))
    with pytest.raises(ValueError, match=message) as e:
        get_scene(str(path))
    assert str(e.value).startswith(f"{path}: ")
    assert main(["render", f"env={path}", f"out={tmp_path / 'out'}", "reachability=false"]) == 2
    assert not (tmp_path / "out").exists() or not os.listdir(tmp_path / "out")
    for scene in SCENES.values():  # the built-in scenes pass
        check_geometry(scene)


def test_demos_without_an_admissible_stop_position_is_a_one_line_error(tmp_path, capsys):
    from mmdirector.cli import main
    assert main(["demos", f"env={KITCHEN}", "episodes=1", "probes=0", "workers=1", "resolution=16",
                 "stop_band=2.5,2.6", f"out={tmp_path / 'd'}"]) == 2
    err = capsys.readouterr().err
    assert (f"mmdirector demos: env {os.path.abspath(KITCHEN)}: kitchen: no admissible stop position around the goal "
            f"at 2.5-2.6 m") in err
    assert "Traceback" not in err
