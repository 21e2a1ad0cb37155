"""`mmdirector analyze selection`: the scoring against known answers, the agent's P(arm) as its
episodes see it, and the command on a tiny run (files, counts, several runs)."""
import csv
import json
import os
import shutil

import numpy as np
import pytest
import torch

from mmdirector.cli import main
from mmdirector.config import ConfigError
from mmdirector.experiments import selection
from mmdirector.experiments.metrics import agreement, distance_curve, oracle_agreement
from mmdirector.sim import actions

TINY = dict(env="empty", preset="tiny", demo_episodes=2, pretrain_updates=3, steps=0, eval_length=15,
            eval_episodes=1, final_eval_episodes=1, stage_goal_every=2, log_every=1, tensorboard=False, threads=1,
            figures=False)
SMALL = ["episodes=1", "starts=1", "yaws=0"]  # one expert and one straight path


def fake_path(kind, i, distance, path_reachable, reachable=None):
    distance = np.asarray(distance, float)
    n = len(distance)
    poses = np.stack([-distance, np.zeros(n), np.zeros(n)], -1)
    pr = np.asarray(path_reachable, bool)
    return selection.Path(kind, i, poses, np.r_[-1, np.ones(n - 1, int)], None, distance,
                          pr if reachable is None else np.asarray(reachable, bool), pr)


PATHS = [fake_path("expert", 0, [2.0, 1.5, 1.0, 0.7, 0.6], [0, 0, 0, 1, 1], [0, 0, 0, 1, 1]),
         fake_path("straight", 0, [1.2, 0.9, 0.75, 0.5], [0, 0, 0, 1], [0, 0, 1, 1]),
         fake_path("straight", 1, [1.0, 0.85], [0, 0])]


def test_scores_of_known_policies():
    # the oracle itself: every arm choice reachable, every reachable pose chosen
    rows, s = selection.score_paths(PATHS, lambda path: path.path_reachable.astype(float))
    assert len(rows) == s["poses"] == 11 and s["paths"] == {"expert": 1, "straight": 2}
    assert s["vs_path_reachable"]["precision"] == s["vs_path_reachable"]["recall"] == 1.0
    assert s["vs_reachable"]["precision"] == 1.0 and s["vs_reachable"]["recall"] == 3 / 4  # one reachable pose missed
    assert s["arm_beyond_near"] == 0 and s["arm_beyond_near_share"] == 0.0
    # always the arm: precision is the base rate, recall 1; the share beyond 0.8 m is that of the poses
    rows, s = selection.score_paths(PATHS, lambda path: np.ones(len(path.poses)))
    base_rate = 3 / 11
    assert s["path_reachable_rate"] == pytest.approx(base_rate)
    assert s["vs_path_reachable"]["precision"] == pytest.approx(base_rate) and s["vs_path_reachable"]["recall"] == 1.0
    far = sum(d >= 0.8 for p in PATHS for d in p.distance)
    assert s["arm_beyond_near"] == far and s["arm_beyond_near_share"] == pytest.approx(far / 11)
    assert s["by_kind"]["expert"]["vs_path_reachable"]["precision"] == pytest.approx(2 / 5)
    # never the arm: nothing to be precise about, nothing recalled
    _, s = selection.score_paths(PATHS, lambda path: (np.full(len(path.poses), 0.4), np.zeros(len(path.poses), bool)),
                                 width=0.5)
    assert np.isnan(s["vs_path_reachable"]["precision"]) and s["vs_path_reachable"]["recall"] == 0.0
    assert s["mean_p_arm"] == pytest.approx(0.4)
    # the curve: 0.5 m bins from 0, empty ones left out
    c = s["curve"]
    assert c["lo"] == [0.5, 1.0, 1.5, 2.0] and c["decisions"] == [6, 3, 1, 1] and sum(c["decisions"]) == 11
    assert c["path_reachable"][0] == pytest.approx(3 / 6) and c["p_arm"] == pytest.approx([0.4] * 4)
    # predictive reachability's own verdict, scored beside the policy's: imagined rollouts that are
    # reachable exactly at the oracle's poses score P = R = 1; the arm where the share beats 1/3
    _, s = selection.score_paths(PATHS, lambda path: (np.zeros(len(path.poses)), None,
                                                        {"imagined_reachable": path.path_reachable * 0.5}))
    assert s["imagined"]["poses"] == 11 and s["imagined"]["vs_path_reachable"]["precision"] == 1.0
    assert s["imagined"]["vs_path_reachable"]["recall"] == 1.0 and s["imagined"]["mean"] == pytest.approx(0.5 * 3 / 11)
    _, s = selection.score_paths(PATHS, lambda path: (np.zeros(len(path.poses)), None,
                                                        {"imagined_reachable": np.full(len(path.poses), 0.3)}))
    assert s["imagined"]["vs_path_reachable"]["arm_selections"] == 0  # 0.3: below the base's value
    assert s["critic"]["poses"] == 0  # a policy without a critic
    # the critic's verdict: the arm where q(s, arm) > q(s, base)
    _, s = selection.score_paths(PATHS, lambda path: (np.zeros(len(path.poses)), None, {
        "q_base": np.zeros(len(path.poses)), "q_arm": np.where(path.path_reachable, 0.1, -1.0)}))
    assert s["critic"]["vs_path_reachable"]["precision"] == s["critic"]["vs_path_reachable"]["recall"] == 1.0
    with pytest.raises(ValueError, match="2 answers for 5 poses"):
        selection.score_paths(PATHS, lambda path: np.ones(2))


