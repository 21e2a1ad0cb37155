"""`mmdirector report` on a synthetic sweep folder whose evaluations and traces have known numbers."""
import csv
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from mmdirector.config import ConfigError
from mmdirector.cli import main
from mmdirector.experiments import metrics
from mmdirector.experiments.report import ReportOptions, write_report
from mmdirector.experiments.runs import load_runs
from mmdirector.sim.actions import NAMES
from mmdirector.experiments.metrics import arm_selection_stats
from scripts_loader import load_script


ARM_UP = NAMES.index("arm_L+F0W0")  # the arm action of the fake traces


def episode(selected, dist, reach, success, collision=False):
    return {"selected": selected, "dist": dist, "reach": reach, "success": success, "collision": collision}


def write_trace(path, eps):
    """An evaluation's traces file (as train and `mmdirector eval` write it) from `eps`."""
    n = [len(e["selected"]) for e in eps]
    poses = np.concatenate([np.stack([-np.asarray(e["dist"], float), np.zeros(len(e["dist"])), np.zeros(len(e["dist"]))], 1)
                            for e in eps])
    np.savez(path,
             episode=np.concatenate([np.full(k, i) for i, k in enumerate(n)]), base_pose=poses,
             selected=np.concatenate([e["selected"] for e in eps]),
             action=np.concatenate([np.where(np.asarray(e["selected"]) == 1, ARM_UP, 0) for e in eps]),
             goal_distance_2d=np.concatenate([e["dist"] for e in eps]).astype(float),
             reachable=np.concatenate([e["reach"] for e in eps]).astype(bool),
             success=np.array([e["success"] for e in eps]), collision=np.array([e["collision"] for e in eps]),
             length=np.array(n), seed=np.arange(len(eps)))


def fake_run(root, name, env, agent, seed, area="far", curve=((0, 0.0), (50, 0.5), (100, 1.0)), eps=None, rmap=True,
             recipe="assisted"):
    """A run folder as train writes it: config, eval rows (steps, success), final evaluation and its
    traces from `eps` (per decision: selected 0/1, 2-D goal distance, oracle reachable)."""
    eps = eps or [episode([0, 1], [1.0, 0.5], [0, 1], True)]
    run = os.path.join(root, name)
    os.makedirs(os.path.join(run, "eval_traces"))
    with open(os.path.join(run, "config.json"), "w") as f:
        json.dump({"env": env, "agent": agent, "seed": seed, "start_area": area, "steps": curve[-1][0],
                   **({"recipe": recipe} if recipe else {})}, f)
    with open(os.path.join(run, "eval.jsonl"), "w") as f:
        for i, (steps, rate) in enumerate(curve):
            tag = "pretrained" if i == 0 else "periodic"
            f.write(json.dumps({"env_steps": steps, "tag": tag, "episodes": 10, "success_rate": rate}) + "\n")
        wins = np.mean([e["success"] for e in eps])
        f.write(json.dumps({"env_steps": curve[-1][0], "tag": "final", "episodes": len(eps), "success_rate": wins}) + "\n")
    with open(os.path.join(run, "final_eval.json"), "w") as f:
        json.dump({"env_steps": curve[-1][0], "success_rate": float(wins)}, f)
    write_trace(os.path.join(run, "eval_traces", f"final_{curve[-1][0]:08d}.npz"), eps)
    if rmap:
        xs, ys = np.linspace(-3.5, 1.0, 10), np.linspace(-1.5, 1.5, 8)
        r = np.hypot(*np.meshgrid(xs, ys)) < 0.8
        np.savez(os.path.join(run, "reachability_map.npz"), xs=xs, ys=ys, free=np.ones_like(r), reachable=r,
                 path_reachable=r, yaw=np.zeros(r.shape))
    return run


# MMDirector in Empty, two seeds, numbers worked out by hand:
#   arm selections 2 + 0 + 2 + 2 = 6, near (< 0.8 m) 2 + 0 + 1 + 1 = 4  -> pooled share 4/6;
#   per trajectory with an arm selection 2/2, 1/2, 1/2 -> the paper's average (1 + 0.5 + 0.5) / 3
#   first-arm ratios 2/4, 3/5, 1/4 over 3 trajectories -> 0.45; success 2 of 4
#   failures: seed 0 ep 1 never reachable, no arm -> base_failed; seed 1 ep 1 arm at a reachable pose -> arm_failed
#   oracle: both 5, arm 6, reachable 5 -> precision 5/6, recall 1
MMD = {0: [episode([0, 0, 1, 1], [2.0, 1.0, 0.5, 0.4], [0, 0, 1, 1], True),
           episode([0, 0, 0, 0], [2.0, 2.0, 2.0, 2.0], [0, 0, 0, 0], False)],
       1: [episode([0, 0, 0, 1, 1], [2.0, 1.5, 1.0, 0.7, 0.9], [0, 0, 0, 1, 1], True),
           episode([0, 1, 1, 0], [1.5, 1.0, 0.6, 0.6], [0, 0, 1, 0], False, collision=True)]}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = str(tmp_path_factory.mktemp("sweep"))
    for seed in (0, 1):
        fake_run(root, f"empty_mmdirector_s{seed}", "empty", "mmdirector", seed, eps=MMD[seed])
        fake_run(root, f"empty_director_s{seed}", "empty", "director", seed,
                 eps=[episode([1, 1, 0], [2.5, 2.0, 1.0], [0, 0, 0], False)])  # wrong_selection
        fake_run(root, f"empty_explore_s{seed}", "empty", "explore", seed, curve=((0, 0.0), (50, 0.1), (100, 0.2)))
        for area in ("near", "mid"):
            fake_run(root, f"empty_modified_{area}_s{seed}", "empty", "modified", seed, area=area)
    fake_run(root, "empty_modified_s0", "empty", "modified", 0)
    # DreamerV2, one seed: the paper's average over trajectories (1/1 + 1/4) / 2 = 0.625, pooled 2/5
    fake_run(root, "empty_dreamerv2_s0", "empty", "dreamerv2", 0,
             eps=[episode([0, 1], [1.0, 0.5], [0, 1], True), episode([1, 1, 1, 1], [1.5, 1.4, 1.3, 0.6], [0, 0, 0, 1], False)])
    with open(os.path.join(root, "empty_mmdirector_s0", "eval.jsonl"), "a") as f:  # `mmdirector eval` later: no curve point
        f.write(json.dumps({"env_steps": 500, "tag": "eval", "episodes": 50, "success_rate": 0.0}) + "\n")
    # a longer flat run: every curve of the env must stop at the common 100 steps
    fake_run(root, "empty_flat_s0", "empty", "flat", 0, curve=((0, 0.0), (100, 0.3), (200, 0.9)))
    with open(os.path.join(root, "status.json"), "w") as f:
        json.dump({"failed": ["empty_dg_s0"], "pending": [], "runs": {"empty_dg_s0": {
            "returncode": 1, "log": "empty_dg_s0/train.log", "error": ["RuntimeError: boom"]}}}, f)
    write_report(ReportOptions(dir=root, maps=False))
    return root


