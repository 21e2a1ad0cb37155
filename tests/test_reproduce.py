"""`mmdirector reproduce`: the declared grid, its sweep, and results/paper/ from the runs."""
import json
import os

import pytest

from mmdirector.cli import main
from mmdirector.config import ConfigError
from mmdirector.experiments import reproduce
from test_report import MMD, episode, fake_run


def test_the_grid_is_the_papers_comparison_and_a_part_of_it_is_a_sweep():
    g = reproduce.GRID
    assert set(g["agents"]) == {"mmdirector", "director", "dreamerv2"} and set(g["recipes"]) == {"paper", "assisted"}
    assert len(g["envs"]) == 4 and len(g["seeds"]) == 3
    opts = reproduce.ReproduceOptions(envs=("empty",), seeds=(0,), recipes=("paper",), runs="/x/rep")
    from mmdirector.experiments.sweep import plan
    runs, demos = plan(reproduce.sweep_options(opts))
    assert [r["name"] for r in runs] == ["empty_mmdirector_paper_s0", "empty_director_paper_s0", "empty_dreamerv2_paper_s0"]
    assert all(r["options"].steps == g["steps"] and r["options"].recipe == "paper" for r in runs) and list(demos) == ["empty"]
    with pytest.raises(ConfigError, match="'agents': flat not in the declared grid"):
        reproduce.ReproduceOptions(agents=("flat",)).validate()
    assert main(["reproduce", "envs=kitchen"]) == 2


def test_collect_writes_the_cells_and_tables(tmp_path, capsys):
    runs = tmp_path / "runs"
    for seed in (0, 1):
        fake_run(str(runs), f"empty_mmdirector_paper_s{seed}", "empty", "mmdirector", seed, eps=MMD[seed], recipe="paper")
    fake_run(str(runs), "empty_director_assisted_s0", "empty", "director", 0,
             eps=[episode([1, 1, 0], [2.5, 2.0, 1.0], [0, 0, 0], False)])
    (runs / "empty_mmdirector_paper_s0" / "run.json").write_text(json.dumps(  # started, then resumed on other code
        {"format": 2, "code": [{"version": "abc1234", "time": "t0"}, {"version": "def5678", "time": "t1"}]}))
    out = tmp_path / "paper"
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}"]) == 0
    assert "2 of 24 cells filled" in capsys.readouterr().out  # cells, not runs: two seeds fill one cell
    info = json.load(open(out / "cells.json"))
    filled = {(c["env"], c["agent"], c["recipe"]): c["seeds"] for c in info["cells"] if c["seeds"]}
    assert filled == {("empty", "mmdirector", "paper"): [0, 1], ("empty", "director", "assisted"): [0]}
    assert info["filled_cells"] == 2 and len(info["cells"]) == 24 and info["code_version"]
    for name in ("table2.md", "table2.csv", "runs.csv", "cells.md", "paper_success_empty.png", "assisted_success_empty.png"):
        assert os.path.getsize(out / name) > 0, name
    cells_md = open(out / "cells.md").read()
    assert "| empty | mmdirector | paper | 0, 1 | 100 | abc1234, def5678, unrecorded |" in cells_md  # s1 has no run.json
    assert "| empty | director | assisted | 0 | 100 | unrecorded |" in cells_md
    assert sorted(os.listdir(out)) == sorted(["cells.json", "cells.md", "summary.md", "table2.md", "table2.csv", "runs.csv",
                                              "paper_success_empty.png", "assisted_success_empty.png", "runs"])
    assert main(["reproduce", "collect=true", f"runs={tmp_path / 'none'}", f"results={tmp_path / 'fresh'}"]) == 2
    assert "no run folders below" in capsys.readouterr().err


def test_collect_keeps_each_runs_small_files_and_rebuilds_from_them_alone(tmp_path, monkeypatch):
    """results/paper/runs/ holds what the report reads of every run: a new machine with no runs
    folder rebuilds the same results from it, and a run collected later adds to it (a run of the
    same name replaces its copy)."""
    runs, out = tmp_path / "runs", tmp_path / "paper"
    fake_run(str(runs), "empty_mmdirector_paper_s0", "empty", "mmdirector", 0, eps=MMD[0], recipe="paper")
    sel = runs / "empty_mmdirector_paper_s0" / "analysis" / "selection"
    sel.mkdir(parents=True)
    (sel / "selection.json").write_text(json.dumps({"scores": {"vs_path_reachable": {"precision": 0.8, "recall": 0.5}}}))
    # the fake run has no checkpoint to match its selection.json against: take it as it is
    monkeypatch.setattr("mmdirector.experiments.selection.reusable",
                        lambda run, opts: (json.load(open(os.path.join(run, "analysis", "selection", "selection.json"))),
                                           "checkpoint"))
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}"]) == 0
    monkeypatch.undo()
    kept = out / "runs" / "empty_mmdirector_paper_s0"
    assert (kept / "final_eval.json").exists() and (kept / "analysis" / "selection" / "selection.json").exists()
    assert not (kept / "metrics.jsonl").exists() and not list(kept.glob("*.png"))
    first = {n: (out / n).read_text() for n in ("table2.csv", "runs.csv", "summary.md")}
    assert "0.800 / 0.500 (1)" in first["summary.md"]
    import shutil
    shutil.rmtree(runs)  # a new machine: the runs are gone, the repository's results/paper/ is not
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}"]) == 0
    assert {n: (out / n).read_text() for n in first} == first
    fake_run(str(runs), "empty_director_paper_s1", "empty", "director", 1,
             eps=[episode([1, 1, 0], [2.5, 2.0, 1.0], [0, 0, 0], False)], recipe="paper")
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}"]) == 0
    info = json.load(open(out / "cells.json"))
    filled = {(c["agent"], c["recipe"]): c["seeds"] for c in info["cells"] if c["seeds"]}
    assert filled == {("mmdirector", "paper"): [0], ("director", "paper"): [1]}
    assert info["selection_runs"] == ["empty_mmdirector_paper_s0"]
    assert sorted(os.listdir(out / "runs")) == ["empty_director_paper_s1", "empty_mmdirector_paper_s0"]
    os.remove(runs / "empty_director_paper_s1" / "final_eval.json")  # a rerun that did not finish
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}"]) == 0
    assert (out / "runs" / "empty_director_paper_s1" / "final_eval.json").exists()
    filled = {(c["agent"], c["recipe"]): c["seeds"] for c in json.load(open(out / "cells.json"))["cells"] if c["seeds"]}
    assert filled == {("mmdirector", "paper"): [0], ("director", "paper"): [1]}


