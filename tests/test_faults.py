"""Fault test over a real run: `mmdirector train` (a tiny run, as a subprocess) killed with SIGKILL
at seeded moments, in pre-training, RL, an evaluation, a checkpoint write and the final
evaluation, then rerun with the same command to the end.

The moments are picked from outside, by polling the run folder (a number of lines in
metrics.jsonl / eval.jsonl, a checkpoint's temporary file, a final trace, or a delay); nothing in
the trainer knows it is tested. With the thread count fixed every resume must start at counters
an uninterrupted run passed through, and the finished run must hold the same metrics.jsonl and
eval.jsonl rows as an uninterrupted run of the same command, wall-clock fields excluded.

3 moments run by default; 10 more under the `slow` marker: `pytest tests/test_faults.py -m slow`.
"""
import glob
import json
import os
import random
import re
import signal
import subprocess
import sys
import time

import pytest

# TINY of tests/test_train.py, over 4 episodes with an evaluation after each, and log_every=2
# with an odd number of pre-training updates: a checkpoint between two metric lines
OPTIONS = dict(env="empty", preset="tiny", pretrain_updates=5, steps=120, episode_length=30, eval_length=15,
               train_ratio=2.0, eval_every=30, eval_episodes=1, final_eval_episodes=2, stage_goal_every=2,
               log_every=2, tensorboard="false", figures="false", threads=1)
# keys of metrics.jsonl / eval.jsonl rows that hold wall-clock readings, not results
WALL_CLOCK = re.compile(r"(^|/)(time|seconds|sps|fps)$|_(time|seconds|sps)$")
RESUMED = re.compile(r"train: resumed \S+ at (\d+) env steps, (\d+) updates")


def _command(run, demos, **kw):
    args = {**OPTIONS, "demos": demos, "run": run, **kw}
    return [sys.executable, "-m", "mmdirector", "train", *(f"{k}={v}" for k, v in args.items())]


def _environment():
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _lines(path):
    try:
        with open(path, "rb") as f:
            return f.read().count(b"\n")
    except OSError:
        return 0


def _checkpoint_tmp(run):
    return glob.glob(os.path.join(run, "checkpoint.pt.tmp*"))


def _due(moment, run, started):
    """Whether the kill moment (kind, value) has come in the run folder."""
    kind, value = moment
    if kind == "metrics":  # the value-th metrics.jsonl line is written
        return _lines(os.path.join(run, "metrics.jsonl")) >= value
    if kind == "eval":  # the value-th eval.jsonl row is written (before the checkpoint after it)
        return _lines(os.path.join(run, "eval.jsonl")) >= value
    if kind == "checkpoint":  # a checkpoint is being written, after the value-th metrics line
        return _lines(os.path.join(run, "metrics.jsonl")) >= value and bool(_checkpoint_tmp(run))
    if kind == "final":  # the final evaluation's traces are written, its rows and final_eval.json not yet
        return bool(glob.glob(os.path.join(run, "eval_traces", "final_*.npz")))
    if kind == "delay":
        return time.monotonic() - started >= value
    raise ValueError(kind)


def _attempt(command, run, log, moment=None, timeout=300):
    """Run the command, killing it with SIGKILL at `moment` (None: to the end); its exit status."""
    with open(log, "w") as out:
        p = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=_environment())
        started = time.monotonic()
        try:
            while moment is not None and p.poll() is None:
                if _due(moment, run, started):
                    p.send_signal(signal.SIGKILL)
                    break
                if time.monotonic() - started > timeout:
                    raise TimeoutError(f"{command} ran over {timeout} s")
                time.sleep(0.0005)
            return p.wait(timeout=timeout)
        finally:
            if p.poll() is None:  # only the process this test started
                p.kill()
                p.wait()


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in json.loads(line).items() if not WALL_CLOCK.search(k)} for line in f if line.strip()]


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    folder = str(tmp_path_factory.mktemp("demos") / "empty")
    subprocess.run([sys.executable, "-m", "mmdirector", "demos", "env=empty", "episodes=2", "probes=0", f"out={folder}",
                    "resolution=16", "workers=1"], check=True, env=_environment(), stdout=subprocess.DEVNULL)
    return folder


@pytest.fixture(scope="module")
def reference(tmp_path_factory, demos):
    """The uninterrupted run: its folder, and the (env_steps, updates) of every checkpoint it wrote."""
    run = str(tmp_path_factory.mktemp("reference") / "run")
    assert _attempt(_command(run, demos, checkpoint_minutes=0), run, run + ".log") == 0, open(run + ".log").read()
    evals = _rows(os.path.join(run, "eval.jsonl"))
    # checkpoint_minutes=0: one after every pre-training update, and after every episode with its
    # evaluation (eval_every is the episode length), each at an evaluation's counters
    counters = {(0, k) for k in range(1, OPTIONS["pretrain_updates"] + 1)} | {(r["env_steps"], r["updates"]) for r in evals}
    return run, counters


