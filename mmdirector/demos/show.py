"""`mmdirector show-demos`: look at a demonstration dataset.

Writes into the dataset folder (or `out`):
  demos.gif       a few episodes, the robot's camera (upscaled) beside a top-down render of the scene
  base_paths.png  every demo's base path over the scene's reachability map (free / reachable /
                  reachable along an arm-action path), with where the arm stage began, the obstacles'
                  footprints and the goal; probe episodes, if any, dashed
The reachability map takes 5-20 s to compute, so it is cached in the dataset folder as
reachability_map.npz (recomputed if the environment or robot version differ).
`dir` may also be a parent folder made by `mmdirector demos env=all`: each dataset in it is shown.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from mmdirector.config import ConfigError
from mmdirector.data.episodes import EpisodeError, list_episodes, load_episode
from mmdirector.sim import robot
from mmdirector.sim.scenes import get_scene, scene_tag


@dataclass(frozen=True)
class ShowDemosOptions:
    dir: str = field(default="data/demos", metadata={"help": "dataset folder (or a parent of dataset folders)"})
    out: str = field(default="", metadata={"help": "where to write demos.gif and base_paths.png; default dir"})
    gif_episodes: int = field(default=3, metadata={"help": "episodes shown in the GIF"})
    size: int = field(default=256, metadata={"help": "GIF panel size [px]"})

    def validate(self):
        if self.gif_episodes < 1 or self.size < 32:
            raise ConfigError(f"gif_episodes must be >= 1 and size >= 32, got {self.gif_episodes}, {self.size}")


def dataset_folders(directory, say=print):
    """[directory] if it is a dataset, else its sub-folders that are (sorted); error if none. A
    folder of episodes without metadata.json (a generation not finished, or a dataset of one's
    own) is not shown: `say` names each such folder, and what is shown instead."""
    def episodes_in(d):
        return sorted(f for f in os.listdir(d) if f.startswith("episode_") and f.endswith(".npz"))

    if os.path.isfile(os.path.join(directory, "metadata.json")):
        return [directory]
    subs = sorted(os.path.join(directory, d) for d in os.listdir(directory)) if os.path.isdir(directory) else []
    subs = [d for d in subs if os.path.isdir(d)]
    found = [d for d in subs if os.path.isfile(os.path.join(d, "metadata.json"))]
    ignored = [d for d in [directory] + subs if os.path.isdir(d) and d not in found and episodes_in(d)]
    for d in ignored:
        say(f"show-demos: note: {d} holds {len(episodes_in(d))} episode files but no metadata.json (written by "
            f"`mmdirector demos` once a dataset is complete); they are not shown"
            + (f"; shown instead: {', '.join(found)}" if d == directory and found else ""))
    if not found:
        raise ConfigError(f"{directory}: no dataset (metadata.json) here or in its sub-folders"
                          + (f"; {len(ignored)} folder(s) of episodes without one (above)" if ignored else ""))
    return found


def cached_reachability_map(env, folder):
    """env.reachability_map(), cached in folder/reachability_map.npz: dict of arrays (see
    ReachabilityOracle.reachability_map)."""
    path = os.path.join(folder, "reachability_map.npz")
    tag = f"{scene_tag(env.unwrapped.scene)}/{robot.ROBOT_VERSION}"  # a scene file's: by its contents
    if os.path.isfile(path):
        with np.load(path) as f:
            if str(f["tag"]) == tag:
                return {k: f[k] for k in f.files if k != "tag"}
    m = env.unwrapped.reachability_map(progress=True)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        np.savez_compressed(f, tag=np.array(tag), **m)
    os.replace(tmp, path)
    return m


def plot_base_paths(path, scene, rmap, demos, probes=()):
    """Top-down plot of base paths (priv_base_pose) over the reachability map, written to `path`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    from mmdirector.demos.planner import footprints
    # 0 blocked, 1 free, 2 reachable (IK), 3 reachable along an arm-action path
    cat = rmap["free"].astype(int) + rmap["reachable"] + rmap["path_reachable"]
    colours = matplotlib.colors.ListedColormap(["#b0b0b0", "#ffffff", "#c9e7c4", "#6fbf73"])
    xs, ys = rmap["xs"], rmap["ys"]
    h = 0.5 * (xs[1] - xs[0])
    (x0, x1), (y0, y1) = scene.bounds
    fig, ax = plt.subplots(figsize=(10, 10 * (y1 - y0) / (x1 - x0) + 0.8))
    ax.imshow(cat, origin="lower", cmap=colours, vmin=-0.5, vmax=3.5, interpolation="nearest",
              extent=(xs[0] - h, xs[-1] + h, ys[0] - h, ys[-1] + h))
    for poly in footprints(scene):
        ax.add_patch(Polygon(poly, closed=True, facecolor="#8d6e63", edgecolor="k", alpha=0.8, lw=0.8))
    for i, ep in enumerate(demos):
        xy, end = ep["priv_base_pose"][:, :2], int(ep["stage_ends"][0])
        ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=0.8, alpha=0.6, label="demo base paths" if i == 0 else None)
        ax.plot(*xy[0], "o", color="tab:blue", ms=3, alpha=0.7)
        ax.plot(*xy[end], "x", color="tab:red", ms=5, mew=1.2, label="arm stage begins" if i == 0 else None)
    for i, ep in enumerate(probes):
        xy, end = ep["priv_base_pose"][:, :2], int(ep["stage_ends"][0])
        ax.plot(xy[:, 0], xy[:, 1], "--", color="tab:purple", lw=0.8, alpha=0.6, label="probe base paths" if i == 0 else None)
        ax.plot(*xy[end], "s", mfc="none", color="tab:purple", ms=5, label="probe arm stage begins" if i == 0 else None)
    goal = scene.goal
    ax.add_patch(Circle(goal[:2], 0.05, color="k", zorder=5, label="goal"))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scene.name}: {len(demos)} demos, {len(probes)} probes; grey blocked, light green IK-reachable, "
                 f"green reachable along an arm path", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def _joints(proprio):
    """Arm joints (L, 3) from the proprio's scaled joints in [-1, 1]."""
    return robot.JOINT_LOW + (proprio[:, :3].astype(np.float64) + 1) / 2 * (robot.JOINT_HIGH - robot.JOINT_LOW)