def test_curve_width():
    c = distance_curve([0.05, 0.15, 0.16, 0.31, 0.7], {"x": [1, 0, 1, 1, 0]}, width=0.1)
    assert c["lo"] == [0.0, 0.1, 0.3, 0.7] and c["decisions"] == [1, 2, 1, 1] and c["x"] == [1.0, 0.5, 1.0, 0.0]


def test_agreement_is_the_report_and_eval_scoring():
    a = agreement([1, 1, 0, 0, 1], [1, 0, 1, 0, 1])
    assert (a["both"], a["arm_selections"], a["reachable"]) == (2, 3, 3)
    assert a["precision"] == a["recall"] == pytest.approx(2 / 3)
    e = agreement([], [])
    assert e["decisions"] == 0 and np.isnan(e["precision"]) and np.isnan(e["recall"])
    empty = oracle_agreement([])
    assert empty["decisions"] == 0 and np.isnan(empty["precision"])


def test_evaluations_score_with_the_same_agreement():
    """train/episodes.py selection_metrics: the oracle precision and recall of the eval traces are
    metrics.agreement's on the episodes' decisions."""
    from types import SimpleNamespace
    from mmdirector.train.episodes import selection_metrics
    poses = [np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.array([[3.0, 0, 0], [4, 0, 0]])]
    selected = [np.array([1, 0, 1]), np.array([1, 1])]
    eps = [{"success": i == 0, "collision": False, "length": len(p),
            "trace": {"base_pose": p, "selected": sel, "goal_distance_2d": p[:, 0]}}
           for i, (p, sel) in enumerate(zip(poses, selected))]
    env = SimpleNamespace(unwrapped=SimpleNamespace(reachable_many=lambda p: np.asarray(p)[:, 0] >= 2))
    m = selection_metrics(eps, env)
    a = agreement(np.concatenate(selected) == 1, np.concatenate(poses)[:, 0] >= 2)
    assert (m["oracle_precision"], m["oracle_recall"], m["reachable_decisions"]) == (a["precision"], a["recall"], 3)
    assert a["precision"] == 3 / 4 and a["recall"] == 1.0 and eps[1]["trace"]["reachable"].tolist() == [True, True]