@pytest.mark.slow
def test_wall_clock_fields_are_the_only_ones_that_differ_between_two_runs(tmp_path, demos, reference):
    """What the comparison leaves out: only keys WALL_CLOCK names differ between two runs of one command."""
    run = str(tmp_path / "run")
    assert _attempt(_command(run, demos, checkpoint_minutes=0), run, str(tmp_path / "log")) == 0
    for name in ("metrics.jsonl", "eval.jsonl"):
        with open(os.path.join(reference[0], name)) as a, open(os.path.join(run, name)) as b:
            pairs = list(zip(map(json.loads, a), map(json.loads, b)))
        differ = {k for x, y in pairs for k in x.keys() | y.keys() if x.get(k) != y.get(k)}
        assert all(WALL_CLOCK.search(k) for k in differ), (name, differ)


def _kill_and_finish(tmp_path, demos, reference, moments, checkpoint_minutes):
    ref, counters = reference
    run = str(tmp_path / "run")
    command = _command(run, demos, checkpoint_minutes=checkpoint_minutes)
    for i, moment in enumerate(moments):
        log = str(tmp_path / f"attempt{i}.log")
        rc = _attempt(command, run, log, moment)
        text = open(log).read()
        if moment[0] != "delay":  # a delay may outlast the run; every other moment comes
            assert rc == -signal.SIGKILL, f"{moment}: the run ended (exit {rc}) before the moment came\n{text}"
        if moment[0] == "checkpoint" and rc == -signal.SIGKILL:
            assert _checkpoint_tmp(run), f"{moment}: killed after the checkpoint's rename, not during its write"
        for m in RESUMED.finditer(text):
            assert (int(m[1]), int(m[2])) in counters, f"attempt {i} resumed at counters the uninterrupted run never had"
    log = str(tmp_path / "last.log")
    assert _attempt(command, run, log) == 0, open(log).read()
    text = open(log).read()
    for m in RESUMED.finditer(text):
        assert (int(m[1]), int(m[2])) in counters, "the last attempt resumed at counters the uninterrupted run never had"
    for name in ("metrics.jsonl", "eval.jsonl"):
        assert _rows(os.path.join(run, name)) == _rows(os.path.join(ref, name)), f"{name} differs after {moments}"
    for name in ("final_eval.json",):
        assert json.load(open(os.path.join(run, name))) == json.load(open(os.path.join(ref, name)))
    for folder in ("episodes", "eval_traces"):
        assert sorted(os.listdir(os.path.join(run, folder))) == sorted(os.listdir(os.path.join(ref, folder)))
    assert not _checkpoint_tmp(run), "a killed write's temporary checkpoint file was left in the run folder"
    return text


def test_a_kill_in_pre_training_before_its_checkpoint(tmp_path, demos, reference):
    """Killed after a seeded number of pre-training lines, before the first checkpoint: the rerun starts over."""
    moment = ("metrics", random.Random(0).randint(1, 2))  # pre-training logs 2 lines (updates 2 and 4 of 5)
    _kill_and_finish(tmp_path, demos, reference, [moment], checkpoint_minutes=5)


def test_a_kill_after_an_evaluation_redoes_rl_from_the_pretrained_checkpoint(tmp_path, demos, reference):
    """Killed right after a seeded periodic evaluation's row, with checkpoints only at phase ends."""
    moment = ("eval", random.Random(1).randint(2, 4))  # row 1 is the pretrained evaluation's
    text = _kill_and_finish(tmp_path, demos, reference, [moment], checkpoint_minutes=5)
    assert RESUMED.search(text).groups() == ("0", str(OPTIONS["pretrain_updates"]))


def test_a_kill_during_a_checkpoint_write_in_rl(tmp_path, demos, reference):
    """Killed while the checkpoint after a seeded RL episode is being written (its temporary file exists)."""
    moment = ("checkpoint", random.Random(2).randint(5, 12))
    _kill_and_finish(tmp_path, demos, reference, [moment], checkpoint_minutes=0)


def _seeded_moments(seed):
    """1 to 3 kills of one run at moments drawn from seed, each later than the one before, and the
    checkpoint interval (0: after every update and episode; 5: at phase ends only)."""
    rng = random.Random(seed)
    first = ["metrics", "eval", "checkpoint", "final", "delay"][seed % 5]  # each kind comes first in two seeds
    checkpoint_minutes = 0 if first == "checkpoint" else rng.choice([0, 5])
    kinds = ["metrics", "eval", "final", "delay"] + (["checkpoint"] * 2 if checkpoint_minutes == 0 else [])
    moments, lines, evals = [], 0, 0
    for i in range(rng.randint(1, 3)):
        kind = rng.choice(kinds) if i else first
        if kind == "eval" and evals >= 5:  # 6 rows: pretrained, 4 periodic, final
            kind = "final"
        if kind == "metrics":
            lines = rng.randint(lines + 1, min(lines + 8, 15))
            moments.append((kind, lines))
        elif kind == "checkpoint":
            lines = rng.randint(lines, min(lines + 8, 14))
            moments.append((kind, lines))
        elif kind == "eval":
            evals = rng.randint(evals + 1, 5)
            moments.append((kind, evals))
        elif kind == "delay":
            moments.append((kind, round(rng.uniform(0.5, 4.0), 2)))
        else:
            moments.append((kind, None))
            break  # nothing to kill after the final evaluation
    return moments, checkpoint_minutes


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10))
def test_kills_at_seeded_moments(tmp_path, demos, reference, seed):
    moments, checkpoint_minutes = _seeded_moments(seed)
    _kill_and_finish(tmp_path, demos, reference, moments, checkpoint_minutes)
