"""How the jobs of a sweep execute: local processes, or tasks on a Ray cluster.

A job is one `mmdirector` command (train, or demos for a sweep's shared demonstrations) run as a
subprocess of the Python that executes it, with its stdout and stderr appended to its log file
and its numeric libraries limited to `threads` threads. Both runners return, per finished job,
{"returncode": int or None, "error": str or None, "tail": last lines of this attempt's log,
"seconds": float, "host": str}; a job that could not run at all has returncode None and an error.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field

import mmdirector

TAIL_LINES = 20
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@dataclass
class Job:
    name: str                 # a run name, or demos/<key>
    command: list             # mmdirector arguments: ["train", "env=empty", ...]
    log: str                  # absolute path of its log file
    threads: int              # CPU threads it may use
    after: str | None = None  # a job that must succeed first (the run's demonstrations)
    info: dict = field(default_factory=dict)


def _env(threads: int) -> dict:
    """This process's environment with the thread limits, and mmdirector importable as it is here
    (an installed package or a source tree)."""
    env = dict(os.environ)
    for var in THREAD_VARS:
        env[var] = str(threads)
    root = os.path.dirname(os.path.dirname(os.path.abspath(mmdirector.__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    return env


def _argv(job: Job) -> list:
    return [sys.executable, "-m", "mmdirector.experiments.runners", str(os.getpid()), *job.command]


def child_main(argv: list) -> int:
    """The job's process: `<parent pid> COMMAND key=value ...`. On Linux it gets SIGTERM when its
    parent dies, so a killed sweep (or a Ray worker killed with its driver) leaves no run behind
    that would keep writing into the folder a rerun resumes."""
    parent = int(argv[0])
    if sys.platform.startswith("linux"):
        import ctypes
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent died before the prctl
        return 1
    from mmdirector.cli import main
    return main(argv[1:])


def open_log(job: Job):
    """Append an attempt header to the job's log; returns (file, offset where this attempt starts)."""
    os.makedirs(os.path.dirname(job.log), exist_ok=True)
    f = open(job.log, "ab")
    offset = f.tell()
    header = f"\n=== {time.strftime('%Y-%m-%d %H:%M:%S')} on {socket.gethostname()}: mmdirector " \
             f"{' '.join(job.command)}\n"
    f.write(header.encode())
    f.flush()
    return f, offset


def log_tail(path: str, offset: int = 0, lines: int = TAIL_LINES) -> list:
    """The last `lines` lines of a log from byte `offset` (progress-bar redraws split on \\r)."""
    try:
        with open(path, "rb") as f:
            f.seek(offset)
            text = f.read().decode(errors="replace")
    except OSError:
        return []
    rows = [r.split("\r")[-1].rstrip() for r in text.splitlines()]
    return [r for r in rows if r][-lines:]


def _result(returncode, log, offset, start, error=None) -> dict:
    return {"returncode": returncode, "error": error, "tail": log_tail(log, offset),
            "seconds": round(time.time() - start, 1), "host": socket.gethostname()}


class LocalRunner:
    """Up to `slots` jobs at once as subprocesses of this machine."""

    def __init__(self, slots: int):
        self.slots = slots
        self.running = {}  # name -> (job, Popen, log file, offset, start time)

    def free(self) -> int:
        return self.slots - len(self.running)

    def start(self, job: Job):
        f, offset = open_log(job)
        proc = subprocess.Popen(_argv(job), stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=_env(job.threads))
        self.running[job.name] = (job, proc, f, offset, time.time())

    def wait(self, timeout: float) -> list:
        """[(job, result)] of the jobs that ended within `timeout` seconds."""
        deadline = time.time() + timeout
        while True:
            done = []
            for name, (job, proc, f, offset, start) in list(self.running.items()):
                if proc.poll() is not None:
                    f.close()
                    del self.running[name]
                    done.append((job, _result(proc.returncode, job.log, offset, start)))
            if done or not self.running or time.time() >= deadline:
                return done
            time.sleep(0.2)

    def stop(self):
        """Terminate the running jobs (each resumes from its checkpoint on the next sweep)."""
        for job, proc, f, _, _ in self.running.values():
            proc.terminate()
        for job, proc, f, _, _ in self.running.values():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            f.close()
        self.running.clear()

    def close(self):
        pass


def ray_job(job: Job, token_path: str, token: str) -> dict:
    """The body of a Ray task: run the job here (a cluster node) and wait for it.

    The sweep folder must be the same folder on every node (a shared file system mounted at the
    same path): the node checks the token the driver wrote there before it writes anything."""
    start = time.time()
    try:
        with open(token_path) as f:
            seen = f.read().strip()
    except OSError:
        seen = None
    if seen != token:
        return {"returncode": None, "tail": [], "seconds": 0.0, "host": socket.gethostname(),
                "error": f"the sweep folder {os.path.dirname(token_path)} is not visible on node "
                         f"{socket.gethostname()}; Ray runs need it on a file system shared by all nodes, "
                         f"mounted at the same path"}
    f, offset = open_log(job)
    proc = subprocess.Popen(_argv(job), stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=_env(job.threads))
    try:
        proc.wait()
    finally:  # a cancelled task (KeyboardInterrupt here) must not leave its run behind
        if proc.poll() is None:
            proc.terminate()
            proc.wait()
        f.close()
    return _result(proc.returncode, job.log, offset, start)


class RayRunner:
    """Every job as a Ray task on the cluster at `address`, asking num_cpus / num_gpus for it; the
    cluster queues what does not fit."""

    def __init__(self, address: str, num_cpus: float, num_gpus: float, sweep_dir: str):
        try:
            import ray
        except ImportError:
            from mmdirector.config import ConfigError
            raise ConfigError("option 'ray_address' needs Ray: pip install 'mmdirector[ray]'") from None
        self.ray = ray
        self.owns = not ray.is_initialized()
        if self.owns:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        self.task = ray.remote(ray_job)
        self.num_cpus, self.num_gpus = num_cpus, num_gpus
        self.token_path = os.path.join(sweep_dir, ".sweep_token")
        self.token = f"{socket.gethostname()}-{os.getpid()}-{time.time_ns()}"
        with open(self.token_path, "w") as f:
            f.write(self.token)
        self.running = {}  # ObjectRef -> job

    def free(self) -> int:
        return 1 << 30

    def start(self, job: Job):
        # max_retries: a node that dies takes the task with it; the retry resumes the run
        ref = self.task.options(num_cpus=self.num_cpus, num_gpus=self.num_gpus, max_retries=1,
                                name=job.name).remote(job, self.token_path, self.token)
        self.running[ref] = job

    def wait(self, timeout: float) -> list:
        if not self.running:
            return []
        ready, _ = self.ray.wait(list(self.running), num_returns=1, timeout=timeout)
        done = []
        for ref in ready:
            job = self.running.pop(ref)
            try:
                result = self.ray.get(ref)
            except Exception as e:  # the task itself died (node lost, out of memory, ...)
                result = {"returncode": None, "error": f"Ray task failed: {type(e).__name__}: {e}"[:2000],
                          "tail": log_tail(job.log), "seconds": 0.0, "host": ""}
            done.append((job, result))
        return done

    def stop(self):
        for ref in self.running:
            self.ray.cancel(ref)
        self.running.clear()

    def close(self):
        if os.path.exists(self.token_path):
            os.remove(self.token_path)
        if self.owns:
            self.ray.shutdown()


if __name__ == "__main__":
    sys.exit(child_main(sys.argv[1:]))
