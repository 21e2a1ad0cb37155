"""Expert demonstrations, probes and their dataset files (mmdirector/demos, data/episodes.py).

One small collection (2 demos and 3 probes per environment, 32 px images) is made once for the
module; every test reads it. The determinism test makes a second one with two worker processes.
"""
import json
import os
import shutil

import numpy as np
import pytest

import mmdirector
from mmdirector.config import ConfigError
from mmdirector.data.episodes import (SUBGOAL_K, EpisodeError, list_episodes, load_dataset, load_episode,
                                      save_episode, validate)
from mmdirector.demos import expert, planner
from mmdirector.demos.collect import DemoOptions, collect
from mmdirector.demos.probes import probe_kinds
from mmdirector.sim import actions, robot
from mmdirector.sim.env import SUCCESS_RADIUS
from mmdirector.sim.scenes import SCENES, get_scene

ENVS = list(SCENES)
DEMOS, PROBES = 2, 3


def _options(out, **kw):
    base = dict(env="all", episodes=DEMOS, probes=PROBES, out=str(out), seed=0, workers=1, resolution=32)
    return DemoOptions(**{**base, **kw})


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos")
    meta = collect(_options(out), progress=False)
    return out, meta


def _demos(dataset, env):
    return load_dataset(os.path.join(dataset[0], env), demo=True)


@pytest.mark.parametrize("env", ENVS)
def test_demos_succeed_without_collision_in_two_strict_stages(dataset, env):
    goal = np.asarray(get_scene(env).goal)
    episodes = _demos(dataset, env)
    assert len(episodes) == DEMOS
    for ep in episodes:
        L = len(ep["reward"])
        end = int(ep["stage_ends"][0])
        group = actions.GROUP[ep["action"][1:].argmax(-1)]  # (L - 1,) embodiment of a_{t-1}, t >= 1
        assert ep["collision"].sum() == 0
        # Ends at the first success: reward only at the last step, fingertip within 0.1 m there.
        assert ep["reward"][-1] == 1 and ep["reward"][:-1].sum() == 0
        dist = np.linalg.norm(ep["priv_ee_position"] - goal, axis=1)
        assert dist[-1] < SUCCESS_RADIUS and (dist[:-1] >= SUCCESS_RADIUS).all()
        # Base actions exactly up to the base stage goal, arm actions after it.
        assert (group[:end] == actions.BASE).all() and (group[end:] == actions.ARM).all()
        assert 1 <= L - 1 - end <= actions.MAX_ARM_STEPS
        # The arm stays stowed while the base drives; the base stays put while the arm moves.
        assert np.allclose(ep["proprio"][: end + 1, :3], ep["proprio"][0, :3])
        assert np.allclose(ep["priv_base_pose"][end:], ep["priv_base_pose"][end])
        # The base stage ends inside the arm's band, the arm's plane aimed near the goal.
        r = np.linalg.norm(ep["priv_base_pose"][end, :2] - goal[:2])
        assert 0.35 < r < 0.8
        clearance = planner.ClearanceGrid(get_scene(env)).clearance_at(ep["priv_base_pose"][:, :2])
        assert clearance.min() > 0.0


@pytest.mark.parametrize("env", ENVS)
def test_labels_match_actions(dataset, env):
    for ep in _demos(dataset, env):
        L = len(ep["reward"])
        end, last = (int(e) for e in ep["stage_ends"])
        assert last == L - 1
        assert not ep["action"][0].any() and not ep["mask"][0].any()
        assert (ep["action"][1:].sum(-1) == 1).all()
        index = ep["action"][1:].argmax(-1)
        assert (ep["mask"][1:].argmax(-1) == actions.GROUP[index]).all() and (ep["mask"][1:].sum(-1) == 1).all()
        assert (ep["proprio"][:, 3:] == ep["action"]).all()
        t = np.arange(L)
        stage = (t > end).astype(np.int8)
        assert (ep["stage"] == stage).all()
        assert (ep["stage_goal_index"] == np.where(t <= end, end, last)).all()
        assert (ep["subgoal_index"] == np.minimum(t + SUBGOAL_K, ep["stage_goal_index"])).all()
        assert ep["is_first"].tolist() == [True] + [False] * (L - 1)
        assert ep["is_last"].tolist() == [False] * (L - 1) + [True]
        assert not ep["is_terminal"].any()
        assert ep["image"].shape[1:] == (32, 32, 3) and ep["depth"].shape[1:] == (32, 32, 1)
        assert ep["rays"].shape == (L, 32 if get_scene(env).rays else 0)


