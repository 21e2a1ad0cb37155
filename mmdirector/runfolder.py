"""The run-folder format (run.json) and its one compatibility rule (docs/experiments.md, "Run
folders"). Light on purpose: `report` reads it without torch."""
from __future__ import annotations

import json
import os

from mmdirector.config import ConfigError, write_json

# Every command reads a folder of this format or an older one, and refuses a newer one
# in one line. A folder without run.json is format 1 (made before the format was versioned): its
# behavior.json may lack keys (read with LEGACY_BEHAVIOR's values), wm.amp may be a JSON boolean
# (read as its word) and its JSON files may hold bare NaN (read as NaN). A format-1 folder resumes
# only where it needs no LEGACY_BEHAVIOR value; resuming writes run.json. Format 2 adds run.json,
# wm.amp as a word (true, false; auto resolved at creation) and null for NaN.
RUN_FORMAT = 2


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


def write_run_format(folder: str):
    from mmdirector import __version__
    write_json(os.path.join(folder, "run.json"), {"format": RUN_FORMAT, "mmdirector": __version__})
