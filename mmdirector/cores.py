"""How many torch threads a run takes when none is given (`threads=0`): the cores this process
may use, shared with the other `mmdirector train` / `pretrain` / `eval` runs already going on the
machine. Two torch processes that each use every core slow each other many times over (both
spin on all cores); one thread each side by side makes about 1.4x the steps of one run alone
(results/parallel_runs/). A run keeps its share up to date (SharedThreads): it drops to its
share when another run starts beside it and takes every core again when that one ends.
"""
from __future__ import annotations

import os
import time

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


def _paused(pid: str, proc: str = "/proc") -> bool:
    """The process is stopped (SIGSTOP, Ctrl-Z) or a zombie: it holds no core."""
    try:
        with open(os.path.join(proc, pid, "stat")) as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state in ("T", "t", "Z", "X")


def other_runs(proc: str = "/proc") -> list:
    """pids of the other mmdirector runs on this machine (Linux /proc; [] elsewhere), not this
    process or its parent (a sweep, or the console script's wrapper), nor a run that is stopped
    (`kill -STOP`, Ctrl-Z: it uses no core until it is continued)."""
    if not os.path.isdir(proc):
        return []
    mine = {str(os.getpid()), str(os.getppid())}
    return sorted(int(p) for p in os.listdir(proc) if p.isdigit() and p not in mine and is_run(_cmdline(p, proc))
                  and not _paused(p, proc))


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


class SharedThreads:
    """threads=0, kept up to date: torch's thread count is auto_threads()'s when made and again at
    `check()`s at least `every` seconds apart, so that a run that started alone gives up cores to
    a run started beside it (and takes them back when it ends); each change is said once."""

    def __init__(self, every: float = 15.0, say=print, prefix: str = "train"):
        self.every, self.say, self.prefix = every, say, prefix
        self.last = time.monotonic()
        self.apply(first=True)

    def apply(self, first: bool = False, others: int | None = None):
        import torch
        threads, note = auto_threads(others)
        changed = threads != torch.get_num_threads()
        if changed:
            torch.set_num_threads(threads)
        if first and note:
            self.say(f"{self.prefix}: note: {note}")
        elif changed and not first:
            self.say(f"{self.prefix}: note: now {threads} torch thread(s): "
                     + (note or "no other mmdirector run on this machine any more"))
        return threads

    def check(self):
        now = time.monotonic()
        if now - self.last >= self.every:
            self.last = now
            self.apply()


# glibc's malloc returns every block above its mmap threshold (at most 32 MiB by default) to the
# system when it is freed, so each update's large tensors (the decoder's 512 x 4 x 64 x 64 images:
# 34 MB in fp32) come back as fresh pages that the kernel zero-fills on first touch. Keeping them
# in the heap instead made a real cpu-preset `train` 1.4-1.5x faster on a 2-core CPU with AVX-512
# BF16 in bf16 (84-85k environment steps an hour against 55-61k, results/throughput_avx512_bf16.md;
# the update alone on a fixed batch gains less, results/allocator_avx512_bf16.md).
MMAP_THRESHOLD = 1 << 30  # bytes: blocks below this come from the heap and are reused
TRIM_THRESHOLD = (1 << 31) - 1  # bytes of free heap top kept before it is given back to the system
ALLOCATOR_ENV = "MMDIRECTOR_ALLOCATOR"  # "system" keeps glibc's defaults (the benchmark's other side)


def keep_freed_memory() -> bool:
    """Tune glibc's malloc (M_MMAP_THRESHOLD, M_TRIM_THRESHOLD) so that freed large blocks are
    reused rather than unmapped; True when it was done. A no-op off glibc, where the user set
    glibc's own MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_, or where MMDIRECTOR_ALLOCATOR=system.
    The process's resident memory then stays near its peak instead of shrinking between updates."""
    if os.environ.get(ALLOCATOR_ENV, "") == "system" or any(
            k in os.environ for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")):
        return False
    try:
        import ctypes
        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3  # glibc's malloc.h
        return bool(libc.mallopt(m_mmap_threshold, MMAP_THRESHOLD)) and bool(libc.mallopt(m_trim_threshold, TRIM_THRESHOLD))
    except (OSError, AttributeError):
        return False
