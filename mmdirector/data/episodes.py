"""Episodes as compressed .npz files (docs/data_format.md), written atomically and validated on load.

`load_episode` checks every key, dtype and shape and raises `EpisodeError` naming the file and the
problem: a missing key, a wrong shape or a truncated file is never silently dropped or padded.
Demonstrations are also checked for label consistency (`check_demo_labels`): one-hot actions that
agree with the proprio's previous action, masks that match the actions' embodiments, a base stage
strictly followed by an arm stage, and stage goal / subgoal indices as `stage_labels` defines them.
"""
from __future__ import annotations

import io
import os
import zipfile

import numpy as np

from mmdirector.sim import actions

# key -> (dtype, trailing shape; None entries are free but must agree across episodes of a dataset)
EPISODE_KEYS = {
    "image": (np.uint8, (None, None, 3)),
    "depth": (np.uint8, (None, None, 1)),
    "proprio": (np.float32, (3 + actions.NUM_ACTIONS,)),
    "rays": (np.float32, (None,)),
    "action": (np.float32, (actions.NUM_ACTIONS,)),
    "mask": (np.float32, (2,)),
    "reward": (np.float32, ()),
    "collision": (np.float32, ()),
    "is_first": (bool, ()),
    "is_last": (bool, ()),
    "is_terminal": (bool, ()),
}
DEMO_KEYS = {
    "stage": (np.int8, ()),
    "stage_goal_index": (np.int32, ()),
    "subgoal_index": (np.int32, ()),
    "priv_base_pose": (np.float32, (3,)),
    "priv_ee_position": (np.float32, (3,)),
    "priv_goal_in_view": (bool, ()),
}
# Optional demo keys: checked where present. expert[t] is false where action[t] was not the
# expert's choice but a perturbation (`mmdirector demos arm_noise=...`): the world model learns from
# the step, imitation skips it. Absent: every action is the expert's.
OPTIONAL_DEMO_KEYS = {
    "expert": (bool, ()),
}
SUBGOAL_K = 6  # the manager's subgoal horizon K: subgoal_index looks K steps ahead within the stage


class EpisodeError(ValueError):
    """A stored episode that is unreadable or does not match docs/data_format.md."""


def save_episode(path, episode: dict):
    """Write one episode as a compressed .npz, atomically (a kill never leaves half a file)."""
    validate(episode, path, demo="stage" in episode)
    tmp = f"{path}.tmp"
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **episode)
    os.replace(tmp, path)


def load_episode(path, demo=False) -> dict:
    """Load and validate one episode; `demo` also requires the demonstration labels."""
    try:
        with np.load(path, allow_pickle=False) as data:
            episode = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, io.UnsupportedOperation) as e:
        raise EpisodeError(f"{path}: unreadable or truncated episode file ({type(e).__name__}: {e})") from None
    validate(episode, path, demo)
    return episode


def validate(episode: dict, path="<episode>", demo=False):
    """Check keys, dtypes and shapes; raise EpisodeError naming the file and the problem."""
    spec = dict(EPISODE_KEYS, **(DEMO_KEYS if demo else {}))
    missing = [k for k in spec if k not in episode]
    if missing:
        raise EpisodeError(f"{path}: missing key(s) {', '.join(missing)}")
    if demo:
        spec.update({k: v for k, v in OPTIONAL_DEMO_KEYS.items() if k in episode})
    length = len(episode["reward"])
    if length < 2:
        raise EpisodeError(f"{path}: an episode needs at least 2 steps, got {length}")
    for key, (dtype, trail) in spec.items():
        v = np.asarray(episode[key])
        if v.dtype != np.dtype(dtype):
            raise EpisodeError(f"{path}: key {key!r} has dtype {v.dtype}, expected {np.dtype(dtype)}")
        if v.ndim != 1 + len(trail) or v.shape[0] != length or any(
                t is not None and s != t for s, t in zip(v.shape[1:], trail)):
            want = "(L=%d, %s)" % (length, ", ".join("*" if t is None else str(t) for t in trail))
            raise EpisodeError(f"{path}: key {key!r} has shape {v.shape}, expected {want}")
    if episode["image"].shape[1:3] != episode["depth"].shape[1:3]:
        raise EpisodeError(f"{path}: image {episode['image'].shape} and depth {episode['depth'].shape} sizes differ")
    if not episode["is_first"][0] or episode["is_first"][1:].any():
        raise EpisodeError(f"{path}: is_first must be true at step 0 only")
    if not episode["is_last"][-1] or episode["is_last"][:-1].any():
        raise EpisodeError(f"{path}: is_last must be true at the last step only")
    if demo:
        if "stage_ends" not in episode:
            raise EpisodeError(f"{path}: missing key stage_ends")
        ends = np.asarray(episode["stage_ends"])
        if ends.dtype != np.int32:
            raise EpisodeError(f"{path}: key 'stage_ends' has dtype {ends.dtype}, expected int32")
        if ends.shape != (2,) or not (0 < ends[0] < ends[1] == length - 1):
            raise EpisodeError(f"{path}: stage_ends {ends.tolist()} must be (base end, {length - 1}) "
                               f"with 0 < base end < {length - 1}")
        check_demo_labels(episode, path)


