"""`mmdirector analyze NAME` for the analyses that were scripts: far-arm, first-arm,
selection-sequences, compare, demo-stats and wm-quality, each on a small synthetic input with known
answers, and a one-line error (exit 2, naming the option and the file) for bad input."""
import dataclasses
import json
import os

import numpy as np
import pytest

from mmdirector.cli import ANALYSES, main
from mmdirector.experiments import analyses
from mmdirector.experiments.runs import episodes, load_runs
from mmdirector.sim.actions import NAMES
from test_report import episode, fake_run

NEW = ("far-arm", "first-arm", "selection-sequences", "compare", "approach", "demo-stats", "wm-quality")


def _json_lines(text: str) -> list:
    return [json.loads(line) for line in text.splitlines() if line.startswith("{")]


@pytest.mark.parametrize("name", NEW)
def test_help_lists_every_option(name, capsys):
    """`mmdirector analyze --help` lists the analysis; `analyze NAME --help` each option with its help."""
    assert main(["analyze", "--help"]) == 0
    assert f"  {name} " in capsys.readouterr().out
    assert main(["analyze", name, "--help"]) == 0
    out = capsys.readouterr().out
    module, opts, fn, _ = ANALYSES[name]
    import importlib
    cls = getattr(importlib.import_module(module), opts)
    for f in dataclasses.fields(cls):
        assert f"  {f.name}=" in out and f.metadata["help"] in out, f.name


# ------------------------------------------------------------------------------- far-arm
FAR = dict(selected=np.array([0, 1, 1, 1, 0, 1]), goal_distance_2d=np.array([0.9, 0.5, 0.81, 0.85, 2.0, 1.5]),
           reachable=np.array([1, 1, 1, 0, 0, 0]))


def test_far_arm_counts_the_far_selections(tmp_path, capsys):
    """Arm selections at >= 0.8 m, which of them the oracle accepts, the far stages' starts and
    (with episodes) the near shares within the successful and the failed episodes."""
    np.savez(tmp_path / "t.npz", **FAR)
    np.savez(tmp_path / "e.npz", **FAR, episode=np.array([0, 0, 0, 1, 1, 1]), success=np.array([True, False]),
             collision=np.array([False, False]), length=np.array([3, 3]), base_pose=np.zeros((6, 3)))
    assert main(["analyze", "far-arm", f"traces={tmp_path / 't.npz'},{tmp_path / 'e.npz'}"]) == 0
    t, e = _json_lines(capsys.readouterr().out)
    assert t == {"traces": os.path.relpath(tmp_path / "t.npz"), "arm_selections": 4, "far": 3, "far_oracle_reachable": 1,
                 "far_distance_m": {"min": 0.81, "median": 0.85, "max": 1.5}, "far_stage_starts": 1}
    assert e["near_share_successful"] == [0.5, 2] and e["near_share_failed"] == [0.0, 2]
    assert e["far_stage_starts"] == 2  # episode 1: at 0.85 m (its first step) and at 1.5 m; episode 0 starts near
    got = analyses.far_selections(dict(np.load(tmp_path / "e.npz")))
    assert got["near_share_successful"] == (0.5, 2) and got["far"] == 3


def test_far_arm_bad_input(tmp_path, capsys):
    assert main(["analyze", "far-arm"]) == 2
    assert "option 'traces' is required" in capsys.readouterr().err
    missing = tmp_path / "missing.npz"
    assert main(["analyze", "far-arm", f"traces={missing}"]) == 2
    err = capsys.readouterr().err
    assert "option 'traces'" in err and str(missing) in err and len(err.strip().splitlines()) == 1
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    assert main(["analyze", "far-arm", f"traces={tmp_path / 'other.npz'}"]) == 2
    assert "other.npz: not an evaluation traces file (no selected" in capsys.readouterr().err