def _csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_every_file_and_the_page(sweep):
    out = os.path.join(sweep, "report")
    for name in ("index.html", "report.md", "runs.csv", "success_empty.png", "arm_selections_empty.png", "table2.md",
                 "table2.csv", "failures.md", "failures.csv", "start_areas.md", "start_areas.csv",
                 "start_areas_empty_modified.png", "ablation_empty.png", "oracle.md", "oracle.csv", "oracle_empty.png",
                 "first_arm_empty.png"):
        assert os.path.getsize(os.path.join(out, name)) > 0, name
    page = open(os.path.join(out, "index.html")).read()
    images = re.findall(r'<img src="([^"]+)"', page)
    assert len(images) == 6 and all(os.path.exists(os.path.join(out, i)) for i in images)  # relative, present
    assert page.count("<table>") == 6 and "0.843 (300)" in page and "empty_dg_s0 FAILED" in page


def test_table2_carries_the_numbers_it_was_given(sweep):
    rows = {r["agent"]: r for r in _csv(os.path.join(sweep, "report", "table2.csv"))}
    m = rows["mmdirector"]
    assert (m["env"], m["runs"], m["trajectories"], m["arm_selections"], m["arm_near"]) == ("empty", "2", "4", "6", "4")
    assert float(m["arm_near_share"]) == pytest.approx(4 / 6) and float(m["arm_near_mean"]) == pytest.approx(2 / 3)
    assert float(m["first_arm_ratio"]) == pytest.approx(0.45) and m["first_arm_trajectories"] == "3"
    assert float(m["success_rate"]) == pytest.approx(0.5)
    # Wilson 95 % interval of 2 successes in 4 trajectories (z = 1.96): 0.5 -+ 0.35
    assert (float(m["success_ci95_lo"]), float(m["success_ci95_hi"])) == pytest.approx((0.1500, 0.8500), abs=1e-4)
    assert (float(m["paper_arm_near_share"]), float(m["paper_first_arm_ratio"]), m["paper_first_arm_trajectories"]) \
        == (1.0, 0.843, "300")
    assert m["few_arm_selections"] == "True"  # 6 < 20: flagged
    assert (m["success_seed_min"], m["success_seed_max"]) == ("0.5", "0.5")  # 1 of 2 in each seed
    d = rows["director"]
    assert (d["arm_selections"], float(d["arm_near_share"]), float(d["paper_arm_near_share"])) == ("4", 0.0, 0.485)
    assert rows["explore"]["paper_arm_near_share"] == ""  # not in the paper
    r = rows["dreamerv2"]
    assert (float(r["arm_near_mean"]), float(r["arm_near_share"]), r["first_arm_trajectories"]) == (0.625, 0.4, "2")
    per_run = {r["run"]: r for r in _csv(os.path.join(sweep, "report", "runs.csv"))}["empty_dreamerv2_s0"]
    assert (per_run["arm selections"], float(per_run["near share"]), float(per_run["pooled near share"])) == ("5", 0.625, 0.4)
    assert rows["modified"]["runs"] == "1"  # only its far run: the main tables are the far start area
    md = open(os.path.join(sweep, "report", "table2.md")).read()
    assert "| Empty | MMDirector | assisted | 2 | 100 | 4 | 0.50 (0.15-0.85) | 0.50-0.50 | 6 | 0.667 * | 1.000 | 0.667 | 3 | 0.450 | 0.843 (300) |" in md
    assert "| Empty | Dreamer | assisted | 1 | 100 | 2 | 0.50 (0.09-0.91) | – | 5 | 0.625 * | 0.696 | 0.400 | 2 | 0.250 | 0.802 (300) |" in md


def test_near_share_is_averaged_over_trajectories_as_the_paper_and_pooled():
    """One trajectory holds the arm far away for ten steps, two take it near the goal: the paper's
    average over trajectories reads 2/3, the share pooled over selections 3/13."""
    trajs = [{"selected": np.ones(10), "goal_distance_2d": np.full(10, 1.5), "length": 10},
             {"selected": np.array([0, 0, 1]), "goal_distance_2d": np.array([2.0, 1.0, 0.5]), "length": 3},
             {"selected": np.array([0, 1, 1]), "goal_distance_2d": np.array([1.0, 0.7, 0.6]), "length": 4},
             {"selected": np.zeros(5), "goal_distance_2d": np.full(5, 0.5), "length": 5}]  # no arm: not averaged
    st = arm_selection_stats(trajs, near=0.8)
    assert (st["arm_selections"], st["arm_near"], st["first_arm_trajectories"]) == (13, 3, 3)
    assert st["arm_near_mean"] == pytest.approx(2 / 3) and st["arm_near_share"] == pytest.approx(3 / 13)
    assert st["first_arm_ratio"] == pytest.approx((0 + 2 / 3 + 1 / 4) / 3)
    empty = arm_selection_stats(trajs[3:], near=0.8)
    assert empty["arm_selections"] == 0 and np.isnan(empty["arm_near_mean"]) and np.isnan(empty["arm_near_share"])


def test_export_carries_a_sweep(sweep, tmp_path, capsys):
    """export= copies the small files only; the report of the copy carries the same Table II, and
    a copy into a sweep folder counts as finished there."""
    run = os.path.join(sweep, "empty_mmdirector_s0")
    for big in ("checkpoint.pt", os.path.join("episodes", "ep_0.npz")):
        os.makedirs(os.path.dirname(os.path.join(run, big)), exist_ok=True)
        open(os.path.join(run, big), "wb").write(b"x" * 100)
    dest = str(tmp_path / "carried")
    assert main(["report", f"dir={sweep}", f"out={tmp_path / 'r1'}", "maps=false", f"export={dest}"]) == 0
    assert os.path.exists(os.path.join(dest, "status.json"))
    got = os.path.join(dest, "empty_mmdirector_s0")
    assert sorted(os.listdir(got)) == ["config.json", "eval.jsonl", "eval_traces", "final_eval.json", "reachability_map.npz"]
    assert os.listdir(os.path.join(got, "eval_traces")) == ["final_00000100.npz"]
    assert len(load_runs(dest)) == len(load_runs(sweep))
    write_report(ReportOptions(dir=dest, out=str(tmp_path / "r2"), maps=False))
    assert _csv(str(tmp_path / "r2" / "table2.csv")) == _csv(str(tmp_path / "r1" / "table2.csv"))
    from mmdirector.experiments.sweep import finished
    assert finished({"folder": got, "steps": 100}) and not finished({"folder": got, "steps": 101})
    assert main(["report", f"dir={dest}", f"out={tmp_path / 'r3'}", "maps=false", f"export={dest}"]) != 0
    assert "option 'export'" in capsys.readouterr().err and not os.path.exists(tmp_path / "r3")