def stage_labels(length: int, base_end: int, k: int = SUBGOAL_K) -> dict:
    """The stage labels of a two-stage episode of `length` steps whose base stage ends at index
    `base_end` (0 < base_end < length - 1): stage (L,) int8, stage_ends (2,) int32,
    stage_goal_index (L,) int32, subgoal_index (L,) int32 (docs/data_format.md)."""
    t = np.arange(length)
    stage = (t > base_end).astype(np.int8)  # t = 0 counts as base
    ends = np.array([base_end, length - 1], np.int32)
    goal_index = ends[stage].astype(np.int32)
    return {"stage": stage, "stage_ends": ends, "stage_goal_index": goal_index,
            "subgoal_index": np.minimum(t + k, goal_index).astype(np.int32)}


def check_demo_labels(episode: dict, path="<episode>"):
    """Raise EpisodeError (naming the file and the first bad step) unless the demonstration labels
    agree with the actions: shapes and stage_ends must already be valid (see `validate`)."""
    action, mask = np.asarray(episode["action"]), np.asarray(episode["mask"])
    if action[0].any() or mask[0].any():
        raise EpisodeError(f"{path}: action and mask must be all zero at t = 0")
    one_hot = np.isin(action, (0.0, 1.0)).all(-1) & (action.sum(-1) == 1)
    bad = np.flatnonzero(~one_hot[1:]) + 1
    if len(bad):
        raise EpisodeError(f"{path}: action at step {int(bad[0])} is not a one-hot vector")
    index = action.argmax(-1)  # (L,) a_{t-1}
    bad = np.flatnonzero((np.asarray(episode["proprio"])[:, 3:] != action).any(-1))
    if len(bad):
        raise EpisodeError(f"{path}: proprio's previous action at step {int(bad[0])} differs from action")
    want_mask = np.zeros_like(mask)
    want_mask[np.arange(1, len(index)), actions.GROUP[index[1:]]] = 1.0
    bad = np.flatnonzero((mask != want_mask).any(-1))
    if len(bad):
        t = int(bad[0])
        raise EpisodeError(f"{path}: mask {mask[t].tolist()} at step {t} does not match the embodiment of "
                           f"action {int(index[t])} ({actions.NAMES[index[t]]})")
    ends = np.asarray(episode["stage_ends"])
    want = stage_labels(len(index), int(ends[0]))
    for key in ("stage", "stage_goal_index", "subgoal_index"):
        bad = np.flatnonzero(np.asarray(episode[key]) != want[key])
        if len(bad):
            t = int(bad[0])
            raise EpisodeError(f"{path}: {key}[{t}] = {int(episode[key][t])}, expected {int(want[key][t])} "
                               f"(stage_ends {ends.tolist()}, K = {SUBGOAL_K})")
    # Strictly base then arm: every action of a stage belongs to that stage's embodiment.
    bad = np.flatnonzero(actions.GROUP[index[1:]] != want["stage"][1:]) + 1
    if len(bad):
        t = int(bad[0])
        raise EpisodeError(f"{path}: step {t} is in the {actions.EMBODIMENTS[want['stage'][t]]} stage but its "
                           f"action {int(index[t])} ({actions.NAMES[index[t]]}) is a "
                           f"{actions.EMBODIMENTS[actions.GROUP[index[t]]]} action")


def list_episodes(directory):
    """Sorted episode files of a folder (raises EpisodeError if the folder is missing or empty)."""
    if not os.path.isdir(directory):
        raise EpisodeError(f"{directory}: no such dataset folder")
    files = sorted(os.path.join(directory, f) for f in os.listdir(directory)
                   if f.startswith("episode_") and f.endswith(".npz"))
    if not files:
        raise EpisodeError(f"{directory}: no episode_*.npz files")
    return files


def load_dataset(directory, demo=True):
    """All episodes of a dataset folder, validated, in file order."""
    return [load_episode(f, demo=demo) for f in list_episodes(directory)]
