"""`mmdirector sweep`: the plan, a tiny sweep through a local Ray cluster, and a local sweep whose
failed run is reported, retried alone (resuming from its checkpoint) and then skipped with the rest."""
import dataclasses
import fcntl
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pytest

from mmdirector import config
from mmdirector.cli import main
from mmdirector.config import ConfigError
from mmdirector.experiments import sweep
from mmdirector.train.options import TrainOptions, resolve_behavior

TINY = ["preset=tiny", "train.demo_episodes=2", "train.pretrain_updates=2", "train.steps=10", "train.episode_length=10",
        "train.eval_length=5", "train.train_ratio=2", "train.eval_every=10", "train.eval_episodes=1",
        "train.final_eval_episodes=1", "train.tensorboard=false", "train.figures=false"]


def _opts(*args):
    return config.override(sweep.SweepOptions(), config.parse_args(args))


def _status(out):
    with open(os.path.join(out, "status.json")) as f:
        return json.load(f)


def test_plan_names_threads_and_train_options():
    runs, demos = sweep.plan(_opts("agents=mmdirector,flat", "seeds=0,3", "start_areas=far,near", "out=/x/sw",
                                   "parallel=2", "cores=6", "train.steps=123", "train.beh.horizon=7"))
    assert [r["name"] for r in runs][:3] == ["empty_mmdirector_assisted_s0", "empty_mmdirector_assisted_s3", "empty_flat_assisted_s0"]
    assert {r["name"] for r in runs if r["start_area"] == "near"} == {"empty_mmdirector_assisted_near_s0", "empty_mmdirector_assisted_near_s3",
                                                                     "empty_flat_assisted_near_s0", "empty_flat_assisted_near_s3"}
    assert set(demos) == {"empty", "empty_near"} and demos["empty_near"]["folder"] == "/x/sw/demos/empty_near"
    train = config.override(TrainOptions(), config.parse_args(runs[1]["command"][1:]))  # what the run will parse
    assert (train.agent, train.seed, train.steps, train.beh.horizon, train.threads) == ("mmdirector", 3, 123, 7, 3)
    assert train.run == "/x/sw/empty_mmdirector_assisted_s3" and train.demos == "/x/sw/demos/empty"
    probed = sweep.plan(_opts("agents=mmdirector", "seeds=0", "train.probes=rel/probes"))[0][0]  # a path for any cwd
    assert config.override(TrainOptions(), config.parse_args(probed["command"][1:])).probes == os.path.abspath("rel/probes")
    ray_run = sweep.plan(_opts("agents=dg", "seeds=0", "ray_address=auto", "num_cpus=4"))[0][0]
    assert "threads=4" in ray_run["command"]
    assert "threads=5" in sweep.plan(_opts("agents=dg", "seeds=0", "parallel=2", "train.threads=5"))[0][0]["command"]
    with pytest.raises(ConfigError, match="unknown agent"):
        sweep.plan(_opts("agents=nosuch"))
    with pytest.raises(ConfigError, match="start area"):
        sweep.plan(_opts("start_areas=nowhere"))
    assert main(["sweep", "train.env=room"]) == 2  # the grid sets env: train.env is no option


def test_a_scene_file_names_runs_and_folders_by_its_name(tmp_path):
    """envs=path/to/scene.json (docs/scenes.md): runs, demo folders and the report's groups take
    the scene's name; the runs and the demos get the file's absolute path, for any working folder."""
    from mmdirector.experiments.runs import RunData
    scene = os.path.join(os.path.dirname(__file__), "..", "examples", "scenes", "kitchen.json")
    runs, demos = sweep.plan(_opts(f"envs={scene}", "agents=mmdirector", "seeds=0", "out=/x/sw"))
    assert [r["name"] for r in runs] == ["kitchen_mmdirector_assisted_s0"] and set(demos) == {"kitchen"}
    train = config.override(TrainOptions(), config.parse_args(runs[0]["command"][1:]))
    assert train.env == os.path.abspath(scene) and train.demos == "/x/sw/demos/kitchen"
    assert f"env={os.path.abspath(scene)}" in demos["kitchen"]["command"]
    alone = TrainOptions(env=scene)
    alone.validate()
    assert (alone.run_dir, alone.demo_dir) == ("runs/kitchen_mmdirector_cpu_assisted_s0", "data/demos/kitchen")
    run = RunData("r", str(tmp_path), {"env": os.path.abspath(scene)}, [], None, None, None)
    assert (run.env, run.scene) == ("kitchen", os.path.abspath(scene))
    # a run folder keeps the file as trained, and reports read that copy once the file is gone
    from mmdirector.train.options import write_option_files
    moved = tmp_path / "elsewhere.json"
    shutil.copyfile(scene, moved)
    given = TrainOptions(env=str(moved))
    write_option_files(str(tmp_path), given, given)
    moved.unlink()
    run = RunData("r", str(tmp_path), {"env": str(moved)}, [], None, None, None)
    assert (run.env, run.scene) == ("kitchen", str(tmp_path / "scene.json"))
    twin = tmp_path / "twin.json"
    shutil.copyfile(scene, twin)
    with pytest.raises(ConfigError, match="are both scene 'kitchen'"):
        sweep.plan(_opts(f"envs={scene},{twin}"))
    with pytest.raises(ConfigError, match="no such scene file"):
        sweep.plan(_opts("envs=nowhere.json"))
    with pytest.raises(ConfigError, match="option 'env': nowhere.json: no such scene file"):
        TrainOptions(env="nowhere.json").validate()