def test_a_folder_of_links_to_run_folders_is_read_like_the_runs(tmp_path):
    """A folder of symbolic links to run folders (a hand-picked set) loads the same runs; a link back
    up the tree does not loop."""
    real = tmp_path / "real"
    fake_run(str(real), "empty_mmdirector_assisted_s0", "empty", "mmdirector", 0)
    fake_run(str(real), "empty_director_assisted_s0", "empty", "director", 0)
    picked = tmp_path / "picked"
    picked.mkdir()
    os.symlink(real / "empty_director_assisted_s0", picked / "empty_director_assisted_s0")
    assert [r.agent for r in load_runs(str(picked))] == ["director"]
    os.symlink(tmp_path, picked / "up")
    runs = load_runs(str(picked))  # through "up" the mmdirector run too, and the director run only once
    assert sorted(r.agent for r in runs) == ["director", "mmdirector"]


def test_report_on_the_latest_mmdirector_eval(tmp_path, capsys):
    """evaluation=eval: a finished run's latest `mmdirector eval` (eval_latest.json and its traces)
    stands in for its final evaluation in Table II and the runs table; a run without one keeps its
    final evaluation; export carries both; an unknown value is a clear error."""
    root = str(tmp_path / "sweep")
    mmd = fake_run(root, "empty_mmdirector_s0", "empty", "mmdirector", 0, eps=MMD[0])
    fake_run(root, "empty_director_s0", "empty", "director", 0)
    later = [episode([0, 1, 1], [1.0, 0.6, 0.5], [0, 1, 1], True), episode([0, 1], [1.0, 0.7], [0, 1], True),
             episode([0, 0, 0], [3.0, 3.0, 3.0], [0, 0, 0], False)]  # 2 of 3, 3 arm selections, all near
    write_trace(os.path.join(mmd, "eval_traces", "eval_00000100.npz"), later)
    with open(os.path.join(mmd, "eval_latest.json"), "w") as f:
        json.dump({"env_steps": 100, "episodes": 3, "success_rate": 2 / 3}, f)
    write_report(ReportOptions(dir=root, out=str(tmp_path / "final"), maps=False))
    write_report(ReportOptions(dir=root, out=str(tmp_path / "eval"), maps=False, evaluation="eval"))
    final = {r["agent"]: r for r in _csv(str(tmp_path / "final" / "table2.csv"))}
    latest = {r["agent"]: r for r in _csv(str(tmp_path / "eval" / "table2.csv"))}
    assert (final["mmdirector"]["trajectories"], final["mmdirector"]["arm_selections"]) == ("2", "2")
    assert (latest["mmdirector"]["trajectories"], latest["mmdirector"]["arm_selections"]) == ("3", "3")
    assert float(latest["mmdirector"]["success_rate"]) == pytest.approx(2 / 3)
    assert latest["director"] == final["director"]  # no `mmdirector eval`: its final evaluation
    fails = {r["agent"]: r for r in _csv(str(tmp_path / "eval" / "failures.csv"))}
    assert (fails["mmdirector"]["episodes"], fails["mmdirector"]["failures"]) == ("3", "1")  # the eval's 3
    runs = {r["agent"]: r for r in _csv(str(tmp_path / "eval" / "runs.csv"))}
    assert (runs["mmdirector"]["evaluation"], runs["mmdirector"]["episodes"]) == ("eval", "3")
    assert (runs["director"]["evaluation"], runs["director"]["episodes"]) == ("final", "1")
    with open(os.path.join(mmd, "eval_latest.json"), "w") as f:  # made with the first arm selection held
        json.dump({"env_steps": 100, "episodes": 3, "success_rate": 2 / 3, "arm_latch": True}, f)
    write_report(ReportOptions(dir=root, out=str(tmp_path / "latched"), maps=False, evaluation="eval"))
    runs = {r["agent"]: r for r in _csv(str(tmp_path / "latched" / "runs.csv"))}
    assert runs["mmdirector"]["evaluation"] == "eval (arm_latch=True)"
    dest = str(tmp_path / "carried")
    assert main(["report", f"dir={root}", f"out={tmp_path / 'r'}", "maps=false", f"export={dest}"]) == 0
    assert sorted(os.listdir(os.path.join(dest, "empty_mmdirector_s0", "eval_traces"))) == \
        ["eval_00000100.npz", "final_00000100.npz"]
    assert load_runs(dest, "eval")[1].evaluation == "eval"
    # another tag's evaluation (e.g. `mmdirector eval sample=manager tag=sampled`) travels too, with
    # its summary; a summary whose traces are gone carries nothing
    write_trace(os.path.join(mmd, "eval_traces", "sampled_00000100.npz"), later)
    for tag in ("sampled", "lost"):
        with open(os.path.join(mmd, f"{tag}_latest.json"), "w") as f:
            json.dump({"env_steps": 100, "episodes": 3, "success_rate": 2 / 3}, f)
    dest = str(tmp_path / "carried_tags")
    assert main(["report", f"dir={root}", f"out={tmp_path / 'r_tags'}", "maps=false", f"export={dest}"]) == 0
    got = os.path.join(dest, "empty_mmdirector_s0")
    assert sorted(os.listdir(os.path.join(got, "eval_traces"))) == ["eval_00000100.npz", "final_00000100.npz", "sampled_00000100.npz"]
    assert os.path.isfile(os.path.join(got, "sampled_latest.json")) and not os.path.exists(os.path.join(got, "lost_latest.json"))
    # an eval of an earlier checkpoint, or one whose traces are gone, leaves the final evaluation
    with open(os.path.join(mmd, "eval_latest.json"), "w") as f:
        json.dump({"env_steps": 50, "episodes": 3, "success_rate": 2 / 3}, f)
    os.rename(os.path.join(mmd, "eval_traces", "eval_00000100.npz"), os.path.join(mmd, "eval_traces", "eval_00000050.npz"))
    assert load_runs(root, "eval")[1].evaluation == "final"
    with open(os.path.join(mmd, "eval_latest.json"), "w") as f:
        json.dump({"env_steps": 100, "episodes": 3, "success_rate": 2 / 3}, f)
    assert load_runs(root, "eval")[1].evaluation == "final"  # no eval_00000100.npz
    assert main(["report", f"dir={root}", "evaluation=latest"]) == 2
    assert "option 'evaluation': 'latest'; valid: final, eval" in capsys.readouterr().err