def gif_frames(env, episodes, size):
    """Frames (size, 2 * size, 3) uint8: the stored camera image beside a top-down render."""
    from PIL import Image, ImageDraw
    goal = env.unwrapped.goal
    height = 4.0  # [m] camera above the floor (the depth far plane is at 6 m)
    frames = []
    for n, ep in enumerate(episodes):
        # One view per episode, framing its base path and the goal with a margin.
        xy = np.vstack([ep["priv_base_pose"][:, :2], goal[None, :2]])
        centre = (xy.min(0) + xy.max(0)) / 2
        half = (xy.max(0) - xy.min(0)).max() / 2 + 0.6
        fov = float(np.degrees(2 * np.arctan(half / height)))
        eye, target = (*centre, height), (*centre, 0.0)
        q = _joints(ep["proprio"])
        end = int(ep["stage_ends"][0])
        for t in range(len(ep["reward"])):
            cam = ep["image"][t]
            k = max(1, size // cam.shape[0])
            cam = np.kron(cam, np.ones((k, k, 1), np.uint8))  # nearest-neighbour upscale
            cam = np.asarray(Image.fromarray(cam).resize((size, size), Image.NEAREST))
            top, _ = env.unwrapped.world.render(ep["priv_base_pose"][t].astype(np.float64), q[t], size, size,
                                                eye=eye, target=target, up=(1, 0, 0), fov=fov)
            img = Image.fromarray(np.concatenate([cam, top], axis=1))
            stage = "base" if t <= end else "arm"
            extra = " SUCCESS" if ep["reward"][t] > 0 else (" CONTACT" if ep["collision"][t] > 0 else "")
            ImageDraw.Draw(img).text((4, 4), f"episode {n}  t={t}  {stage} stage{extra}", fill=(255, 0, 0))
            frames.append(np.asarray(img))
    return frames


def show_dataset(folder, out, gif_episodes=3, size=256):
    """Write out/demos.gif and out/base_paths.png for the dataset in `folder`; returns their paths."""
    import imageio.v2 as imageio

    import mmdirector
    with open(os.path.join(folder, "metadata.json")) as f:
        meta = json.load(f)
    scene_arg = meta.get("scene_file", meta["environment"])  # a scene file's path, or a built-in's name
    try:
        scene = get_scene(scene_arg)
    except ValueError as e:
        raise ConfigError(f"{folder}/metadata.json: {e}") from None
    try:
        files = list_episodes(folder)
        demos = [load_episode(p, demo=True) for p in files]
        probe_dir = os.path.join(folder, meta.get("probes_dir", "probes"))
        probes = [load_episode(p, demo=True) for p in list_episodes(probe_dir)] if os.path.isdir(probe_dir) else []
    except EpisodeError as e:
        raise ConfigError(str(e)) from None
    os.makedirs(out, exist_ok=True)
    env = mmdirector.make_env(scene_arg, resolution=meta.get("resolution", 64))
    try:
        rmap = cached_reachability_map(env, folder)
        png = os.path.join(out, "base_paths.png")
        plot_base_paths(png, scene, rmap, demos, probes)
        gif = os.path.join(out, "demos.gif")
        tmp = gif + ".tmp.gif"
        imageio.mimsave(tmp, gif_frames(env, demos[:gif_episodes], size), duration=0.15, loop=0)
        os.replace(tmp, gif)
    finally:
        env.close()
    return gif, png


def show_demos_command(opts: ShowDemosOptions):
    folders = dataset_folders(opts.dir)
    parent = folders != [opts.dir]
    for folder in folders:
        out = opts.out or folder
        if parent and opts.out:  # out mirrors dir's sub-folders
            out = os.path.join(opts.out, os.path.basename(os.path.normpath(folder)))
        gif, png = show_dataset(folder, out, opts.gif_episodes, opts.size)
        print(f"{folder}: wrote {gif} and {png}")
    return 0