def test_metadata_records_the_collection(dataset):
    out, results = dataset
    for env in ENVS:
        with open(os.path.join(out, env, "metadata.json")) as f:
            meta = json.load(f)
        assert meta == results[env]["demos"]
        episodes = _demos(dataset, env)
        base = [int(ep["stage_ends"][0]) for ep in episodes]
        arm = [len(ep["reward"]) - 1 - b for ep, b in zip(episodes, base)]
        assert meta["environment"] == env and meta["episodes"] == DEMOS and meta["successes"] == DEMOS
        assert meta["robot_version"] == robot.ROBOT_VERSION
        assert meta["action_table_version"] == actions.ACTION_TABLE_VERSION
        assert meta["resolution"] == 32 and meta["seed"] == 0 and meta["probes_dir"] == "probes"
        assert meta["stage_lengths"]["base"] == {"min": min(base), "mean": round(float(np.mean(base)), 2),
                                                 "max": max(base)}
        assert meta["stage_lengths"]["arm"]["max"] == max(arm)
        in_view = sum(ep["priv_goal_in_view"].sum() for ep in episodes)
        assert meta["goal_in_view_fraction"] == round(in_view / sum(len(ep["reward"]) for ep in episodes), 4)
        assert meta["attempts"] == DEMOS + meta["rejected_attempts"]
        # the expert's hand-over band is recorded; each demo's arm stage starts inside it
        assert meta["stop_band_m"] == [0.45, 0.7]
        for ep in episodes:
            x, y = ep["priv_base_pose"][int(ep["stage_ends"][0]), :2] - get_scene(env).goal[:2]
            slack = expert.ARRIVE_TOLERANCE + 2 * actions.BASE_STEP  # arrival, then up to two settle moves
            assert 0.45 - slack <= np.hypot(x, y) <= 0.7 + slack
        assert sum(meta["rejections"].values()) == meta["rejected_attempts"]
        assert [f["file"] for f in meta["files"]] == [os.path.basename(p) for p in list_episodes(os.path.join(out, env))]


def test_another_stop_band_moves_the_hand_over(tmp_path):
    """`stop_band` sets where the expert hands over; metadata.json records it."""
    out = tmp_path / "band"
    meta = collect(_options(out, env="empty", episodes=3, probes=0, stop_band="0.75,0.775"), progress=False)
    assert meta["empty"]["demos"]["stop_band_m"] == [0.75, 0.775]
    # (the default band's demos of these seeds hand over at 0.47-0.60 m)
    slack = expert.ARRIVE_TOLERANCE + actions.BASE_STEP
    for ep in load_dataset(str(out), demo=True):
        x, y = ep["priv_base_pose"][int(ep["stage_ends"][0]), :2] - get_scene("empty").goal[:2]
        assert 0.75 - slack <= np.hypot(x, y) <= 0.775 + slack
        assert ep["reward"][-1] > 0
    from mmdirector.demos.collect import check_stop_band
    assert "0.75-0.775 m" in check_stop_band(str(out))
    with pytest.raises(ConfigError, match=r"empty: no admissible stop position.*1.5-1.6 m.*stop_band"):
        collect(_options(tmp_path / "far", env="empty", episodes=1, probes=0, stop_band="1.5,1.6"), progress=False)