def test_failures_oracle_start_areas_and_truncation(sweep):
    out = os.path.join(sweep, "report")
    f = {r["agent"]: r for r in _csv(os.path.join(out, "failures.csv"))}
    assert (f["mmdirector"]["failures"], f["mmdirector"]["base_failed"], f["mmdirector"]["arm_failed"],
            f["mmdirector"]["collisions"]) == ("2", "1", "1", "1")
    assert (f["director"]["failures"], f["director"]["wrong_selection"]) == ("2", "2")
    o = {r["agent"]: r for r in _csv(os.path.join(out, "oracle.csv"))}
    assert float(o["mmdirector"]["precision"]) == pytest.approx(5 / 6) and float(o["mmdirector"]["recall"]) == 1.0
    # first arm selections (see MMD): successes at 0.5 and 0.7 m, the failure at 1.0 m, one episode without
    mmd = [r for r in load_runs(sweep) if r.agent == "mmdirector" and r.start_area == "far"]
    first = metrics.first_arm_distances(mmd)
    assert sorted(first["success"]) == pytest.approx([0.5, 0.7]) and first["failure"] == pytest.approx([1.0])
    areas = [(r["agent"], r["start area"], r["runs"]) for r in _csv(os.path.join(out, "start_areas.csv"))]
    assert areas == [("modified", "near", "2"), ("modified", "mid", "2"), ("modified", "far", "1")]
    md = open(os.path.join(out, "report.md")).read()
    assert "truncated there: empty_flat_s0 (200); the budget is set by 8 runs" in md
    assert "(500)" not in md  # a later `mmdirector eval` row is no curve point
    flat = [r for r in load_runs(sweep) if r.agent == "flat"]
    curve = metrics.mean_curve(flat, metrics.common_budget(load_runs(sweep))[0])
    assert curve["steps"].max() == 100 and curve["mean"][-1] == pytest.approx(0.3)


def test_a_repeated_evaluation_step_counts_once_the_later_row(tmp_path):
    """Runs resumed before the trainer dropped a killed attempt's evaluations hold two rows for one
    step (four committed runs do, with equal values): the curve takes the later, the resumed run's."""
    fake_run(str(tmp_path), "r", "empty", "mmdirector", 0, curve=((0, 0.0), (50, 0.2), (50, 0.6), (100, 0.5)))
    steps, rates = metrics.seed_curve(load_runs(str(tmp_path))[0], 100)
    assert list(steps) == [0, 50, 100] and list(rates) == pytest.approx([0.0, 0.6, 0.5])


def test_curves_end_at_the_finished_runs_budget_with_points_there(tmp_path):
    """A run that has just begun does not cut the others' curves (it is left out until it gets
    there); a seed evaluated at 60 and 120 gets its point at the budget 100 interpolated."""
    root = str(tmp_path)
    fake_run(root, "a", "empty", "mmdirector", 0, curve=((0, 0.0), (50, 0.2), (100, 0.4)))
    fake_run(root, "b", "empty", "mmdirector", 1, curve=((0, 0.0), (60, 0.6), (120, 0.8)))
    os.remove(fake_run(root, "c", "empty", "mmdirector", 2, curve=((0, 0.0), (20, 0.5))) + "/final_eval.json")
    runs = load_runs(root)
    budget, note = metrics.common_budget(runs)
    assert budget == 100 and "left out, not there yet: c (20)" in note and "truncated there: b (120)" in note
    steps, rates = metrics.seed_curve(runs[1], budget)
    assert list(steps) == [0, 60, 100] and rates[-1] == pytest.approx(0.6 + 0.2 * 40 / 60)
    curve = metrics.mean_curve(runs, budget)
    assert curve["seeds"] == 2 and curve["mean"][-1] == pytest.approx((0.4 + 0.6 + 0.2 * 40 / 60) / 2)
    # none finished: the smallest budget of all (the curves so far)
    for name in ("a", "b"):
        os.remove(os.path.join(root, name, "final_eval.json"))
    assert metrics.common_budget(load_runs(root))[0] == 20


def test_a_seed_found_twice_counts_once(tmp_path):
    root = str(tmp_path)
    fake_run(root, "copy/empty_mmdirector_s0", "empty", "mmdirector", 0, curve=((0, 0.0), (50, 0.5)))
    fake_run(root, "sweep/empty_mmdirector_s0", "empty", "mmdirector", 0)  # the finished run, to 100
    fake_run(root, "sweep/empty_mmdirector_s1", "empty", "mmdirector", 1)
    runs, left_out = metrics.distinct_seeds(load_runs(root))
    assert [r.name for r in runs] == ["sweep/empty_mmdirector_s0", "sweep/empty_mmdirector_s1"]
    assert [(r.name, kept.name) for r, kept in left_out] == [("copy/empty_mmdirector_s0", "sweep/empty_mmdirector_s0")]
    write_report(ReportOptions(dir=root, out=str(tmp_path / "out"), maps=False))
    md = open(tmp_path / "out" / "report.md").read()
    assert "Left out: copy/empty_mmdirector_s0, the same environment, agent, start area and seed as " \
           "sweep/empty_mmdirector_s0" in md
    assert "steps (100, 50)" not in md  # the copy is gone, the seeds left agree
    table = {r["agent"]: r for r in _csv(str(tmp_path / "out" / "table2.csv"))}
    assert table["mmdirector"]["runs"] == "2"
    fake_run(root, "sweep/empty_mmdirector_s2", "empty", "mmdirector", 2, curve=((0, 0.0), (200, 0.5)))
    write_report(ReportOptions(dir=root, out=str(tmp_path / "out"), maps=False))
    assert "Note: the empty mmdirector runs (assisted recipe, far start) pooled as seeds differ in steps (100, 200)" in \
        open(tmp_path / "out" / "report.md").read()


