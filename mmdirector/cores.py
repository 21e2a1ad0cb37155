"""How many torch threads a run takes when none is given (`threads=0`): the cores this process
may use, shared with the other `mmdirector train` / `pretrain` / `eval` runs already going on the
machine. Two torch processes that each use every core slow each other many times over (both
spin on all cores); one thread each side by side makes about 1.4x the steps of one run alone
(results/parallel_runs/).
"""
from __future__ import annotations

import os

COMMANDS = ("train", "pretrain", "eval")  # the mmdirector commands that run torch for long


def _cmdline(pid: str, proc: str = "/proc") -> list:
    try:
        with open(os.path.join(proc, pid, "cmdline"), "rb") as f:
            return [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return []


def is_run(argv: list) -> bool:
    """argv is a long torch run of mmdirector: `mmdirector COMMAND ...`, `python -m mmdirector
    COMMAND ...` or a sweep's `python -m mmdirector.experiments.runners PID COMMAND ...`, with
    COMMAND in COMMANDS."""
    for i, a in enumerate(argv):
        if os.path.basename(a) == "mmdirector" or (i and argv[i - 1] == "-m" and a.split(".")[0] == "mmdirector"):
            rest = [x for x in argv[i + 1:] if not x.isdigit()]
            return bool(rest) and rest[0] in COMMANDS
    return False


def other_runs(proc: str = "/proc") -> list:
    """pids of the other mmdirector runs on this machine (Linux /proc; [] elsewhere), not this
    process or its parent (a sweep, or the console script's wrapper)."""
    if not os.path.isdir(proc):
        return []
    mine = {str(os.getpid()), str(os.getppid())}
    return sorted(int(p) for p in os.listdir(proc) if p.isdigit() and p not in mine and is_run(_cmdline(p, proc)))


def auto_threads(others: int | None = None) -> tuple[int, str]:
    """(threads, note): the cores this process may use divided among it and the other runs; the
    note (empty when alone) says so."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    pids = other_runs() if others is None else list(range(others))
    threads = max(1, cores // (len(pids) + 1))
    if not pids:
        return threads, ""
    return threads, (f"{len(pids)} other mmdirector run(s) on this machine{' (pid ' + ', '.join(map(str, pids)) + ')' if others is None else ''}: "
                     f"this one takes {threads} of the {cores} cores (threads=0); give each run threads=N "
                     f"to choose, e.g. threads={max(1, cores // (len(pids) + 1))} for all of them")
