"""Pictures of the environments: overview, robot camera (RGB and depth), top-down maps.

`draw_scene` and `plot_reachability_map` are the shared top-down drawing helpers: the
reachability figure here, the demonstrations' base-path plot and the agent's arm-selection maps
all draw on them.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from mmdirector.sim import robot
from mmdirector.sim.scenes import SCENES, Scene


@dataclass(frozen=True)
class RenderOptions:
    env: str = field(default="all", metadata={"help": "environment short name, the path of a scene file (*.json, docs/scenes.md), or all"})
    out: str = field(default="runs/render", metadata={"help": "output folder"})
    resolution: int = field(default=64, metadata={"help": "camera resolution (square)"})
    steps: int = field(default=60, metadata={"help": "length of the rendered episode"})
    seed: int = field(default=0, metadata={"help": "start-pose seed"})
    docs: bool = field(default=False, metadata={"help": "also write the small README pictures into docs/"})
    reachability: bool = field(default=True, metadata={"help": "also compute and draw the reachability map"})


def _quat_yaw(q):
    x, y, z, w = q
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def draw_scene(ax, scene: Scene, goal=True):
    """Obstacles (footprints), the goal and the start area on a matplotlib axis (top-down)."""
    import matplotlib.patches as mpatches

    for o in scene.obstacles:
        if o.kind == "box":
            hx, hy = o.size[0], o.size[1]
            yaw = _quat_yaw(o.quaternion)
            corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
            c, s = np.cos(yaw), np.sin(yaw)
            pts = corners @ np.array([[c, s], [-s, c]]) + np.asarray(o.position[:2])
            ax.add_patch(mpatches.Polygon(pts, closed=True, color=o.rgba[:3], alpha=0.8, lw=0))
        else:
            radius, length = o.size
            x, y, z, w = o.quaternion
            axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
            a = np.asarray(o.position) - axis * length / 2
            b = np.asarray(o.position) + axis * length / 2
            ax.plot([a[0], b[0]], [a[1], b[1]], color=o.rgba[:3], lw=3, solid_capstyle="round")
    lo, hi = scene.start_areas["far"]
    ax.add_patch(mpatches.Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, ls="--",
                                    ec="grey", lw=1, label="start area (far)"))
    if goal:
        ax.plot(scene.goal[0], scene.goal[1], "o", color="black", ms=7, label="goal")
    (x0, x1), (y0, y1) = scene.bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_reachability_map(ax, scene: Scene, rmap: dict):
    """Shade the base positions from which the goal is reachable (oracle) over the scene."""
    from matplotlib.colors import ListedColormap

    img = np.zeros(rmap["reachable"].shape)
    img[~rmap["free"]] = 1
    img[rmap["reachable"]] = 2
    img[rmap["path_reachable"]] = 3
    cmap = ListedColormap(["white", "#d9d9d9", "#fdd49e", "#a1d99b"])
    dx = rmap["xs"][1] - rmap["xs"][0]
    extent = (rmap["xs"][0] - dx / 2, rmap["xs"][-1] + dx / 2, rmap["ys"][0] - dx / 2, rmap["ys"][-1] + dx / 2)
    ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=0, vmax=3, interpolation="nearest")
    draw_scene(ax, scene)


def draw_robot(ax, base_pose, color="tab:blue"):
    import matplotlib.patches as mpatches

    x, y, yaw = base_pose
    ax.add_patch(mpatches.Circle((x, y), robot.BASE_RADIUS, fill=False, ec=color, lw=1.5))
    ax.arrow(x, y, 0.3 * np.cos(yaw), 0.3 * np.sin(yaw), head_width=0.06, color=color)


def reachability_figure(env, path, rmap=None):
    """Write the reachability map of an env as a PNG; returns the map."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rmap = rmap if rmap is not None else env.reachability_map(progress=True)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    plot_reachability_map(ax, env.scene, rmap)
    ax.set_title(f"{env.scene.name}: base positions that reach the goal\n"
                 "green: reachable with an arm path, orange: end pose only, grey: base collides", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return rmap


def scripted_episode(env, seed, steps):
    """A simple privileged controller for pictures: aim, drive to ~0.6 m, then the oracle's arm
    plan (the expert in mmdirector.demos is the real one). Returns the frames (overview, camera)."""
    from mmdirector.sim import actions
    from mmdirector.sim.reachability import aim_error

    obs, info = env.reset(seed=seed)
    frames = [(env.render(), obs["image"], obs["depth"])]
    plan = None
    for _ in range(steps):
        pose = info["base_pose"]
        if plan is None:
            d = np.hypot(*(env.goal[:2] - pose[:2]))
            err = -aim_error(pose, env.goal)  # > 0: the aim lies to the left
            if abs(err) > actions.YAW_STEP / 2:
                a = actions.index_of("yaw_left" if err > 0 else "yaw_right")
            elif d > 0.62:
                a = actions.index_of("forward")
            else:
                plan = env.oracle.plan_arm(pose) or []
                a = plan.pop(0) if plan else actions.ARM_HOLD
        else:
            a = plan.pop(0) if plan else actions.ARM_HOLD
        obs, _, term, trunc, info = env.step(a)
        frames.append((env.render(), obs["image"], obs["depth"]))
        if info["success"] and plan == []:
            break
    return frames


def _upscale(img, size):
    k = max(1, size // img.shape[0])
    return np.kron(img, np.ones((k, k, 1), dtype=img.dtype))


def render_command(opts: RenderOptions):
    import imageio.v2 as imageio
    from tqdm import tqdm

    from mmdirector import make_env
    from mmdirector.sim.scenes import scene_option

    if opts.env != "all":
        scene_option(opts.env, or_all=True)
    scenes = list(SCENES) if opts.env == "all" else [opts.env]  # names, or a scene file's path
    os.makedirs(opts.out, exist_ok=True)
    tiles, names = [], []
    for scene in tqdm(scenes, desc="render"):
        env = make_env(scene, resolution=opts.resolution, mode="eval")
        name = env.scene.name
        names.append(name)
        frames = scripted_episode(env, opts.seed, opts.steps)
        ov, rgb, depth = frames[0]
        depth3 = np.repeat(depth, 3, axis=-1)
        imageio.imwrite(os.path.join(opts.out, f"{name}_overview.png"), ov)
        imageio.imwrite(os.path.join(opts.out, f"{name}_camera_rgb.png"), _upscale(rgb, 256))
        imageio.imwrite(os.path.join(opts.out, f"{name}_camera_depth.png"), _upscale(depth3, 256))
        gif = [np.concatenate([o, _upscale(c, o.shape[0])], axis=1) for o, c, _ in frames]
        imageio.mimsave(os.path.join(opts.out, f"{name}_episode.gif"), gif, duration=0.12, loop=0)
        end_ov, end_rgb, _ = frames[-1]
        tiles.append(np.concatenate([ov, _upscale(rgb, 256), _upscale(depth3, 256), _upscale(end_rgb, 256)], 1))
        if opts.reachability:
            reachability_figure(env, os.path.join(opts.out, f"{name}_reachability.png"))
        env.close()
    sheet = np.concatenate(tiles, axis=0)
    imageio.imwrite(os.path.join(opts.out, "environments.png"), sheet)
    print(f"wrote {len(names)} environments to {opts.out}/ (overview, camera RGB/depth, episode GIF"
          f"{', reachability map' if opts.reachability else ''}); contact sheet: {opts.out}/environments.png")
    if opts.docs:
        os.makedirs("docs", exist_ok=True)
        small = sheet[::2, ::2]
        imageio.imwrite(os.path.join("docs", "environments.png"), small)
        if opts.reachability:
            import shutil
            for name in names:
                shutil.copy(os.path.join(opts.out, f"{name}_reachability.png"), os.path.join("docs", f"{name}_reachability.png"))
    return 0