def test_the_final_traces_read_are_those_final_eval_json_summarises(tmp_path):
    """A finished run trained on to a larger budget, killed between its new final traces and its
    new final_eval.json: the report keeps reading the evaluation the summary describes."""
    run = fake_run(str(tmp_path), "r", "empty", "mmdirector", 0, eps=MMD[0])
    write_trace(os.path.join(run, "eval_traces", "final_00000200.npz"), MMD[1])
    r = load_runs(str(tmp_path))[0]
    assert r.trace_file.endswith("final_00000100.npz") and len(r.trace["success"]) == len(MMD[0])
    os.remove(os.path.join(run, "final_eval.json"))  # unfinished: the newest final traces
    assert load_runs(str(tmp_path))[0].trace_file.endswith("final_00000200.npz")


def test_failure_kinds():
    e = lambda sel, reach: {"selected": np.array(sel), "reachable": np.array(reach, bool)}  # noqa: E731
    assert metrics.failure_kind(e([0, 1], [0, 1])) == "arm_failed"
    assert metrics.failure_kind(e([1, 0], [0, 1])) == "wrong_selection"
    assert metrics.failure_kind(e([0, 0], [0, 0])) == "base_failed"
    assert metrics.failure_kind(e([0, 0], [1, 0])) == "missed_selection"


def test_missing_sections_are_said_not_failed(tmp_path):
    fake_run(str(tmp_path), "empty_director_s0", "empty", "director", 0, rmap=False)
    os.makedirs(tmp_path / "empty_director_s1")  # unfinished: only its config
    with open(tmp_path / "empty_director_s1" / "config.json", "w") as f:
        json.dump({"env": "empty", "agent": "director", "seed": 1, "recipe": "assisted"}, f)
    assert main(["report", f"dir={tmp_path}", "maps=false"]) == 0
    md = open(tmp_path / "report" / "report.md").read()
    assert "No runs of the modified model" in md and "needs runs of mmdirector and explore" in md
    assert "Unfinished (curves only): empty_director_s1" in md
    assert os.path.exists(tmp_path / "report" / "arm_selections_empty.png")
    assert main(["report", f"dir={tmp_path / 'nothing'}"]) == 2


def test_failure_counts_script(tmp_path):
    """studies/tools/failure_counts.py (the package's analyses.failure_counts): the failure kinds, the held
    base after an arm stage and the stalled arm."""
    eps = [episode([0, 0, 1, 1, 1], [2, 1, .7, .7, .7], [0, 0, 1, 1, 1], True),   # ..AAA
           episode([0, 1, 0, 0], [2, .7, .7, .7], [0, 1, 1, 0], False),             # .Ab.
           episode([0, 0, 0], [2, 1, .7], [0, 0, 1], False),                         # ..b
           episode([1, 1, 0], [.7, .7, .7], [1, 1, 1], False)]                       # AAb
    other = tmp_path / "other.npz"
    write_trace(other, eps)
    fc = load_script("failure_counts")
    assert fc.counts(str(other)) == {"episodes": 4, "successes": 1, "arm_failed": 2, "missed_selection": 1}
    held = fc.counts(str(other), held=True)  # arm steps ARM_UP, base steps 0 (base_hold): .Ab. and AAb end held
    assert (held["arm_hold_share"], held["arm_stalled"], held["held_after_arm"]) == (0.0, 0, 2)
    from mmdirector.sim.actions import BASE_HOLD
    hold, fwd, arm = BASE_HOLD, 1, 10
    ep = lambda sel, act, success=False, collision=False: {"selected": np.array(sel), "action": np.array(act),
                                                           "success": success, "collision": collision}
    assert fc.held_after_arm(ep([0, 1, 1, 0, 0, 0], [fwd, arm, arm, hold, hold, hold])) == 3
    assert fc.held_after_arm(ep([0, 1, 0, 0], [fwd, arm, hold, fwd])) == 0  # moves again
    assert fc.held_after_arm(ep([0, 1, 0, 0], [fwd, arm, hold, hold], success=True)) == 0
    assert fc.held_after_arm(ep([0, 1, 0], [fwd, arm, hold], collision=True)) == 0
    assert fc.held_after_arm(ep([0, 0, 0], [fwd, hold, hold])) == 0  # never the arm
    assert fc.held_after_arm(ep([0, 1, 1], [fwd, arm, arm])) == 0  # ends in the arm stage
    from mmdirector.sim.actions import ARM_HOLD
    stall = ep([0] + [1] * 10, [fwd] + [arm] + [ARM_HOLD] * 9)  # 9 of 10 arm steps held
    assert fc.arm_stalled(stall)
    assert not fc.arm_stalled(dict(stall, success=True)) and not fc.arm_stalled(dict(stall, collision=True))
    assert not fc.arm_stalled(ep([0] + [1] * 10, [fwd] + [arm] * 2 + [ARM_HOLD] * 8))  # 8 of 10: not over 80 %
    assert not fc.arm_stalled(ep([0] + [1] * 9, [fwd] + [ARM_HOLD] * 9))  # fewer than 10 arm steps


def test_collision_counts_script(tmp_path, capsys):
    """studies/tools/collision_counts.py: collision steps split by the embodiment of their action, per
    part of the run's episodes in training order."""
    from mmdirector.sim import actions
    mod = load_script("collision_counts")
    arm = next(i for i in range(actions.NUM_ACTIONS) if actions.GROUP[i] != actions.BASE)
    fwd = actions.index_of("forward")
    os.makedirs(tmp_path / "episodes")
    for i, (acts, hits) in enumerate([([0, fwd, fwd, arm], [0, 1, 0, 1]), ([0, arm, arm], [0, 1, 1]),
                                      ([0, fwd], [0, 1]), ([0, fwd], [0, 0])]):
        np.savez(tmp_path / "episodes" / f"ep_{i:03d}.npz", action=np.eye(actions.NUM_ACTIONS)[acts],
                 collision=np.array(hits, np.float32))
    assert mod.main(str(tmp_path), 2) == [(1, 3), (1, 0)]
    assert "base action 2, with an arm action 3" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="no episodes"):
        mod.counts(str(tmp_path / "missing"))