def test_arm_noise_perturbs_and_replans_the_arm_stage(tmp_path):
    """arm_noise: random collision-free arm actions off the plan (marked expert=false, at most
    ARM_NOISE_MAX per demo, counted in metadata.json), after which the expert replans and still ends
    at the first success; the base stage and the labels are those of a plain demo."""
    out = tmp_path / "noisy"
    meta = collect(_options(out, env="obstacle_base", episodes=6, probes=0, arm_noise=0.5), progress=False)
    goal = np.asarray(get_scene("obstacle_base").goal)
    eps = load_dataset(str(out), demo=True)
    perturbed = [int((~ep["expert"]).sum()) for ep in eps]
    assert meta["obstacle_base"]["demos"]["perturbed_steps"] == sum(perturbed) > 0
    for ep in eps:
        end = int(ep["stage_ends"][0])
        off = np.flatnonzero(~ep["expert"])
        assert len(off) <= expert.ARM_NOISE_MAX and (off > end).all()  # arm steps only
        assert (actions.GROUP[ep["action"][off].argmax(-1)] == actions.ARM).all()
        assert ep["collision"].sum() == 0 and ep["reward"][-1] == 1 and ep["reward"][:-1].sum() == 0
        assert np.linalg.norm(ep["priv_ee_position"][-1] - goal) < SUCCESS_RADIUS
    plain = collect(_options(tmp_path / "plain", env="obstacle_base", episodes=1, probes=0), progress=False)
    assert plain["obstacle_base"]["demos"]["perturbed_steps"] == 0
    assert "expert" not in load_dataset(str(tmp_path / "plain"), demo=True)[0]
    bad = dict(eps[0], expert=np.ones(3, bool))
    with pytest.raises(EpisodeError, match="'expert' has shape"):
        validate(bad, "x.npz", demo=True)


def test_demos_of_another_expert_band_are_named(tmp_path, dataset):
    from mmdirector.demos.collect import check_stop_band
    out, _ = dataset
    assert check_stop_band(os.path.join(out, "empty")) is None
    (tmp_path / "metadata.json").write_text(json.dumps({"environment": "empty"}))  # from before the band was recorded
    assert check_stop_band(str(tmp_path)) is None  # that expert's band: 0.45-0.70 m
    (tmp_path / "metadata.json").write_text(json.dumps({"environment": "empty", "stop_band_m": [0.45, 0.775]}))
    note = check_stop_band(str(tmp_path))
    assert str(tmp_path) in note and "0.45-0.775 m" in note and "0.45-0.7 m" in note


@pytest.mark.parametrize("env", ENVS)
def test_probes_are_negatives_in_the_same_format(dataset, env):
    folder = os.path.join(dataset[0], env, "probes")
    probes = load_dataset(folder, demo=True)
    with open(os.path.join(folder, "metadata.json")) as f:
        meta = json.load(f)
    kinds = [f["kind"] for f in meta["files"]]
    assert len(probes) == PROBES and set(kinds) == set(probe_kinds(get_scene(env)))
    goal = np.asarray(get_scene(env).goal)
    oracle = mmdirector.make_env(env).unwrapped.oracle
    for ep, kind in zip(probes, kinds):
        end = int(ep["stage_ends"][0])
        assert ep["reward"].sum() == 0
        assert (np.linalg.norm(ep["priv_ee_position"] - goal, axis=1) >= SUCCESS_RADIUS).all()
        contacts = np.flatnonzero(ep["collision"]).tolist()
        if kind == "near_miss":
            assert contacts == []
            assert not oracle.reachable(ep["priv_base_pose"][-1].astype(float))
        elif kind == "arm_contact":
            assert contacts == [len(ep["reward"]) - 1]
        else:  # base_contact: the last base step touches, then one arm_hold
            assert contacts == [end] and ep["action"][-1].argmax() == actions.ARM_HOLD