def test_arm_mass_without_selector():
    """Director: P(arm) is the worker's mass on the arm's actions, the greedy choice its mode's group
    (the same action Hierarchy.choose_action takes)."""
    from mmdirector.agent import Agent
    from mmdirector.train.options import TrainOptions, resolve_behavior
    from mmdirector.worldmodel.presets import resolve
    opts = TrainOptions(agent="director", preset="tiny")
    agent = Agent(resolve("tiny", opts.wm), resolve_behavior(opts), 0)
    state = agent.wm.rssm.initial(1)
    p, greedy = selection.arm_choice(agent, state)
    arms = int(actions.MASKS[actions.ARM].sum())
    assert p == pytest.approx(arms / actions.NUM_ACTIONS) and not greedy  # a new worker is uniform; its mode base_hold
    torch.manual_seed(0)
    for part in agent.beh.worker.parts if hasattr(agent.beh.worker, "parts") else [agent.beh.worker]:
        torch.nn.init.normal_(part.actor.out.weight, std=0.3)
    for _ in range(5):
        state = {k: v + torch.randn_like(v) if k == "deter" else v for k, v in state.items()}
        p, greedy = selection.arm_choice(agent, state)
        feat = agent.wm.rssm.feat(state).float()
        mask = torch.ones(1, 2)
        _, subgoal = agent.beh.choose_subgoal(feat, mask, True)
        index = int(agent.beh.choose_action(feat, subgoal, mask, 0.0, True).argmax())
        assert greedy == (actions.GROUP[index] == actions.ARM) and 0.0 < p < 1.0


# ------------------------------------------------------------------------------ on a tiny run
@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("selection")


def _tiny_run(root, name, agent):
    """A tiny run of agent in root/name, trained on the demos in root/demos (made by the first)."""
    from mmdirector.train import loop
    from mmdirector.train.options import TrainOptions
    run = os.path.join(root, name)
    loop.Trainer(TrainOptions(**TINY, agent=agent, run=run, demos=os.path.join(root, "demos"))).train()
    return run


@pytest.fixture(scope="module")
def run(root):
    return _tiny_run(root, "run", "mmdirector")


def test_loads_the_agent_eval_loads(run):
    from mmdirector.train import loop
    agent, env, opts, counters = selection.load_agent(run)
    tr = loop.trainer_on_copy(run)
    assert agent.beh_cfg == tr.beh_cfg and agent.wm.cfg == tr.agent.wm.cfg and counters == tr.counters
    for mine, theirs in ((agent.wm, tr.agent.wm), (agent.beh, tr.agent.beh)):
        a, b = mine.state_dict(), theirs.state_dict()
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert env.max_steps == tr.eval_env.max_steps and env.num_rays == tr.eval_env.num_rays
    env.close()


def test_filters_paths_as_the_episode_does(run):
    """A path made of an evaluation episode's own poses, observations and actions gets exactly the
    P(arm) the selector had at each of its decisions."""
    from mmdirector.train.episodes import forked_rng, run_episode
    agent, env, _, _ = selection.load_agent(run)
    torch.manual_seed(0)  # a selector whose P(arm) varies with the state (a tiny run's is still about uniform)
    torch.nn.init.normal_(agent.beh.selector.actor.out.weight, std=0.5)
    seen = []
    probe = selection.Path("straight", 3, np.zeros((0, 3)), None, None, None, None, None)
    with forked_rng(agent.device):
        torch.manual_seed(selection.path_seed(7, probe))
        ep = run_episode(env, agent, 10_000_000, greedy=True,
                         on_step=lambda t, carry, out, info: seen.append(selection.arm_choice(agent, carry[0])))
    trace, n = ep["trace"], len(ep["trace"]["action"])
    obs = [{k: s[k] for k in ("image", "depth", "proprio")} for s in ep["steps"][:n]]
    path = selection.Path("straight", 3, trace["base_pose"], np.r_[-1, trace["action"][:-1]], obs, None, None, None)
    p, greedy, extra = selection.agent_policy(agent, 7)(path)
    assert np.isnan(extra["imagined_reachable"]).all()  # no imagined rollouts asked for
    assert extra["q_arm"].shape == p.shape and np.isfinite(extra["q_arm"]).all()  # the selector's critic
    assert n > 2 and len(set(p.tolist())) > 2
    assert p.tolist() == [s[0] for s in seen] and greedy.tolist() == [s[1] for s in seen]
    # the same path with other posterior draws gets other answers: the draws are the episode's
    other, _, _ = selection.agent_policy(agent, 8)(path)
    # imagined arm rollouts at every pose: a share of reachable ones, and the same selector answers
    # (the rollouts draw from a stream of their own)
    p2, _, extra = selection.agent_policy(agent, 7, imagined=3)(path)
    imagined = extra["imagined_reachable"]
    assert p2.tolist() == p.tolist() and imagined.shape == p.shape and set(np.round(imagined * 3)) <= {0, 1, 2, 3}
    assert other.tolist() != p.tolist()
    env.close()