def test_hold_subgoal_keeps_a_subgoal_for_hold_calls():
    """studies/tools/hold_subgoal.py: the wrapped choose_subgoal refreshes every `hold` calls and when the
    embodiment changes."""
    import torch
    mod = load_script("hold_subgoal")
    calls = []

    class Beh:
        def choose_subgoal(self, feat, mask, greedy):
            calls.append(len(calls))
            return None, torch.tensor([float(len(calls))])

    base, arm = torch.tensor([[1.0, 0.0]]), torch.tensor([[0.0, 1.0]])
    choose, reset = mod.held(Beh(), 3)
    got = [float(choose(None, m, True)[1]) for m in (base, base, base, base, arm, arm)]
    assert got == [1, 1, 1, 2, 3, 3]  # new at call 0 and 3, and at the switch to the arm
    reset()
    assert float(choose(None, arm, True)[1]) == 4


def test_wilson_interval_on_known_values():
    from mmdirector.experiments.metrics import wilson_interval
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)  # upper z^2/(n+z^2)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(37, 50) == pytest.approx((0.6045, 0.8413), abs=1e-4)
    lo, hi = wilson_interval(370, 500)  # ten times the episodes: about a third of the width
    assert 0.69 < lo < 0.70 and 0.77 < hi < 0.78
    assert all(v != v for v in wilson_interval(0, 0))  # nan without episodes


def test_paired_success_script(tmp_path):
    """studies/tools/paired_success.py: counts of the episodes only one run solved and the exact sign
    test on them; evaluations on other start poses are refused."""
    mod = load_script("paired_success")
    assert mod.sign_test(0, 0) == 1.0
    assert mod.sign_test(5, 0) == pytest.approx(2 / 32)          # all 5 one way: 2 * 0.5^5
    assert mod.sign_test(42, 18) == pytest.approx(0.0027, abs=1e-4)
    seeds = np.arange(6)
    np.savez(tmp_path / "a.npz", seed=seeds, success=np.array([1, 1, 1, 0, 0, 1]))
    np.savez(tmp_path / "b.npz", seed=seeds, success=np.array([1, 0, 0, 1, 0, 1]))
    np.savez(tmp_path / "c.npz", seed=seeds + 1, success=np.ones(6))
    out = mod.main(str(tmp_path / "a.npz"), str(tmp_path / "b.npz"))
    assert (out["episodes"], out["a_only"], out["b_only"]) == (6, 2, 1)
    assert out["success_a"] == pytest.approx(4 / 6) and out["sign_test_p"] == 1.0
    with pytest.raises(SystemExit, match="seeds differ"):
        mod.main(str(tmp_path / "a.npz"), str(tmp_path / "c.npz"))
    # a shorter evaluation on the first start poses: the longer one is cut to them
    np.savez(tmp_path / "d.npz", seed=seeds[:3], success=np.array([0, 0, 1]))
    out = mod.main(str(tmp_path / "a.npz"), str(tmp_path / "d.npz"))
    assert (out["episodes"], out["a_only"], out["b_only"], out["success_a"]) == (3, 2, 0, 1.0)
    with pytest.raises(SystemExit, match="seeds differ"):
        mod.main(str(tmp_path / "c.npz"), str(tmp_path / "d.npz"))


def test_arm_delay_wrapper():
    """studies/tools/arm_delay.py: the first D arm selections of each episode go to the base (the same
    posterior state decided again with the base mask), later ones and forced masks stand, and a
    new episode counts again from 0."""
    import types

    import torch
    from mmdirector.train.episodes import BASE_MASK
    mod = load_script("arm_delay")
    calls = []

    def decide(post, greedy, mask=None):  # a selector that always picks the arm
        calls.append((post, mask))
        chosen = np.array([0.0, 1.0]) if mask is None else mask[0].numpy()
        return int(np.argmax(chosen)), None, {"mask": chosen}

    agent = types.SimpleNamespace(observe=lambda obs, carry, first: {"t": obs}, decide=decide)
    mod.delay_arm(agent, 2)

    def step(t, first, mask=None):
        return int(np.argmax(agent.decide(agent.observe(t, None, first), True, mask)[2]["mask"]))
    assert [step(t, t == 0) for t in range(4)] == [0, 0, 1, 1]
    assert len(calls) == 6 and all(torch.equal(calls[i][1], BASE_MASK) for i in (1, 3))
    assert all(calls[i][0] is calls[i - 1][0] for i in (1, 3))  # decided again on the same state
    assert step(0, True) == 0  # reset at the episode's first step
    assert step(0, True, torch.tensor([[0.0, 1.0]])) == 1  # a forced mask stands


def test_base_progress_script(tmp_path):
    """studies/tools/base_progress.py: training episodes that met the task reward, and how close the
    base came to the goal in an evaluation's traces."""
    mod = load_script("base_progress")
    os.makedirs(tmp_path / "episodes")
    for i, rewards in enumerate([[0, 0, 0], [0, 0, 1], [0, 0.0, 0]]):
        np.savez(tmp_path / "episodes" / f"episode_{i:06d}.npz", reward=np.array(rewards, np.float32))
    assert mod.training_successes(str(tmp_path)) == {"training_episodes": 3, "with_task_reward": 1}
    np.savez(tmp_path / "t.npz", selected=np.zeros(5, int), goal_distance_2d=np.array([3.0, 2.0, 2.5, 3.2, 3.4]),
             reachable=np.array([0, 1, 0, 0, 0]), episode=np.array([0, 0, 0, 1, 1]),
             success=np.array([False, False]), collision=np.array([False, False]), length=np.array([3, 2]),
             base_pose=np.zeros((5, 3)))
    assert mod.distances(str(tmp_path / "t.npz")) == {"episodes": 2, "start_m": 3.1, "closest_m": 2.6,
                                                       "end_m": 2.95, "reached_reachable_pose": 1}
    with pytest.raises(SystemExit, match="no training episodes"):
        mod.training_successes(str(tmp_path / "missing"))


def test_metric_means_script_averages_the_last_steps(tmp_path):
    """studies/tools/metric_means.py: the mean of each key over the rows within --last env steps of the
    run's last row holding them all; rows without a key (evaluations) are left out; a run folder
    without metrics, or with none of the keys, names the file."""
    mod = load_script("metric_means")
    keys = ("a", "b")
    rows = [{"step": 0, "a": 100.0, "b": 0.0}, {"step": 5000, "a": 2.0, "b": 1.0},
            {"step": 8000, "a": 4.0, "b": 3.0}, {"step": 9000, "eval/success_rate": 1.0}]
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    m = mod.means(str(tmp_path), keys, last=5000)
    assert m == {"rows": 2, "steps": (5000, 8000), "a": 3.0, "b": 2.0}
    assert mod.means(str(tmp_path), keys, last=10000)["a"] == pytest.approx(106 / 3)
    with pytest.raises(ConfigError, match="no row holds all of a, c"):
        mod.means(str(tmp_path), ("a", "c"))
    with pytest.raises(ConfigError, match="missing/metrics.jsonl: no such file"):
        mod.means(str(tmp_path / "missing"))


