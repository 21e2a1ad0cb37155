"""Atomic, safe checkpoints: a nested tree of tensors and plain values in one torch file.

`save_checkpoint` writes to a temporary file in the same folder, fsyncs it and renames it over
the target, so a kill at any moment leaves either the old or the new checkpoint, never half of
one. Only tensors, numbers, strings, None and dicts / lists / tuples of them are accepted (the
tree is checked before writing), which is exactly what `torch.load(weights_only=True)` reads
back: loading a checkpoint never executes code from the file. A file that cannot be read raises
`CheckpointError` naming it.
"""
from __future__ import annotations

import atexit
import fcntl
import os

import torch

FORMAT = "mmdirector-checkpoint/1"
_PLAIN = (bool, int, float, str, type(None))


class CheckpointError(RuntimeError):
    """A checkpoint file that is missing, truncated, corrupted or of another format."""


class FolderBusyError(RuntimeError):
    """Another process holds the lock of a run or sweep folder."""


def lock_folder(folder: str, name: str, what: str):
    """Hold `<folder>/<name>` with an exclusive advisory lock until the returned file is closed or
    the process ends, however it ends (the OS releases it; the handle is kept open here), so two processes
    never write one run's checkpoint and episodes. Within one process the lock is shared (a
    resumed Trainer, tests): it guards against other processes. Raises FolderBusyError naming
    the folder."""
    os.makedirs(folder, exist_ok=True)
    path = os.path.realpath(os.path.join(folder, name))
    held = _HELD.get(path)
    if held is not None and not held.closed:
        return held
    handle = open(path, "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise FolderBusyError(f"{folder}: another {what} is running in this folder (it holds {name}); "
                              f"wait for it to end or use another folder") from None
    _HELD[path] = handle
    return handle


_HELD: dict = {}  # lock file path -> the open handle holding it in this process


@atexit.register
def _release_locks():
    """Close the held lock files at a normal exit (the OS would release them anyway; closing them
    here keeps Python from warning about unclosed files)."""
    for handle in _HELD.values():
        handle.close()


def save_checkpoint(path: str, tree: dict):
    """Write `tree` (nested dicts / lists of tensors and plain values) to `path` atomically."""
    _check_tree(tree, "tree")
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            torch.save({"format": FORMAT, "tree": tree}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    try:  # make the rename itself durable
        fd = os.open(folder, os.O_RDONLY)
        os.fsync(fd)
        os.close(fd)
    except OSError:
        pass


def remove_partial_writes(path: str) -> list:
    """Remove the temporary files that save_checkpoint(path) writes (`path`.tmp<pid>) and that a
    process killed during the write left behind; the names removed. Call it only while holding
    the folder's lock (lock_folder): no other process is then writing one."""
    folder, name = os.path.split(os.path.abspath(path))
    removed = []
    for f in os.listdir(folder) if os.path.isdir(folder) else ():
        if f.startswith(name + ".tmp") and f[len(name) + 4:].isdigit():
            os.remove(os.path.join(folder, f))
            removed.append(f)
    return removed


def load_checkpoint(path: str, map_location="cpu") -> dict:
    """Read a checkpoint written by save_checkpoint (weights_only=True); raises CheckpointError."""
    if not os.path.isfile(path):
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # torch raises many types for damaged files (RuntimeError, EOFError, ...)
        raise CheckpointError(f"{path}: corrupted or unreadable checkpoint ({type(e).__name__}: "
                              f"{str(e).splitlines()[0] if str(e) else ''}); delete it to start "
                              f"the run over") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or "tree" not in data:
        raise CheckpointError(f"{path}: not an mmdirector checkpoint (expected format {FORMAT!r})")
    return data["tree"]


def _check_tree(x, where):
    if isinstance(x, torch.Tensor) or isinstance(x, _PLAIN):
        return
    if isinstance(x, dict):
        for k, v in x.items():
            if not isinstance(k, (str, int)):
                raise TypeError(f"checkpoint key {where}[{k!r}] must be a str or int")
            _check_tree(v, f"{where}[{k!r}]")
        return
    if isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            _check_tree(v, f"{where}[{i}]")
        return
    raise TypeError(f"checkpoint value {where} has type {type(x).__name__}; only tensors, numbers, "
                    f"strings, None and dicts / lists of them can be saved safely")


def torch_rng_state() -> dict:
    """torch's random streams for a checkpoint: the CPU generator and, where CUDA is in use, every
    device's (the sampling of a GPU run draws from those)."""
    state = {"cpu": torch.get_rng_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_torch_rng_state(state):
    """Restore what torch_rng_state saved. The states go back to the CPU first (a checkpoint loaded
    with map_location=cuda holds them on the GPU, and torch takes a generator state only as a CPU
    byte tensor); a bare tensor is a checkpoint written before the CUDA streams were saved."""
    if isinstance(state, torch.Tensor):
        state = {"cpu": state}
    torch.set_rng_state(state["cpu"].cpu())
    if "cuda" in state and torch.cuda.is_available():
        cuda = [s.cpu() for s in state["cuda"]]
        if len(cuda) == torch.cuda.device_count():
            torch.cuda.set_rng_state_all(cuda)