def test_obstacle_base_protocol_adds_the_relaxed_collision_runs():
    """The paper's ObstacleBase protocol: Director and DreamerV2 also run with collision -0.01, under
    their own names in the same folder; other environments and protocol=false add nothing."""
    runs, _ = sweep.plan(_opts("agents=mmdirector,director,dreamerv2", "envs=empty,obstacle_base", "seeds=0"))
    assert [r["name"] for r in runs] == [
        "empty_mmdirector_assisted_s0", "empty_director_assisted_s0", "empty_dreamerv2_assisted_s0", "obstacle_base_mmdirector_assisted_s0",
        "obstacle_base_director_assisted_s0", "obstacle_base_dreamerv2_assisted_s0", "obstacle_base_director_relaxed_assisted_s0",
        "obstacle_base_dreamerv2_relaxed_assisted_s0"]
    beh = {r["name"].removeprefix("obstacle_base_"): resolve_behavior(r["options"]) for r in runs}
    for agent in ("director", "dreamerv2"):  # the same configuration but for the collision coefficient
        base, relaxed = beh[f"{agent}_assisted_s0"], beh[f"{agent}_relaxed_assisted_s0"]
        assert (base.collision_coef, relaxed.collision_coef) == (-0.1, -0.01)
        assert dataclasses.replace(relaxed, collision_coef=-0.1) == base
    assert beh["director_relaxed_assisted_s0"].manager_imitation > 0 and beh["mmdirector_assisted_s0"].collision_coef == -0.1
    off, _ = sweep.plan(_opts("agents=director", "envs=obstacle_base", "seeds=0", "protocol=false"))
    assert [r["name"] for r in off] == ["obstacle_base_director_assisted_s0"]
    given, _ = sweep.plan(_opts("agents=director_relaxed,director", "envs=obstacle_base", "seeds=0"))
    assert [r["name"] for r in given] == ["obstacle_base_director_relaxed_assisted_s0", "obstacle_base_director_assisted_s0"]


@pytest.fixture
def ray_cluster(monkeypatch):
    """`ray start --head` as a subprocess of this test (2 CPUs); its address; stopped by its pid.
    A throwaway local cluster: token authentication (on by default in recent Ray) is disabled for
    it and for this client."""
    monkeypatch.setenv("RAY_AUTH_MODE", "disabled")
    ray_bin = shutil.which("ray", path=os.path.dirname(sys.executable))
    if ray_bin is None:
        pytest.skip("ray is not installed (pip install 'mmdirector[ray]')")
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths live below it
    proc = subprocess.Popen([ray_bin, "start", "--head", f"--port={port}", "--num-cpus=2", "--num-gpus=0",
                             "--include-dashboard=false", f"--temp-dir={temp}", "--disable-usage-stats", "--block"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ))
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.5)
    try:
        yield f"127.0.0.1:{port}"
    finally:
        proc.send_signal(signal.SIGTERM)  # --block: it stops the processes it started
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(temp, ignore_errors=True)


def test_sweep_through_local_ray(ray_cluster, tmp_path):
    out = tmp_path / "sweep"
    assert main(["sweep", "agents=mmdirector,director", "seeds=0", f"out={out}", f"ray_address={ray_cluster}",
                 "num_cpus=1", *TINY]) == 0
    status = _status(out)
    assert status["finished"] == ["empty_director_assisted_s0", "empty_mmdirector_assisted_s0"] and status["failed"] == []
    assert status["demos"]["empty"]["state"] == "finished"  # the shared demonstrations, a Ray task too
    for agent in ("mmdirector", "director"):
        run = out / f"empty_{agent}_assisted_s0"
        with open(run / "final_eval.json") as f:
            assert json.load(f)["env_steps"] == 10
        with open(run / "config.json") as f:
            cfg = json.load(f)
        assert (cfg["agent"], cfg["demos"], cfg["threads"]) == (agent, str(out / "demos" / "empty"), 1)
        assert "train: done" in (run / "train.log").read_text()
    assert not (out / ".sweep_token").exists()