def test_scripts_print_their_usage_on_bad_command_lines(tmp_path):
    """Every diagnostic script takes its command line from studies/tools/_args.py: --help, too few or too
    many arguments or an unknown option print its docstring and exit 2; a non-integer count names
    the argument."""
    scripts = os.path.join(os.path.dirname(__file__), "..", "studies", "tools")
    for name in sorted(os.listdir(scripts)):
        if name.endswith(".py") and name != "_args.py":
            with open(os.path.join(scripts, name)) as f:
                assert "arguments(__doc__" in f.read(), f"studies/tools/{name} does not use _args.py"

    def run(*args):
        return subprocess.run([sys.executable, os.path.join(scripts, args[0]), *args[1:]],
                              capture_output=True, text=True, timeout=60)
    for bad in (["--help"], [], ["a.npz"], ["a.npz", "b.npz", "c.npz"], ["a.npz", "b.npz", "--all"]):
        r = run("paired_success.py", *bad)
        assert r.returncode == 2 and "python studies/tools/paired_success.py A/" in r.stderr, (bad, r.stderr)
    metrics = tmp_path / "metrics.jsonl"
    metrics.write_text("")
    r = run("steps_per_second.py", str(metrics), "935", "many")
    assert r.returncode == 1 and "step: expected a whole number, got 'many'" in r.stderr
    r = run("failure_counts.py", "--hold", "a.npz")  # a flag the script does not take
    assert r.returncode == 2 and "unknown option '--hold'" in r.stderr


def test_near_misses_script_replays_a_failed_arm_stage(tmp_path):
    """studies/tools/near_misses.py: a failed episode replayed in the simulator from its start seed gives
    the hand distances the episode had (from the first arm action on); a successful one and one
    without an arm selection are left out; a trace whose start the seed does not give is refused."""
    from mmdirector.sim import actions as A
    from mmdirector.sim.env import MMDirectorEnv
    mod = load_script("near_misses")
    run = tmp_path / "run"
    os.makedirs(run / "eval_traces")
    (run / "config.json").write_text(json.dumps({"env": "empty", "start_area": "far"}))
    env = MMDirectorEnv("empty", start_area="far", mode="eval", render_mode=None)
    plan = [A.NAMES.index(n) for n in ("forward", "yaw_left", "arm_L0F-W0", "arm_L+F-W+", "arm_L0F-W-")]
    trace = {k: [] for k in ("episode", "selected", "action", "goal_distance_2d", "base_pose", "reachable")}
    hands = []
    for ep, seed in enumerate((11, 12)):
        env.reset(seed=seed)
        for a in (plan if ep == 0 else plan[:2]):  # episode 1 never selects the arm
            trace["episode"].append(ep)
            trace["selected"].append(int(A.GROUP[a]))
            trace["action"].append(a)
            trace["base_pose"].append(env.base_pose.copy())
            trace["goal_distance_2d"].append(float(np.linalg.norm(env.base_pose[:2] - env.goal[:2])))
            trace["reachable"].append(False)
            info = env.step(a)[4]
            if ep == 0:
                hands.append(info["ee_goal_distance"])
    env.close()
    arrays = {k: np.array(v) for k, v in trace.items()}
    path = run / "eval_traces" / "eval_00000010.npz"
    np.savez(path, **arrays, success=np.array([False, False]), collision=np.zeros(2, bool),
             length=np.array([5, 2]), seed=np.array([11, 12]))
    rows = mod.replay(str(path))
    assert [r["episode"] for r in rows] == [0]
    assert rows[0]["min_hand"] == pytest.approx(min(hands[2:]))
    assert rows[0]["arm"] == ["arm_L0F-W0", "arm_L+F-W+", "arm_L0F-W-"] and rows[0]["arm_steps"] == 3
    assert rows[0]["distance"] == pytest.approx(arrays["goal_distance_2d"][2])
    assert sum(n for _, _, n in mod.binned(rows)) == 1
    # two base steps from the far start area: no arm path from where the hand came closest
    assert rows[0]["left"] is None and rows[0]["left_plan"] == [] and rows[0]["plan"] is None
    won = tmp_path / "won.npz"  # the arm first selected at step 1 of 4 and at step 0 of 2; episode 2 never
    np.savez(won, episode=np.array([0, 0, 0, 0, 1, 1, 2]), selected=np.array([0, 1, 1, 1, 1, 1, 0]),
             success=np.array([True, True, True]), collision=np.zeros(3, bool), length=np.array([4, 2, 1]),
             goal_distance_2d=np.zeros(7), base_pose=np.zeros((7, 3)))
    assert mod.successful_arm_stages(mod.load(str(won))) == [3, 2]
    np.savez(path, **arrays, success=np.array([False, False]), collision=np.zeros(2, bool),
             length=np.array([5, 2]), seed=np.array([99, 12]))
    with pytest.raises(SystemExit, match="episode 0 starts at"):
        mod.replay(str(path))
    np.savez(path, **arrays, success=np.array([False, False]), collision=np.zeros(2, bool), length=np.array([5, 2]))
    with pytest.raises(SystemExit, match="no start seeds"):
        mod.replay(str(path))