def test_round_trip_and_loader_errors_name_the_file(dataset, tmp_path):
    src = list_episodes(os.path.join(dataset[0], "room"))[0]
    ep = load_episode(src, demo=True)
    path = str(tmp_path / "episode_000000.npz")
    save_episode(path, ep)
    back = load_episode(path, demo=True)
    assert set(back) == set(ep) and all(np.array_equal(back[k], ep[k]) and back[k].dtype == ep[k].dtype for k in ep)

    truncated = str(tmp_path / "episode_truncated.npz")
    with open(path, "rb") as f:
        data = f.read()
    with open(truncated, "wb") as f:
        f.write(data[: len(data) // 2])
    with pytest.raises(EpisodeError, match="episode_truncated.npz.*(unreadable|truncated)"):
        load_episode(truncated)

    def broken(name, **change):
        bad = {k: v for k, v in ep.items() if k not in change or change[k] is not None}
        bad.update({k: v for k, v in change.items() if v is not None})
        p = str(tmp_path / name)
        with open(p, "wb") as f:
            np.savez_compressed(f, **bad)  # bypasses save_episode's validation on purpose
        return p

    with pytest.raises(EpisodeError, match=r"episode_missing.npz: missing key\(s\) depth"):
        load_episode(broken("episode_missing.npz", depth=None))
    with pytest.raises(EpisodeError, match=r"episode_shape.npz: key 'proprio' has shape"):
        load_episode(broken("episode_shape.npz", proprio=ep["proprio"][:, :10]))
    with pytest.raises(EpisodeError, match=r"episode_labels.npz: missing key\(s\) stage"):
        load_episode(broken("episode_labels.npz", stage=None), demo=True)


def _flip(ep, key, t, value):
    bad = {k: v.copy() for k, v in ep.items()}
    bad[key][t] = value
    return bad


def test_demo_label_consistency_checks(dataset):
    ep = _demos(dataset, "empty")[0]
    end = int(ep["stage_ends"][0])
    validate(ep, "x.npz", demo=True)
    with pytest.raises(EpisodeError, match="x.npz: mask .* at step 3 does not match"):
        validate(_flip(ep, "mask", 3, [0.0, 1.0]), "x.npz", demo=True)
    with pytest.raises(EpisodeError, match=r"x.npz: stage\[2\] = 1, expected 0"):
        validate(_flip(ep, "stage", 2, 1), "x.npz", demo=True)
    with pytest.raises(EpisodeError, match=r"x.npz: subgoal_index\[0\]"):
        validate(_flip(ep, "subgoal_index", 0, end + 1), "x.npz", demo=True)
    with pytest.raises(EpisodeError, match=r"x.npz: stage_goal_index\[1\]"):
        validate(_flip(ep, "stage_goal_index", 1, len(ep["reward"]) - 1), "x.npz", demo=True)
    # An arm action in the base stage (with mask and proprio made consistent with it).
    bad = _flip(ep, "action", 2, np.eye(actions.NUM_ACTIONS, dtype=np.float32)[actions.ARM_HOLD])
    bad["mask"][2] = [0.0, 1.0]
    bad["proprio"][2, 3:] = bad["action"][2]
    with pytest.raises(EpisodeError, match="x.npz: step 2 is in the base stage but its action 5 .* is a arm action"):
        validate(bad, "x.npz", demo=True)
    with pytest.raises(EpisodeError, match="x.npz: stage_ends"):
        validate(_flip(ep, "stage_ends", 0, 0), "x.npz", demo=True)


def test_same_seed_same_data_with_two_workers(dataset, tmp_path):
    collect(_options(tmp_path, env="empty", workers=2), progress=False)
    for sub in ("", "probes"):
        ours = list_episodes(os.path.join(dataset[0], "empty", sub))
        theirs = list_episodes(os.path.join(tmp_path, sub))
        assert [os.path.basename(p) for p in ours] == [os.path.basename(p) for p in theirs]
        for a, b in zip(ours, theirs):
            ea, eb = load_episode(a, demo=True), load_episode(b, demo=True)
            assert all(np.array_equal(ea[k], eb[k]) for k in ea)
    # A different seed gives different episodes.
    other = tmp_path / "other"
    collect(_options(other, env="empty", probes=0, seed=1), progress=False)
    a = load_episode(list_episodes(os.path.join(dataset[0], "empty"))[0])
    b = load_episode(list_episodes(str(other))[0])
    assert not np.array_equal(a["priv_base_pose"][0], b["priv_base_pose"][0])


def test_existing_dataset_needs_overwrite(dataset, tmp_path):
    folder = tmp_path / "d"
    shutil.copytree(os.path.join(dataset[0], "empty"), folder)
    with pytest.raises(ConfigError, match="already holds a dataset"):
        collect(_options(folder, env="empty"), progress=False)
    assert len(list_episodes(str(folder))) == DEMOS  # nothing was touched
    # A smaller run with overwrite leaves exactly its own episodes (the stale ones are removed).
    collect(_options(folder, env="empty", episodes=1, probes=1, overwrite=True), progress=False)
    assert [os.path.basename(p) for p in list_episodes(str(folder))] == ["episode_000000.npz"]
    assert len(list_episodes(str(folder / "probes"))) == 1
    with open(folder / "metadata.json") as f:
        assert json.load(f)["episodes"] == 1


def _stand_in_reachability_map(folder, scene):
    """A coarse stand-in for the (slow) reachability map of `scene`, stored where show-demos' cache
    looks for it: reachable within 0.7 m of the goal."""
    from mmdirector.sim.scenes import scene_tag
    (x0, x1), (y0, y1) = scene.bounds
    xs, ys = np.arange(x0, x1, 0.2), np.arange(y0, y1, 0.2)
    gx, gy = np.meshgrid(xs, ys)
    near = np.hypot(gx - scene.goal[0], gy - scene.goal[1]) < 0.7
    np.savez(os.path.join(folder, "reachability_map.npz"), tag=np.array(f"{scene_tag(scene)}/{robot.ROBOT_VERSION}"),
             xs=xs, ys=ys, free=np.ones_like(near), reachable=near, path_reachable=near, yaw=np.zeros(near.shape))


def test_demos_in_a_scene_file(tmp_path):
    """A scene file (docs/scenes.md) through `mmdirector demos`: two-stage demos that reach its
    goal, a folder named after the scene, and metadata that records the file, from which
    show-demos rebuilds the scene (its name alone is no built-in environment)."""
    from mmdirector.demos.show import ShowDemosOptions, show_demos_command
    scene = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "examples", "scenes", "kitchen.json"))
    opts = _options("", env=scene, episodes=1, probes=0)
    assert opts.folder(opts.envs()[0]) == os.path.join("data", "demos", "kitchen")
    meta = collect(_options(tmp_path / "kitchen", env=scene, episodes=1, probes=0), progress=False)[scene]["demos"]
    assert (meta["environment"], meta["scene_file"], meta["successes"]) == ("kitchen", scene, 1)
    (ep,) = load_dataset(str(tmp_path / "kitchen"), demo=True)
    assert np.linalg.norm(ep["priv_ee_position"][-1] - np.asarray(get_scene(scene).goal)) < SUCCESS_RADIUS
    _stand_in_reachability_map(tmp_path / "kitchen", get_scene(scene))
    show_demos_command(ShowDemosOptions(dir=str(tmp_path / "kitchen"), out=str(tmp_path / "figs"), gif_episodes=1, size=32))
    assert os.path.getsize(tmp_path / "figs" / "demos.gif") > 0 and os.path.getsize(tmp_path / "figs" / "base_paths.png") > 10_000