# ----------------------------------------------------------------------------- first-arm
def test_first_arm_bins_the_first_selection(tmp_path, capsys):
    """Episodes binned by the distance of their first arm selection (not of later ones), with their
    successes; episodes without one counted apart."""
    np.savez(tmp_path / "t.npz", selected=np.array([0, 1, 1, 0, 1, 1, 0, 0, 1]),
             goal_distance_2d=np.array([1.0, 0.75, 0.4, 0.9, 0.55, 0.3, 2.0, 1.5, 0.72]),
             reachable=np.zeros(9, bool), episode=np.array([0, 0, 0, 1, 1, 1, 2, 2, 3]),
             success=np.array([False, True, False, True]), collision=np.zeros(4, bool),
             length=np.array([3, 3, 2, 1]), base_pose=np.zeros((9, 3)))
    rows = analyses.by_first_arm_distance(episodes(dict(np.load(tmp_path / "t.npz"))))
    assert [r[2:] for r in rows[:-1]] == [(0, 0), (1, 1), (0, 0), (2, 1), (0, 0)]  # 0.55 m won; 0.75 and 0.72 m: one
    assert rows[-1][2:] == (1, 0)  # episode 2 never selects the arm
    assert main(["analyze", "first-arm", f"traces={tmp_path / 't.npz'}"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        str(tmp_path / "t.npz"),
        "  first arm at 0.0-0.5 m: 0 episodes, 0 successful",
        "  first arm at 0.5-0.6 m: 1 episodes, 1 successful (1.00)",
        "  first arm at 0.6-0.7 m: 0 episodes, 0 successful",
        "  first arm at 0.7-0.8 m: 2 episodes, 1 successful (0.50)",
        "  first arm at 0.8-inf m: 0 episodes, 0 successful",
        "  no arm selection: 1 episodes, 0 successful (0.00)"]


def test_first_arm_yaw_counts_misaimed_hand_overs(tmp_path, capsys):
    """yaw=true: the episodes whose first arm selection has the base turned more than 0.15 rad from
    aiming at the scene's goal (from the run's config.json), with their successes; a trace outside
    a run folder is refused naming the missing config.json."""
    from mmdirector.sim.reachability import aim_yaw
    from mmdirector.sim.scenes import SCENES
    goal = SCENES["room"].goal
    pose = lambda x, y, off: [x, y, aim_yaw(np.array([x, y]), goal) + off]
    # episode 0: first arm aimed (0.05 off), a later misaimed one does not count; 1: 0.3 off; 2: no arm
    base = np.array([pose(1, 1, 0.0), pose(0.5, 0.9, 0.05), pose(0.5, 0.9, 0.4), pose(0.4, 1.0, -0.3),
                     pose(0.4, 1.0, 0.0), pose(2, 2, 0.0)])
    trace = dict(selected=np.array([0, 1, 1, 1, 1, 0]), goal_distance_2d=np.ones(6), episode=np.array([0, 0, 0, 1, 1, 2]),
                 success=np.array([True, False, False]), collision=np.zeros(3, bool), length=np.array([3, 2, 1]),
                 base_pose=base)
    assert analyses.by_first_arm_yaw(episodes(trace), goal) == {"off": (1, 0), "on": (1, 1)}
    os.makedirs(tmp_path / "run" / "eval_traces")
    path = tmp_path / "run" / "eval_traces" / "t.npz"
    np.savez(path, **trace)
    assert main(["analyze", "first-arm", f"traces={path}", "yaw=true"]) == 2
    assert "config.json" in capsys.readouterr().err
    (tmp_path / "run" / "config.json").write_text(json.dumps({"env": "room"}))
    assert main(["analyze", "first-arm", f"traces={path}", "yaw=true"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == (
        "  first arm with |yaw error| > 0.15 rad: 1 episodes, 0 successful; <= 0.15 rad: 1, 1 successful")


def test_first_arm_bad_input(tmp_path, capsys):
    assert main(["analyze", "first-arm"]) == 2
    assert "option 'traces' is required" in capsys.readouterr().err
    (tmp_path / "bad.npz").write_text("not a traces file")
    assert main(["analyze", "first-arm", f"traces={tmp_path / 'bad.npz'}"]) == 2
    err = capsys.readouterr().err
    assert "option 'traces'" in err and "bad.npz: not a readable traces file" in err
    np.savez(tmp_path / "far.npz", **FAR)  # no episodes
    assert main(["analyze", "first-arm", f"traces={tmp_path / 'far.npz'}"]) == 2
    assert "far.npz: not an evaluation traces file (no episode, success" in capsys.readouterr().err


# ------------------------------------------------------------------- selection-sequences
SEQ = [episode([0, 0, 1, 1, 1], [2, 1, .7, .7, .7], [0, 0, 1, 1, 1], True),   # ..AAA
       episode([0, 1, 0, 0], [2, .7, .7, .7], [0, 1, 1, 0], False),             # .Ab.
       episode([0, 0, 0], [2, 1, .7], [0, 0, 1], False),                         # ..b
       episode([1, 1, 0], [.7, .7, .7], [1, 1, 1], False)]                       # AAb


def test_selection_sequences_lines_and_shapes(tmp_path, capsys):
    """One character per decision and the failure shapes, of the run's final evaluation or of the
    traces file given."""
    fake_run(str(tmp_path), "r", "empty", "mmdirector", 0, eps=SEQ)
    trace = load_runs(str(tmp_path))[0].trace
    assert [line for _, _, line in analyses.sequences(episodes(trace))] == ["..AAA", ".Ab.", "..b", "AAb"]
    assert analyses.arm_runs("AAb.A") == [2, 1]
    assert main(["analyze", "selection-sequences", f"run={tmp_path / 'r'}"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == f"{os.path.relpath(tmp_path / 'r' / 'eval_traces' / 'final_00000100.npz')}: " \
                                  "4 episodes, 1 successful"
    assert "  1 failed    4 .Ab." in out and "..AAA" not in out  # the failed episodes only
    assert "arm never selected: 1, one arm step, then the base: 1, longer arm stage, goal not reached: 1" in out
    assert "first arm selection, success (1 episodes): base-goal distance median 0.70 m; first arm action arm_L+F0W0 1" in out
    assert "arm never selected (1 episodes): 0 drive past the goal" in out
    assert "successful episodes: longest arm stage median 3 steps (min 3, max 3)" in out
    summary = analyses.first_arm_summary(episodes(trace))
    assert summary["one arm step, then the base"][:2] == (1, {"arm_L+F0W0": 1})  # .Ab.
    assert set(summary) == {"success", "one arm step, then the base", "longer arm stage, goal not reached"}
    views = episodes(trace)
    no_arm = analyses.no_arm_summary(views)  # ..b: closest 0.7 m, ends there
    assert (no_arm["episodes"], no_arm["passed_the_goal"], no_arm["closest"]) == (1, 0, (0.7, 0.7))
    assert sum(no_arm["last_actions"].values()) == 3 and no_arm["final_of_passed"] is None
    past = dict(views[2], goal_distance_2d=np.array([2.0, 0.5, 4.5]))  # drives past the goal
    assert analyses.no_arm_summary([past])["passed_the_goal"] == 1 and analyses.no_arm_summary(views[:1]) is None
    other = tmp_path / "other.npz"
    np.savez(other, **trace)
    assert main(["analyze", "selection-sequences", f"run={tmp_path / 'r'}", f"trace={other}", "all=true"]) == 0
    out = capsys.readouterr().out
    assert "other.npz: 4 episodes, 1 successful" in out and "  0 success   5 ..AAA" in out
    assert main(["analyze", "selection-sequences", f"trace={other}"]) == 0  # a traces file alone
    assert "other.npz: 4 episodes, 1 successful" in capsys.readouterr().out


def test_selection_sequences_bad_input(tmp_path, capsys):
    run = fake_run(str(tmp_path), "r", "empty", "mmdirector", 0, eps=SEQ)
    missing = tmp_path / "missing.npz"
    assert main(["analyze", "selection-sequences", f"run={run}", f"trace={missing}"]) == 2
    err = capsys.readouterr().err
    assert "option 'trace'" in err and str(missing) in err
    assert main(["analyze", "selection-sequences", f"run={tmp_path / 'nothing'}"]) == 2
    assert "nothing: no readable config.json" in capsys.readouterr().err
    os.remove(os.path.join(run, "eval_traces", "final_00000100.npz"))
    assert main(["analyze", "selection-sequences", f"run={run}"]) == 2
    assert "no eval_traces/final_*.npz" in capsys.readouterr().err
    assert main(["analyze", "selection-sequences"]) == 2
    assert "option 'run' is required" in capsys.readouterr().err


# ------------------------------------------------------------------------------- compare
def test_compare_plots_and_pools(tmp_path, capsys):
    """One curve per run, the final evaluation marked, a line of steps:success per run; pool= the
    periodic evaluations (not the final one) pooled. An existing out= is written over."""
    a = fake_run(str(tmp_path), "a", "empty", "mmdirector", 0, curve=((0, 0.0), (50, 0.3), (100, 0.6)))
    b = fake_run(str(tmp_path), "b", "empty", "mmdirector", 1, curve=((0, 0.0), (100, 0.9)),
                 eps=[episode([0, 1], [1.0, 0.5], [0, 1], False)])
    out = tmp_path / "cmp.png"
    assert main(["analyze", "compare", f"out={out}", f"runs={a}=first,{b}"]) == 0
    printed = capsys.readouterr().out
    assert "first: 0:0.00 50:0.30 100:0.60 100:1.00" in printed and f"{b}: 0:0.00 100:0.90 100:0.00" in printed
    assert printed.splitlines()[-1] == f"wrote {out}" and os.path.getsize(out) > 0
    assert main(["analyze", "compare", f"out={out}", f"runs={a}=first", "pool=50-100"]) == 0  # out exists
    assert "periodic evaluations at steps 50-100: 9 of 20 episodes succeed (2 evaluations)" in capsys.readouterr().out


def test_approach_counts_how_near_each_base_came(tmp_path, capsys):
    """Per evaluation traces file, in the order of their steps: the median and least closest
    distance, the episodes within `near`, with an oracle-reachable pose, and the successes."""
    from test_report import write_trace
    eps = [episode([0, 0, 1], [3.0, 1.0, 0.5], [0, 0, 1], True), episode([0, 0], [2.5, 2.0], [0, 0], False),
           episode([0, 0, 0], [3.0, 0.9, 1.2], [0, 0, 0], False)]
    a = fake_run(str(tmp_path), "a", "empty", "mmdirector", 0, eps=eps)  # final_00000100.npz
    write_trace(os.path.join(a, "eval_traces", "periodic_00000050.npz"), eps[1:])
    write_trace(os.path.join(a, "eval_traces", "notes.npz"), eps)  # not <tag>_<steps>: left out
    rows = analyses.approach_curve(a, 0.8)
    assert [(r["tag"], r["env_steps"]) for r in rows] == [("periodic", 50), ("final", 100)]
    assert rows[1] == {"tag": "final", "env_steps": 100, "episodes": 3, "closest_median": 0.9, "closest_min": 0.5,
                       "near": 1, "reachable": 1, "success": 1}
    assert rows[0]["closest_median"] == pytest.approx(1.45) and rows[0]["near"] == rows[0]["reachable"] == 0
    out = tmp_path / "approach.png"
    assert main(["analyze", "approach", f"runs={a}=mine", f"out={out}", "near=1.0"]) == 0
    printed = capsys.readouterr().out
    assert "\n| final | 100 | 3 | 0.90 (0.50) | 2 | 1 | 1 |\n" in printed and os.path.getsize(out) > 0
    assert printed.startswith(f"mine ({a}):\n\n| evaluation |")
    assert main(["analyze", "approach", f"runs={tmp_path / 'missing'}"]) == 2
    assert "missing: no config.json" in capsys.readouterr().err
    with open(os.path.join(a, "run.json"), "w") as f:
        json.dump({"format": 99}, f)
    assert main(["analyze", "approach", f"runs={a}"]) == 2
    assert "run-folder format 99 is newer" in capsys.readouterr().err
    assert main(["analyze", "approach"]) == 2
    assert "option 'runs' is required" in capsys.readouterr().err


def test_compare_bad_input(tmp_path, capsys):
    a = fake_run(str(tmp_path), "a", "empty", "mmdirector", 0)
    out = tmp_path / "cmp.png"
    assert main(["analyze", "compare", f"out={out}", f"runs={a},{tmp_path / 'missing'}"]) == 2
    err = capsys.readouterr().err
    assert "option 'runs'" in err and "missing: no config.json (not a run folder)" in err and not out.exists()
    assert main(["analyze", "compare", f"out={out}", f"runs={a}", "pool=50"]) == 2
    assert "option 'pool': expected FROM-TO" in capsys.readouterr().err
    assert main(["analyze", "compare", f"runs={a}"]) == 2
    assert "option 'out' is required" in capsys.readouterr().err
    assert main(["analyze", "compare", f"out={tmp_path / 'no' / 'such' / 'cmp.png'}", f"runs={a}"]) == 2
    assert "option 'out'" in capsys.readouterr().err
    with open(os.path.join(a, "run.json"), "w") as f:  # a newer format is named as such, not "not a run folder"
        json.dump({"format": 99}, f)
    assert main(["analyze", "compare", f"out={out}", f"runs={a}"]) == 2
    err = capsys.readouterr().err
    assert "run-folder format 99 is newer" in err and "not a run folder" not in err and not out.exists()


# ---------------------------------------------------------------------------- demo-stats
def _metadata(folder, **kw):
    os.makedirs(folder, exist_ok=True)
    stages = {"base": {"min": 30, "mean": 40.25, "max": 50}, "arm": {"min": 2, "mean": 3.0, "max": 5}}
    (folder / "metadata.json").write_text(json.dumps({
        "episodes": 4, "rejected_attempts": 1, "stage_lengths": stages, "goal_in_view_fraction": 0.876,
        "seconds": 12.34, "options": {"workers": 2}, **kw}))


def test_demo_stats_table_lists_built_in_scenes_then_own_ones(tmp_path, capsys):
    """root=ROOT: a row per ROOT/<env>/metadata.json, the built-in scenes in their order first, then
    the folders of scenes of one's own."""
    for env in ("my_scene", "kitchen", "room", "empty"):
        _metadata(tmp_path / env)
    assert main(["analyze", "demo-stats", f"root={tmp_path}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("| env | demos (rejected attempts) |") and lines[1] == "| --- | --- | --- | --- | --- | --- |"
    assert [line.split("|")[1].strip() for line in lines[2:]] == ["empty", "room", "kitchen", "my_scene"]
    assert lines[2] == "| empty | 4 (1) | 30 / 40.2 / 50 | 2 / 3.0 / 5 | 0.88 | 12.3 s, 2 worker(s) |"


def test_demo_stats_handover_reads_the_first_arm_step(tmp_path, capsys):
    """handover=DIR: each demo's base-goal distance and |yaw error| at its first arm step, against
    the goal of the scene metadata.json names, and the expert's arm actions (perturbations left out)."""
    from mmdirector.sim import actions as A
    from mmdirector.sim.reachability import aim_yaw
    _metadata(tmp_path, environment="obstacle_base")
    names = ["forward", "yaw_left", "arm_L0F-W0", "arm_L+F-W+"]
    onehot = np.eye(len(NAMES))[[A.NAMES.index(n) for n in names]]
    for i, (x, hand_over, off) in enumerate([(0.9, 0.55, 0.0), (0.9, 0.75, -0.08)]):  # the goal of obstacle_base at 0, 0
        poses = np.array([[1.5, 0.0, np.pi], [x, 0.0, np.pi], [hand_over, 0.0, aim_yaw(np.array([hand_over, 0.0]), np.zeros(3)) + off],
                          [0.55, 0.0, 0.0]])
        np.savez(tmp_path / f"episode_{i:06d}.npz", action=onehot, priv_base_pose=poses)
    h = analyses.handover(str(tmp_path))
    np.testing.assert_allclose(h["distance"], [0.55, 0.75])
    np.testing.assert_allclose(h["yaw_error"], [0.0, 0.08], atol=1e-12)
    assert h["arm_actions"] == {"arm_L0F-W0": 2, "arm_L+F-W+": 2}
    assert main(["analyze", "demo-stats", f"handover={tmp_path}"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == (f"{tmp_path}: 2 demos hand over at 0.55-0.75 m (median 0.65; 1 beyond 0.6 m, 1 beyond 0.7 m), "
                        "|yaw error| at most 0.080 rad")
    assert out[1] == "  arm actions: arm_L0F-W0 2, arm_L+F-W+ 2"
    np.savez(tmp_path / "episode_000001.npz", action=onehot, priv_base_pose=poses, expert=np.array([1, 1, 1, 0], bool))
    assert analyses.handover(str(tmp_path))["arm_actions"] == {"arm_L0F-W0": 2, "arm_L+F-W+": 1}


def test_demo_stats_bad_input(tmp_path, capsys):
    assert main(["analyze", "demo-stats"]) == 2
    assert "option 'root' or option 'handover' is required" in capsys.readouterr().err
    assert main(["analyze", "demo-stats", f"root={tmp_path / 'missing'}"]) == 2
    assert "option 'root'" in capsys.readouterr().err
    assert main(["analyze", "demo-stats", f"root={tmp_path}"]) == 2  # no dataset below it
    assert "no <env>/metadata.json under" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "metadata.json").write_text("{not json")
    assert main(["analyze", "demo-stats", f"root={tmp_path}"]) == 2
    assert os.path.join("empty", "metadata.json") in capsys.readouterr().err
    assert main(["analyze", "demo-stats", f"handover={tmp_path / 'missing'}"]) == 2
    err = capsys.readouterr().err
    assert "option 'handover'" in err and os.path.join("missing", "metadata.json") in err
    _metadata(tmp_path / "obase", environment="obstacle_base")
    assert main(["analyze", "demo-stats", f"handover={tmp_path / 'obase'}"]) == 2
    assert "no episode_*.npz in" in capsys.readouterr().err


# ---------------------------------------------------------------------------- wm-quality
@pytest.fixture(scope="module")
def pretrained(tmp_path_factory):
    """A tiny `mmdirector pretrain` run (4 updates) on 4 random-action demos and 1 probe; its
    worldmodel.json written as an older folder has it ("amp": false, a JSON bool)."""
    import mmdirector
    from mmdirector.config import override
    from mmdirector.data.episodes import save_episode
    from mmdirector.worldmodel.pretrain import PretrainOptions, pretrain_command
    from test_worldmodel import rollout
    root = tmp_path_factory.mktemp("pretrained")
    env = mmdirector.make_env("empty", resolution=16)
    try:
        eps = [rollout(env, seed, 24) for seed in range(4)]
    finally:
        env.close()
    demos = root / "demos"
    (demos / "probes").mkdir(parents=True)
    for i, ep in enumerate(eps):
        save_episode(str(demos / f"episode_{i:03d}.npz"), ep)
    probe = {k: v for k, v in dict(eps[0], reward=np.zeros(24, np.float32)).items() if not k.startswith(("stage", "subgoal"))}
    save_episode(str(demos / "probes" / "episode_000.npz"), probe)
    run = root / "run"
    assert pretrain_command(override(PretrainOptions(), {
        "preset": "tiny", "demos": str(demos), "run": str(run), "steps": "4", "eval_every": "4", "log_every": "2",
        "holdout": "0.25", "tensorboard": "false"})) == 0
    cfg = json.loads((run / "worldmodel.json").read_text())
    (run / "worldmodel.json").write_text(json.dumps(dict(cfg, amp=False)))
    return run, demos, eps


def test_wm_quality_on_a_pretrain_run(pretrained, tmp_path, capsys):
    """The report of a pretrain run's model on a folder of demos and probes (out= gets it as JSON,
    written over on a rerun), and on the run's own held-out split; seeded, so a rerun is the same."""
    run, demos, eps = pretrained
    out = tmp_path / "quality.json"
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={demos}", f"out={out}"]) == 0
    assert capsys.readouterr().out.startswith(f"{run} at 0 env steps: demos only P/R posterior ")
    report = json.loads(out.read_text())
    assert (report["updates"], report["env_steps"], report["demos"], report["probes"], report["seed"]) == (4, 0, 4, 1, 0)
    assert report["heldout"] == str(demos) and report["reward"]["threshold"] == 0.7
    assert report["reward_demos_only"]["posterior"]["true_steps"] == sum(int((ep["reward"] > 0).sum()) for ep in eps)
    assert report["near_miss"]["episodes"] == 1
    first = out.read_text()
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={demos}", f"out={out}"]) == 0  # out exists
    assert out.read_text() == first
    assert main(["analyze", "wm-quality", f"run={run}", "demos=split", f"out={out}", "seed=1"]) == 0
    report = json.loads(out.read_text())
    assert (report["demos"], report["probes"], report["seed"], report["heldout"]) == (1, 1, 1, "split")


def test_wm_quality_bad_input(pretrained, tmp_path, capsys):
    run, demos, _ = pretrained
    assert main(["analyze", "wm-quality", f"demos={demos}"]) == 2
    assert "option 'run' is required" in capsys.readouterr().err
    assert main(["analyze", "wm-quality", f"run={tmp_path / 'nothing'}", f"demos={demos}"]) == 2
    assert "option 'run': " + str(tmp_path / "nothing") in capsys.readouterr().err
    (tmp_path / "bare").mkdir()
    assert main(["analyze", "wm-quality", f"run={tmp_path / 'bare'}", f"demos={demos}"]) == 2
    assert os.path.join("bare", "checkpoint.pt") + ": no such checkpoint file" in capsys.readouterr().err
    assert main(["analyze", "wm-quality", f"run={run}"]) == 2
    assert "option 'demos' is required" in capsys.readouterr().err
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={tmp_path / 'missing'}"]) == 2
    assert "option 'demos': " + str(tmp_path / "missing") in capsys.readouterr().err
    assert main(["analyze", "wm-quality", f"run={run}", f"demos=split:{tmp_path / 'missing'}"]) == 2
    assert "no such pretrain run folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()  # a folder without episodes
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={tmp_path / 'empty'}"]) == 2
    assert "empty: no episode_*.npz files" in capsys.readouterr().err
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={demos}", f"out={tmp_path / 'no' / 'q.json'}"]) == 2
    assert "option 'out'" in capsys.readouterr().err
    assert main(["analyze", "wm-quality", f"run={run}", f"demos={demos}", "seed=-1"]) == 2