def test_failed_run_is_reported_retried_alone_then_skipped(tmp_path):
    out = tmp_path / "sweep"
    grid = ["sweep", "agents=mmdirector", "seeds=0,1", f"out={out}", "parallel=2", *TINY]
    s0, s1 = out / "empty_mmdirector_assisted_s0", out / "empty_mmdirector_assisted_s1"
    # a file where s1 writes its evaluation traces: s1 dies at its first evaluation, after the
    # pre-training checkpoint
    os.makedirs(s1)
    (s1 / "eval_traces").write_text("in the way")
    assert main(grid) == 1
    status = _status(out)
    assert status["finished"] == ["empty_mmdirector_assisted_s0"] and status["failed"] == ["empty_mmdirector_assisted_s1"]
    failed = status["runs"]["empty_mmdirector_assisted_s1"]
    assert failed["returncode"] == 1 and failed["log"] == str(s1 / "train.log")
    assert any("eval_traces" in line for line in failed["error"])  # the log's last lines name the cause
    assert (s1 / "checkpoint.pt").exists() and not (s1 / "final_eval.json").exists()
    log0 = (s0 / "train.log").read_text()

    os.remove(s1 / "eval_traces")
    assert main(grid + ["only=empty_mmdirector_assisted_s1"]) == 0
    log1 = (s1 / "train.log").read_text()
    assert "train: resumed" in log1 and "train: done" in log1  # the train command's resume
    assert (s0 / "train.log").read_text() == log0  # the finished run was not touched
    status = _status(out)
    assert status["finished"] == ["empty_mmdirector_assisted_s0", "empty_mmdirector_assisted_s1"] and status["failed"] == []
    assert status["runs"]["empty_mmdirector_assisted_s1"]["attempts"] == 2 and "error" not in status["runs"]["empty_mmdirector_assisted_s1"]

    result = sweep.run_sweep(_opts(*grid[1:]))  # the whole grid again: both finished, nothing starts
    assert result == {"finished": [], "failed": [], "skipped": ["empty_mmdirector_assisted_s0", "empty_mmdirector_assisted_s1"]}
    assert (s1 / "train.log").read_text() == log1
    assert main(grid + ["only=empty_mmdirector_assisted_s7"]) == 2

    # a finished run carried in from elsewhere (small files only, another demos folder) is adopted;
    # a finished folder with other options is an error naming it and the key
    moved = tmp_path / "moved"
    assert main(["report", f"dir={out}", f"out={tmp_path / 'report'}", "maps=false", f"export={moved}"]) == 0
    shutil.rmtree(s1)
    shutil.copytree(moved / "empty_mmdirector_assisted_s1", s1)
    cfg = json.loads((s1 / "config.json").read_text())
    (s1 / "config.json").write_text(json.dumps({**cfg, "demos": "/elsewhere/demos/empty", "threads": 7}))
    assert sweep.run_sweep(_opts(*grid[1:]))["skipped"] == ["empty_mmdirector_assisted_s0", "empty_mmdirector_assisted_s1"]
    (s1 / "config.json").write_text(json.dumps({**cfg, "train_ratio": 99.0}))
    with pytest.raises(ConfigError, match=r"empty_mmdirector_assisted_s1: train_ratio=99.0 here, 2.0 now"):
        sweep.run_sweep(_opts(*grid[1:]))
    (s1 / "config.json").write_text(json.dumps({**cfg, "probes": "/elsewhere/probes"}))  # trained with probes
    with pytest.raises(ConfigError, match=r"empty_mmdirector_assisted_s1: probes='/elsewhere/probes' here, '' now"):
        sweep.run_sweep(_opts(*grid[1:]))
    (s1 / "config.json").write_text(json.dumps(cfg))
    with open(out / ".sweep.lock", "w") as lock:  # another sweep holds the folder
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(ConfigError, match="another sweep"):
            sweep.run_sweep(_opts(*grid[1:]))


def test_recipes_are_a_grid_dimension_and_in_the_names():
    runs, demos = sweep.plan(_opts("agents=mmdirector,director", "seeds=0", "recipes=paper,assisted"))
    assert [r["name"] for r in runs] == ["empty_mmdirector_paper_s0", "empty_director_paper_s0",
                                         "empty_mmdirector_assisted_s0", "empty_director_assisted_s0"]
    assert [r["options"].recipe for r in runs] == ["paper", "paper", "assisted", "assisted"] and len(demos) == 1
    assert [resolve_behavior(r["options"]).selector_actor for r in runs[:1]] == ["paper"]
    with pytest.raises(ConfigError, match="'recipes'.*'imitate'"):
        sweep.plan(_opts("recipes=imitate"))
    with pytest.raises(ConfigError, match="train.recipe"):  # the grid's key, not a per-run option
        sweep.plan(_opts("train.recipe=paper"))