def test_options_are_validated():
    from mmdirector.config import override
    with pytest.raises(ConfigError, match="unknown environment 'kitchen'"):
        override(DemoOptions(), {"env": "kitchen"})
    with pytest.raises(ConfigError, match="start area"):
        override(DemoOptions(), {"start_area": "moon"})
    for bad in ("0.7", "far,0.8", "0.8,0.7", "0,0.7"):
        with pytest.raises(ConfigError, match=f"stop_band.*{bad}"):
            override(DemoOptions(), {"stop_band": bad})
    for bad in (-0.1, 1.0):
        with pytest.raises(ConfigError, match="arm_noise"):
            override(DemoOptions(), {"arm_noise": bad})
    assert DemoOptions(env="all").envs() == ENVS
    assert DemoOptions(env="all", out="x").folder("room") == os.path.join("x", "room")
    assert DemoOptions(env="room").folder("room") == os.path.join("data", "demos", "room")


def test_planner_paths_keep_clear_of_obstacles():
    grid = planner.ClearanceGrid(get_scene("obstacle_base"))
    # The block's footprint is x in [-1.8, -1.4], y in [-0.55, 0.55]: the base must go around it.
    assert grid.clearance_at([[-1.6, 0.0]])[0] < 0
    assert abs(grid.clearance_at([[-1.6, 1.0]])[0] - (0.45 - robot.BASE_RADIUS)) < 1e-9
    cost = grid.cost_field(np.random.default_rng(0), noise=0.6)
    cells = planner.astar(grid, np.array([-3.0, 0.0]), np.array([-0.6, 0.0]), cost)
    waypoints = planner.shortcut(grid, cells, cost)
    pts = np.concatenate([a + np.linspace(0, 1, 50)[:, None] * (b - a) for a, b in zip(waypoints[:-1], waypoints[1:])])
    assert grid.clearance_at(pts).min() >= planner.HARD_CLEARANCE - grid.resolution
    assert np.abs(pts[:, 1]).max() > 0.55 + robot.BASE_RADIUS  # it did go around


