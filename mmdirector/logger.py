"""Run metrics: one JSON line per logged step in metrics.jsonl, plus TensorBoard scalars.

A resumed run passes `resume_step`: lines and events logged after that step by the interrupted
run are dropped, so a curve never holds two values for one step; `stale(row)` names further lines
of the interrupted run to drop (the trainer's: pre-training lines of updates after its
checkpoint, which all lie at environment step 0). TensorBoard draws those in a sub-run
(RUN/pretraining, over the pre-training updates), resumed at its own step. TensorBoard is
optional: without the `tensorboard` package only metrics.jsonl is written (and a note says so).
"""
from __future__ import annotations

import json
import math
import os
import time

# The tags of the training run's own evaluation rows in eval.jsonl (`mmdirector eval` writes others)
CURVE_TAGS = ("pretrained", "periodic", "final")


class Logger:
    def __init__(self, directory: str, tensorboard: bool = True, resume_step: int | None = None, stale=None,
                 board_resume: dict | None = None):
        """board_resume {name: step}: the resume step of each TensorBoard sub-run that `log`'s
        `board` writes to (their own x axis; -1: drop all an earlier attempt wrote there); the name
        "." is the main run, whose resume step is otherwise resume_step (the trainer's: -1 where
        the pretrained evaluation at step 0 is made again)."""
        os.makedirs(directory, exist_ok=True)
        self.directory = directory
        self.path = os.path.join(directory, "metrics.jsonl")
        if resume_step is not None:
            filter_jsonl(self.path, lambda row: row["step"] <= resume_step and not (stale and stale(row)))
        self.writer, self._boards = None, {}
        self._board_resume = dict(board_resume or {})
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                print("logger: tensorboard is not installed; writing metrics.jsonl only")
            else:
                main = self._board_resume.get(".", resume_step)
                self.writer = SummaryWriter(directory, purge_step=None if main is None else main + 1)

    def log(self, step: int, metrics: dict, prefix: str = "", tag: str | None = None, board: tuple | None = None):
        """Write scalars {name: number} for `step`; names get `prefix/` when given. `tag` goes into
        the metrics.jsonl line only (the trainer's evaluations name their kind: a resume can
        then tell a final evaluation's lines from a periodic one's at the same step). `board`
        (name, x): the TensorBoard scalars go to the sub-run `name` (a subfolder) at x instead
        (the trainer's pre-training: all at environment step 0, so drawn over its updates)."""
        row = {"step": int(step), "time": round(time.time(), 3)} | ({"tag": tag} if tag else {})
        writer, x = (self.writer, step) if board is None else (self._board(board[0]), board[1])
        for k, v in metrics.items():
            name = f"{prefix}/{k}" if prefix else k
            v = float(v)
            row[name] = v if math.isfinite(v) else None  # JSON has no NaN; earlier files hold "nan"
            if writer is not None:
                writer.add_scalar(name, v, x)
        with open(self.path, "a") as f:
            f.write(json.dumps(row) + "\n")

    def _board(self, name):
        if self.writer is None:
            return None
        if name not in self._boards:
            resume = self._board_resume.get(name)
            self._boards[name] = type(self.writer)(os.path.join(self.directory, name),
                                                   purge_step=None if resume is None else resume + 1)
        return self._boards[name]

    def image(self, step: int, name: str, image):
        """An (H, W, 3) uint8 image to TensorBoard (figures go to PNG files separately)."""
        if self.writer is not None:
            self.writer.add_image(name, image, step, dataformats="HWC")

    def _writers(self):
        return [self.writer, *self._boards.values()] if self.writer is not None else []

    def flush(self):
        for writer in self._writers():
            writer.flush()

    def close(self):
        for writer in self._writers():
            writer.close()


def filter_jsonl(path: str, keep):
    """Rewrite the JSON-lines file `path` (atomically, if it exists) with the rows keep(row) accepts.
    A line that cannot be read (cut short by a kill, or one keep cannot read) is not kept either,
    but not lost without a word: a note names the file and line, and the line is appended to
    `path`.unreadable."""
    if not os.path.exists(path):
        return
    kept, bad = [], []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                if keep(json.loads(line)):
                    kept.append(line)
            except (json.JSONDecodeError, KeyError, TypeError, AttributeError):
                bad.append((number, line))
    if bad:
        with open(path + ".unreadable", "a") as f:
            f.writelines(line if line.endswith("\n") else line + "\n" for _, line in bad)
        for number, line in bad:
            print(f"note: {path} line {number} is not a readable row ({line.strip()[:60]!r}); left out, "
                  f"kept in {os.path.basename(path)}.unreadable")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.writelines(kept)
    os.replace(tmp, path)


def read_metrics(path: str) -> list:
    """The rows of a metrics.jsonl file; a value written null (non-finite) reads as NaN (earlier
    versions wrote the string "nan")."""
    with open(path) as f:
        return [{k: float("nan") if v is None else v for k, v in json.loads(line).items()} for line in f if line.strip()]