def test_the_report_runs_without_importing_torch():
    """`mmdirector report` reads numpy traces only; importing torch would cost it seconds per
    report (most of a small report's time on 2 cores)."""
    code = "import sys, mmdirector.experiments.report; assert 'torch' not in sys.modules, 'torch imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_recipes_are_reported_apart(tmp_path):
    """Runs of two recipes (and an old folder without recipe=, inferred from its behavior.json)
    are different experiments: each recipe gets its own sections and folder, Table II at the top
    holds every recipe's rows, and the paper recipe's section lists the (ours) choices it makes."""
    root = str(tmp_path)
    fake_run(root, "empty_mmdirector_assisted_s0", "empty", "mmdirector", 0)
    fake_run(root, "empty_mmdirector_paper_s0", "empty", "mmdirector", 0, recipe="paper")
    old = fake_run(root, "old_director_s0", "empty", "director", 0, recipe=None)  # before recipe=: no imitation
    with open(os.path.join(old, "behavior.json"), "w") as f:
        json.dump({"worker_imitation": 0.0, "mu_predefined": 0.25}, f)
    sections = write_report(ReportOptions(dir=root, maps=False))
    out = os.path.join(root, "report")
    rows = _csv(os.path.join(out, "table2.csv"))
    assert sorted((r["agent"], r["recipe"]) for r in rows) == [("director", "paper"), ("mmdirector", "assisted"),
                                                                ("mmdirector", "paper")]
    for recipe in ("paper", "assisted"):
        assert os.path.isfile(os.path.join(out, f"recipe_{recipe}", "table2.csv"))
        assert os.path.isfile(os.path.join(out, f"recipe_{recipe}", "success_empty.png"))
    runs = {r["run"]: r["recipe"] for r in _csv(os.path.join(out, "runs.csv"))}
    assert runs == {"empty_mmdirector_assisted_s0": "assisted", "empty_mmdirector_paper_s0": "paper",
                    "old_director_s0": "paper"}
    paper_section = next(s for s in sections if s.title.startswith("Recipe: paper"))
    ours = {row[0]: row[1] for row in paper_section.tables[0].rows}
    # the old folder's behavior.json lacks selector_actor: BehaviorConfig's (ours) default stands for it;
    # the new paper run, at the paper's actor, makes no choice there
    assert ours["mu_predefined"] == "0.25, 0.3" and ours["selector_actor"] == '"boltzmann"'
    assert "arm_latch" not in ours
    page = open(os.path.join(out, "index.html")).read()
    assert all(os.path.exists(os.path.join(out, i)) for i in re.findall(r'<img src="([^"]+)"', page))


def test_nan_is_written_null_and_both_read_as_nan(tmp_path):
    """JSON has no NaN: write_json, eval rows and metrics.jsonl write null; readers take null and
    the bare NaN of files written before alike."""
    import math
    from mmdirector import config
    from mmdirector.logger import Logger, read_metrics
    config.write_json(str(tmp_path / "a.json"), {"x": float("nan"), "ci": (0.1, float("inf")), "n": np.float32(1.5)},
                      default=float)
    text = (tmp_path / "a.json").read_text()
    assert "NaN" not in text and "Infinity" not in text and json.loads(text) == {"x": None, "ci": [0.1, None], "n": 1.5}
    assert config.dumps({"x": np.float64("nan")}) == '{"x": null}'
    logger = Logger(str(tmp_path), tensorboard=False)
    logger.log(3, {"a": float("nan"), "b": 1.0})
    assert '"a": null' in (tmp_path / "metrics.jsonl").read_text() and ": NaN" not in (tmp_path / "metrics.jsonl").read_text()
    assert math.isnan(read_metrics(str(tmp_path / "metrics.jsonl"))[0]["a"])
    run = fake_run(str(tmp_path / "sweep"), "r", "empty", "mmdirector", 0)
    with open(os.path.join(run, "eval.jsonl"), "a") as f:  # a row as train writes it now, one as before
        f.write('{"env_steps": 100, "tag": "eval", "episodes": 1, "success_rate": 1.0, "oracle_recall": null}\n')
        f.write('{"env_steps": 100, "tag": "eval", "episodes": 1, "success_rate": 1.0, "oracle_recall": NaN}\n')
    with open(os.path.join(run, "final_eval.json"), "w") as f:
        f.write('{"env_steps": 100, "success_rate": 1.0, "precision": null, "success_ci95": [0.2, null]}')
    (r,) = load_runs(str(tmp_path / "sweep"))
    assert [math.isnan(row["oracle_recall"]) for row in r.evals[-2:]] == [True, True]
    assert math.isnan(r.final["precision"]) and math.isnan(r.final["success_ci95"][1])


def test_the_report_lists_what_it_skipped_or_read_in_part(tmp_path, capsys):
    """An unreadable config.json, unreadable eval.jsonl lines and a corrupt final_eval.json are
    named, with why, in the output and in the Runs section (not dropped, nor shown "unfinished")."""
    root = tmp_path / "sweep"
    for seed in range(4):
        fake_run(str(root), f"r{seed}", "empty", "mmdirector", seed)
    (root / "r1" / "config.json").write_text('{"env": "empty", "agent"')
    with open(root / "r2" / "eval.jsonl", "a") as f:
        f.write('{"env_steps": 1\nnot json\n')
    (root / "r3" / "final_eval.json").write_text("{")
    write_report(ReportOptions(dir=str(root), maps=False))
    out = capsys.readouterr().out
    assert "report: skipped r1: config.json unreadable (JSONDecodeError" in out
    assert "report: partly read r2: eval.jsonl: 2 unreadable lines left out (lines 5, 6)" in out
    assert "report: partly read r3: final_eval.json is corrupt (JSONDecodeError" in out
    page = (root / "report" / "report.md").read_text()
    assert "4 run folders below" in page and "Skipped (not read at all): 1" in page
    assert "Skipped: r1: config.json unreadable" in page and "Partly read: r2: eval.jsonl: 2 unreadable lines" in page
    assert "With a corrupt final_eval.json (curves only): r3" in page and "corrupt final_eval.json |" in page
    assert "Unfinished" not in page
    assert "Partly read: r3" in (root / "report" / "index.html").read_text()


def test_analyze_paired_and_failures_commands(tmp_path, capsys):
    """`mmdirector analyze paired` and `analyze failures` on traces with known numbers: the same as
    the scripts, one JSON line each, and a one-line error for a file that is not a traces file."""
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    write_trace(a, [episode([0, 1], [1.0, 0.5], [0, 1], True), episode([0, 0], [2.0, 2.0], [0, 0], False),
                    episode([1, 1], [2.0, 1.0], [0, 0], False)])
    write_trace(b, [episode([0, 0], [1.0, 0.9], [0, 0], False), episode([0, 1], [1.0, 0.5], [0, 1], True),
                    episode([0, 1], [1.0, 0.5], [0, 1], True)])
    capsys.readouterr()
    assert main(["analyze", "paired", f"a={a}", f"b={b}"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (out["episodes"], out["a_only"], out["b_only"]) == (3, 1, 2) and out["sign_test_p"] == 1.0
    assert main(["analyze", "failures", f"traces={a}", "held=true"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (out["episodes"], out["successes"], out["base_failed"], out["wrong_selection"]) == (3, 1, 1, 1)
    (tmp_path / "bad.npz").write_text("not a traces file")
    assert main(["analyze", "paired", f"a={tmp_path / 'bad.npz'}", f"b={b}"]) == 2
    assert "option 'a'" in capsys.readouterr().err
    assert main(["analyze", "failures"]) == 2