def test_the_summary_goes_into_a_readme_between_its_markers(tmp_path, capsys):
    runs = tmp_path / "runs"
    for seed in (0, 1):
        fake_run(str(runs), f"empty_mmdirector_paper_s{seed}", "empty", "mmdirector", seed, eps=MMD[seed], recipe="paper")
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n{reproduce.README_BEGIN}\nold table\n{reproduce.README_END}\n\nafter\n")
    out = tmp_path / "paper"
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}", f"readme={readme}"]) == 0
    block = (out / "summary.md").read_text()
    rows = [line for line in block.splitlines() if line.startswith("| empty")]
    # 4 trajectories, 2 successes; 3 select the arm, near shares 1, 1/2, 1/2 (pooled 4 of 6), first
    # arms at 2/4, 3/5, 1/4 of the trajectory; no analysis at fixed poses yet
    assert rows == ["| empty | mmdirector | paper | 2 | 100 | unrecorded | fp32 | 0.500 | 3 / 4 | 0.667 | 0.667 | 0.450 | – / – (0) |"]
    text = readme.read_text()
    assert text == f"# title\n\n{reproduce.README_BEGIN}\n{block}{reproduce.README_END}\n\nafter\n"
    from mmdirector.experiments.runs import load_runs
    loaded = load_runs(str(runs))
    scores = {r.folder: {"scores": {"vs_path_reachable": {"precision": p, "recall": q}}}
              for r, (p, q) in zip(sorted(loaded, key=lambda r: r.seed), [(0.8, 0.5), (0.6, None)])}
    table2 = [{"env": "empty", "agent": "mmdirector", "recipe": "paper", "success_rate": "0.5", "trajectories": "4",
               "first_arm_trajectories": "3", "arm_near_mean": "", "arm_near_share": "0.25", "first_arm_ratio": "0.5"}]
    line = reproduce.summary(reproduce.cells(loaded), table2, scores, loaded).splitlines()[2]
    assert line == "| empty | mmdirector | paper | 2 | 100 | unrecorded | fp32 | 0.500 | 3 / 4 | – | 0.250 | 0.500 | 0.700 / 0.500 (2) |"
    for amp, word in ((True, "bf16"), ("true", "bf16"), ("false", "fp32")):  # older folders hold a JSON bool
        (runs / "empty_mmdirector_paper_s0" / "worldmodel.json").write_text(json.dumps({"amp": amp}))
        assert reproduce.run_arithmetic(str(runs / "empty_mmdirector_paper_s0")) == word
    readme.write_text("no markers\n")
    assert main(["reproduce", "collect=true", f"runs={runs}", f"results={out}", f"readme={readme}"]) == 2
    assert "needs one line" in capsys.readouterr().err


def test_the_readme_shows_the_canonical_summary():
    """The README's results table is results/paper/summary.md, as `mmdirector reproduce
    collect=true readme=README.md` wrote it (a hand edit of either is caught)."""
    root = os.path.join(os.path.dirname(__file__), "..")
    text = open(os.path.join(root, "README.md")).read()
    block = text.split(reproduce.README_BEGIN)[1].split(reproduce.README_END)[0]
    assert block == "\n" + open(os.path.join(root, "results", "paper", "summary.md")).read()


def test_a_run_finished_in_the_archive_is_not_trained_again(tmp_path, capsys):
    """A new machine has no runs folder, but results/paper/runs/ keeps the finished runs: the sweep
    plans only the cells' other runs, and a copy made with other options is an error, not a skip."""
    from dataclasses import replace
    from mmdirector import config as cfg
    from mmdirector.experiments.sweep import plan
    results = tmp_path / "paper"
    opts = reproduce.ReproduceOptions(envs=("empty",), seeds=(0,), recipes=("paper",), runs=str(tmp_path / "runs"),
                                      results=str(results))
    run = next(r for r in plan(reproduce.sweep_options(opts))[0] if r["agent"] == "director")
    kept = results / "runs" / run["name"]
    kept.mkdir(parents=True)
    cfg.save_json(run["options"], str(kept / "config.json"))
    (kept / "final_eval.json").write_text(json.dumps({"env_steps": reproduce.GRID["steps"]}))
    assert reproduce.reproduce_command(replace(opts, dry_run=True)) == 0
    out = capsys.readouterr().out
    assert "1 of the runs finished already" in out and "2 to run" in out
    planned = [line.split(":")[0].strip() for line in out.splitlines() if line.startswith("  empty_")]
    assert planned == ["empty_mmdirector_paper_s0", "empty_dreamerv2_paper_s0"]
    cfg.save_json(replace(run["options"], seed=5), str(kept / "config.json"))
    with pytest.raises(ConfigError, match="other options"):
        reproduce.reproduce_command(replace(opts, dry_run=True))
