"""The run-folder format (run.json) and its one compatibility rule (docs/experiments.md, "Run
folders"). Light on purpose: `report` reads it without torch."""
from __future__ import annotations

import json
import os
import subprocess
import time

from mmdirector.config import ConfigError, write_json

# Every command reads a folder of this format or an older one, and refuses a newer one
# in one line. A folder without run.json is format 1 (made before the format was versioned): its
# behavior.json may lack keys (read with FORMAT1_BEHAVIOR's values), wm.amp may be a JSON boolean
# (read as its word) and its JSON files may hold bare NaN (read as NaN). A format-1 folder does
# not resume (train refuses it in one line). Format 2 adds run.json,
# wm.amp as a word (true, false; auto resolved at creation) and null for NaN.
RUN_FORMAT = 2

# The behaviour options that format-1 folders may predate, with the values those runs were made
# with (their preset values changed later). A format-1 folder whose behavior.json lacks one of
# these keys evaluates with the value here unless the command sets the key.
FORMAT1_BEHAVIOR = {"goal_units": 0, "goal_layers": 0, "goal_kl_target": 0.0, "collision_until_success": False}


def run_format(folder: str) -> int:
    """The folder's run-folder format: run.json's "format", 1 without run.json; a ConfigError
    naming the file where it is unreadable or newer than RUN_FORMAT."""
    path = os.path.join(folder, "run.json")
    if not os.path.exists(path):
        return 1
    try:
        with open(path) as f:
            fmt = json.load(f)["format"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{path}: unreadable run-folder format file ({type(e).__name__}: {e})") from None
    if not isinstance(fmt, int) or fmt < 1:
        raise ConfigError(f"{path}: 'format' must be a whole number >= 1, got {fmt!r}")
    if fmt > RUN_FORMAT:
        raise ConfigError(f"{path}: run-folder format {fmt} is newer than this mmdirector's ({RUN_FORMAT}); "
                          f"update mmdirector to read it")
    return fmt


def saved_amp(folder: str):
    """The run folder's stored wm.amp as a word ("true" / "false"; a JSON bool of format-1 folders
    as its word), None where it has no readable worldmodel.json."""
    try:
        with open(os.path.join(folder, "worldmodel.json")) as f:
            return str(json.load(f).get("amp", False)).lower()
    except (OSError, ValueError, AttributeError):
        return None


def code_version() -> str:
    """`git describe --always` of the package's checkout (with -dirty where the package or
    pyproject.toml differ from it), or the package version outside a checkout."""
    import mmdirector
    here = os.path.dirname(os.path.dirname(os.path.abspath(mmdirector.__file__)))
    try:
        out = subprocess.run(["git", "describe", "--always"], cwd=here, capture_output=True, text=True, timeout=10)
        if out.returncode == 0 and out.stdout.strip():
            # -dirty: uncommitted changes to what runs (the package, its dependencies), not to the
            # studies, docs, results or README beside it
            changed = subprocess.run(["git", "--no-optional-locks", "status", "--porcelain", "--",
                                      "mmdirector", "pyproject.toml"],  # takes no index.lock
                                     cwd=here, capture_output=True, text=True, timeout=10)
            return out.stdout.strip() + ("-dirty" if changed.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return mmdirector.__version__


def write_run_format(folder: str):
    """run.json: the format, the package version, and under "code" one entry per start of
    `train` in the folder (its creation, then each resume): the code version and the UTC time,
    so that a result says which code made it, and a run resumed across a change says so."""
    from mmdirector import __version__
    path = os.path.join(folder, "run.json")
    starts = None
    try:
        with open(path) as f:
            starts = list(json.load(f)["code"])
    except (OSError, ValueError, AttributeError, TypeError, KeyError):
        pass
    if starts is None:  # no record yet: a new folder, or one trained before run.json kept the code versions
        started = os.path.exists(os.path.join(folder, "checkpoint.pt"))
        starts = [{"version": "unrecorded", "time": None}] if started else []
    starts.append({"version": code_version(), "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    write_json(path, {"format": RUN_FORMAT, "mmdirector": __version__, "code": starts})


def code_versions(folder: str) -> list:
    """The code versions that trained the folder's run, in order, each once; "unrecorded" for
    the starts before run.json kept them, and for a folder without a record."""
    try:
        with open(os.path.join(folder, "run.json")) as f:
            starts = json.load(f).get("code") or []
    except (OSError, ValueError, AttributeError):
        starts = []
    out = []
    for s in starts:
        v = s.get("version") if isinstance(s, dict) else None
        if v and v not in out:
            out.append(v)
    return out or ["unrecorded"]