def test_show_demos_writes_gif_and_plot(dataset, tmp_path):
    from mmdirector.demos.show import ShowDemosOptions, show_demos_command
    folder = tmp_path / "empty"
    shutil.copytree(os.path.join(dataset[0], "empty"), folder)
    _stand_in_reachability_map(folder, get_scene("empty"))
    show_demos_command(ShowDemosOptions(dir=str(tmp_path), out=str(tmp_path / "figs"), gif_episodes=1, size=64))
    import imageio.v2 as imageio
    frames = imageio.mimread(tmp_path / "figs" / "empty" / "demos.gif")
    assert len(frames) == len(load_episode(list_episodes(str(folder))[0])["reward"])
    assert frames[0].shape[:2] == (64, 128)
    assert os.path.getsize(tmp_path / "figs" / "empty" / "base_paths.png") > 10_000


def test_far_miss_probes_on_request(tmp_path):
    """probe_kinds=far_miss: the base stops 1.1-2.2 m from the goal, out of the oracle's reach,
    the arm stretches towards the goal and the episode ends without success or contact; kinds a
    scene cannot have are refused by name."""
    from mmdirector.demos.probes import FAR_MISS
    out = str(tmp_path / "obstacle_base")
    meta = collect(DemoOptions(env="obstacle_base", episodes=1, probes=2, probe_kinds="far_miss", out=out,
                               workers=1), progress=False)["obstacle_base"]["probes"]
    assert meta["probe_kinds"] == {"far_miss": 2} and meta["options"]["probe_kinds"] == "far_miss"
    goal = np.asarray(get_scene("obstacle_base").goal)
    oracle = mmdirector.make_env("obstacle_base").unwrapped.oracle
    for ep in load_dataset(os.path.join(out, "probes"), demo=True):
        end = int(ep["stage_ends"][0])
        base = ep["priv_base_pose"][-1].astype(float)
        assert FAR_MISS[0] - 0.15 <= np.linalg.norm(base[:2] - goal[:2]) <= FAR_MISS[1] + 0.15
        assert not oracle.reachable(base) and ep["reward"].sum() == 0 and ep["collision"].sum() == 0
        assert len(ep["reward"]) - 1 - end > 0  # an arm stage
    with pytest.raises(ConfigError, match="probe_kinds.*arm_contact.*empty has none"):
        DemoOptions(env="empty", probe_kinds="near_miss,arm_contact").validate()
    with pytest.raises(ConfigError, match="probe_kinds.*'far'"):
        DemoOptions(env="empty", probe_kinds="far").validate()


def test_show_demos_names_episodes_it_does_not_show(dataset, tmp_path, capsys):
    """A folder of episodes without metadata.json: show-demos says so and what it shows instead
    (its probes/ once showed silently), or, with nothing to show, a one-line error saying why."""
    from mmdirector.cli import main
    from mmdirector.demos.show import dataset_folders
    folder = tmp_path / "empty"
    shutil.copytree(os.path.join(dataset[0], "empty"), folder)
    os.remove(folder / "metadata.json")
    assert dataset_folders(str(folder)) == [str(folder / "probes")]
    out = capsys.readouterr().out
    n = len(list_episodes(str(folder)))
    assert (f"show-demos: note: {folder} holds {n} episode files but no metadata.json" in out
            and f"they are not shown; shown instead: {folder / 'probes'}" in out)
    shutil.rmtree(folder / "probes")
    assert main(["show-demos", f"dir={folder}"]) == 2
    err = capsys.readouterr().err
    assert "no dataset (metadata.json) here or in its sub-folders; 1 folder(s) of episodes without one" in err