def test_analyze_selection_command(run, tmp_path, capsys):
    out = os.path.join(run, "analysis", "selection")
    assert main(["analyze", "selection", f"run={run}", *SMALL]) == 0
    for name in selection.OUTPUTS:
        assert os.path.exists(os.path.join(out, name)), name
    result = json.load(open(os.path.join(out, "selection.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "selection.csv"))))
    s = result["scores"]
    assert list(rows[0]) == list(selection.CSV_COLUMNS) and s["poses"] == len(rows) > 0
    assert s["paths"] == {"expert": 1, "straight": 1} and {r["kind"] for r in rows} == {"expert", "straight"}
    assert s["arm_choices"] == sum(int(r["arm"]) for r in rows)
    assert s["imagined"]["poses"] == len(rows) and all(0.0 <= float(r["imagined_reachable"]) <= 1.0 for r in rows)
    assert s["vs_path_reachable"]["reachable"] == sum(int(r["path_reachable"]) for r in rows) > 0
    assert s["vs_reachable"]["reachable"] == sum(int(r["reachable"]) for r in rows)
    assert sum(s["curve"]["decisions"]) == len(rows) and result["options"]["episodes"] == 1
    assert result["agent"] == "mmdirector" and result["selector"] is True and result["env_steps"] == 0
    # the expert path is the base stage of a held-out demo: it ends with the arm stowed at the hand-over pose,
    # and starts elsewhere than the training demos
    expert = [r for r in rows if r["kind"] == "expert"]
    assert int(expert[-1]["path_reachable"]) == 1 and int(expert[0]["path_reachable"]) == 0
    demos = os.path.join(os.path.dirname(run), "demos")
    starts = [np.load(os.path.join(demos, f))["priv_base_pose"][0] for f in sorted(os.listdir(demos))
              if f.endswith(".npz")]
    assert starts and all(np.abs(st[:2] - [float(expert[0]["x"]), float(expert[0]["y"])]).max() > 1e-3 for st in starts)
    # several runs: one figure and one table; the analysis above is reused (the same paths and checkpoint),
    # the Director run (no selector: the worker's arm mass) analysed on the same paths
    director = _tiny_run(os.path.dirname(run), "director", "director")
    combined = str(tmp_path / "combined")
    capsys.readouterr()
    assert main(["analyze", "selection", f"runs={run},{director}", f"out={combined}", *SMALL]) == 0
    assert capsys.readouterr().out.count("reused") == 1
    for name in ("selection.png", "selection.md", "selection.csv"):
        assert os.path.exists(os.path.join(combined, name)), name
    table = list(csv.DictReader(open(os.path.join(combined, "selection.csv"))))
    assert [r["agent"] for r in table] == ["mmdirector", "director"]
    assert int(table[0]["poses"]) == int(table[1]["poses"]) == len(rows)  # the same held-out paths
    other = json.load(open(os.path.join(director, "analysis", "selection", "selection.json")))
    assert other["selector"] is False and other["scores"]["vs_path_reachable"]["reachable"] == \
        s["vs_path_reachable"]["reachable"]
    assert 0.0 < other["scores"]["mean_p_arm"] < 1.0
    assert "| run | agent |" in open(os.path.join(combined, "selection.md")).read()
    # a finished run's small files without its checkpoint (report export=) are reused by their final
    # evaluation's counters; without a selection.json of these paths they still need the checkpoint
    exported = tmp_path / "exported"
    shutil.copytree(run, exported, ignore=shutil.ignore_patterns("checkpoint.pt", "episodes"))
    counters = {k: result[k] for k in ("env_steps", "updates")}  # the checkpoint's, which the analysis above read
    (exported / "final_eval.json").write_text(json.dumps(counters))
    capsys.readouterr()
    assert main(["analyze", "selection", f"runs={exported}", f"out={tmp_path / 'again'}", *SMALL]) == 0
    assert "final evaluation; reused" in capsys.readouterr().out
    (exported / "final_eval.json").write_text(json.dumps({**counters, "updates": counters["updates"] + 1}))
    assert main(["analyze", "selection", f"runs={exported}", f"out={tmp_path / 'again'}", *SMALL]) == 2
    assert "no checkpoint.pt" in capsys.readouterr().err


def test_analyze_errors(run, tmp_path, capsys):
    assert main(["analyze", "selection", f"run={tmp_path / 'nothing'}"]) == 2
    assert "option 'run'" in capsys.readouterr().err
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "config.json").write_text(open(os.path.join(run, "config.json")).read())
    assert main(["analyze", "selection", f"run={bare}"]) == 2
    assert "no checkpoint.pt" in capsys.readouterr().err
    assert main(["analyze", "reachability", f"run={run}"]) == 2
    assert "unknown analysis 'reachability'" in capsys.readouterr().err
    assert main(["analyze", "selection"]) == 2
    assert "option 'run' is required" in capsys.readouterr().err
    assert main(["analyze", "selection", f"runs={run}"]) == 2  # several runs need out=
    assert "option 'out'" in capsys.readouterr().err
    assert main(["analyze", "selection", "bin=0"]) == 2
    assert main(["analyze", "--help"]) == 0 and "usage: mmdirector analyze NAME" in capsys.readouterr().out
    assert main(["analyze"]) == 2 and "paired" in capsys.readouterr().out


def test_policy_from_run_acts_as_the_evaluation_does(run):
    """mmdirector.policy.Policy: a trained run driving the env from one's own code takes the
    actions run_episode's greedy evaluation takes from the same start, and says which embodiment."""
    from mmdirector.policy import Policy
    from mmdirector.sim import actions
    from mmdirector.train.episodes import forked_rng, run_episode
    policy = Policy.from_run(run)
    env = policy.make_env()
    with forked_rng(policy.agent.device):
        torch.manual_seed(0)
        ep = run_episode(env, policy.agent, 10_000_000, greedy=True)
    expected = list(ep["trace"]["action"])
    obs, _ = env.reset(seed=10_000_000)
    policy.reset()
    taken = []
    with forked_rng(policy.agent.device):
        torch.manual_seed(0)
        for _ in expected:
            a = policy.act(obs)
            taken.append(a)
            assert policy.embodiment == ("arm" if actions.GROUP[a] == actions.ARM else "base")
            obs, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
    assert taken == expected[:len(taken)] and len(taken) == len(expected)
    env.close()



def test_policy_from_a_folder_without_a_checkpoint_is_a_clear_error(run, tmp_path):
    import shutil
    from mmdirector.policy import Policy
    shutil.copy(os.path.join(run, "config.json"), tmp_path / "config.json")
    with pytest.raises(ConfigError, match="no checkpoint.pt yet"):
        Policy.from_run(str(tmp_path))
    with pytest.raises(ConfigError, match="no such file"):
        Policy.from_run(str(tmp_path / "nothing"))


def test_python_m_mmdirector_and_the_lazy_policy():
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "mmdirector", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "usage: mmdirector COMMAND" in out.stdout
    out = subprocess.run([sys.executable, "-c", "import sys, mmdirector; print('torch' in sys.modules); "
                          "mmdirector.Policy; print('torch' in sys.modules)"], capture_output=True, text=True)
    assert out.stdout.split() == ["False", "True"]
