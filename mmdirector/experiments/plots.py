"""The report's figures (PNG). Curves are metrics.mean_curve dicts: a mean line and a min..max band
over seeds; every figure says in its title or legend how many seeds / trajectories are behind it."""
from __future__ import annotations

import numpy as np

from mmdirector.paper import AGENT_TITLES, ENV_TITLES
from mmdirector.experiments.tables import count

_COLORS = {"mmdirector": "tab:red", "director": "tab:blue", "dreamerv2": "tab:green", "de": "tab:purple",
           "dg": "tab:orange", "no": "tab:brown", "flat": "tab:pink", "explore": "tab:olive", "modified": "tab:cyan",
           "near": "tab:green", "mid": "tab:orange", "far": "tab:red"}


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def color(name: str, i: int = 0):
    return _COLORS.get(name, f"C{i % 10}")


def title(env: str) -> str:
    return ENV_TITLES.get(env, env)


def _curve(ax, label, curve, c):
    ax.plot(curve["steps"], curve["mean"], "-", color=c, label=f"{label} ({count(curve['seeds'], 'seed')})")
    if curve["seeds"] > 1:
        ax.fill_between(curve["steps"], curve["lo"], curve["hi"], color=c, alpha=0.2, lw=0)


def _axes(ax, budget):
    ax.set_xlabel("environment steps (RL)")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlim(0, max(budget, 1))
    ax.legend(fontsize=7, loc="upper left")


def success_curves(path: str, env: str, curves: dict, budget: int):
    """One line per agent: {agent: curve}."""
    panels(path, env, [("success rate (mean, band = min..max over seeds)", curves, budget)], width=5.5)


def panels(path: str, env: str, groups: list, width: float = 5.0):
    """Side-by-side curve panels: [(panel title, {label: curve}, budget)] (the ablations)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(width * len(groups), 3.5), squeeze=False)
    for ax, (name, curves, budget) in zip(axes[0], groups):
        for i, (label, curve) in enumerate(curves.items()):
            _curve(ax, AGENT_TITLES.get(label, label), curve, color(label, i))
        _axes(ax, budget)
        ax.set_title(f"{title(env)}: {name}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def start_areas(path: str, env: str, agent: str, curves: dict, budget: int, reference=None):
    """One line per start area ({area: curve}); reference = (label, success rate) drawn dashed."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for i, (area, curve) in enumerate(curves.items()):
        _curve(ax, f"start area {area}", curve, color(area, i))
    if reference is not None:
        ax.axhline(reference[1], color="grey", ls="--", lw=1, label=reference[0])
    _axes(ax, budget)
    ax.set_title(f"{title(env)}: {AGENT_TITLES.get(agent, agent)} from three start areas", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def arm_selection_maps(path: str, env: str, maps: dict, rmap):
    """env: a scene's name or the path of its scene file. One panel per agent: {agent: (poses (n, 3), successful trajectories, all trajectories)},
    the base placements of its arm selections over the oracle's reachability map."""
    from mmdirector.sim.pictures import draw_scene, plot_reachability_map
    from mmdirector.sim.scenes import get_scene
    plt = pyplot()
    n = len(maps)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    try:
        scene = get_scene(env)
    except ValueError:
        scene = None
    for ax, (agent, (poses, wins, total)) in zip(axes.flat, maps.items()):
        if scene is not None and rmap is not None:
            plot_reachability_map(ax, scene, rmap)
        elif scene is not None:
            draw_scene(ax, scene)
        if len(poses):
            ax.scatter(poses[:, 0], poses[:, 1], s=8, color="tab:blue", alpha=0.6, lw=0)
        ax.set_title(f"{AGENT_TITLES.get(agent, agent)}: {len(poses)} arm selections\n"
                     f"from {wins} successful of {total} trajectories", fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(f"{title(scene.name if scene is not None else env)}: base placements where the arm was selected (evaluation, successful "
                 f"trajectories){'' if rmap is not None else ' - no reachability_map.npz in the runs'}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def first_arm_histograms(path: str, env: str, rows: dict, near: float):
    """Per agent, histograms of the base-goal distance at the first arm selection of successful
    and failed episodes: {agent: metrics.first_arm_distances(...)}; the near threshold marked."""
    plt = pyplot()
    agents = list(rows)
    fig, axes = plt.subplots(1, len(agents), figsize=(max(5.5, 2.6 * len(agents) + 0.6), 2.8), sharex=True, squeeze=False)
    bins = np.arange(0.3, 1.5 + 1e-9, 0.05)
    for ax, a in zip(axes[0], agents):
        for kind, colour in (("success", "tab:green"), ("failure", "tab:red")):
            d = np.clip(rows[a][kind], bins[0], bins[-1])  # beyond the range: in the edge bins
            ax.hist(d, bins, color=colour, alpha=0.6, label=f"{kind} ({len(d)})")
        ax.axvline(near, color="k", lw=0.8, ls="--")
        ax.set_title(AGENT_TITLES.get(a, a), fontsize=8)
        ax.set_xlabel("distance at first arm selection [m]", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6)
    axes[0][0].set_ylabel("episodes", fontsize=7)
    fig.suptitle(f"{title(env)}: where the arm is first selected (evaluation; dashed: {near} m)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def oracle_bars(path: str, env: str, rows: dict):
    """Precision and recall of the arm selections against the oracle, per agent: {agent: agreement}."""
    plt = pyplot()
    agents = list(rows)
    x = np.arange(len(agents))
    fig, ax = plt.subplots(figsize=(max(3.5, 1.1 * len(agents) + 1.5), 3.2))
    prec = [rows[a]["precision"] for a in agents]
    rec = [rows[a]["recall"] for a in agents]
    ax.bar(x - 0.2, np.nan_to_num(prec), 0.4, label="precision")
    ax.bar(x + 0.2, np.nan_to_num(rec), 0.4, label="recall")
    for i, (p, r) in enumerate(zip(prec, rec)):  # undefined (no arm selection / no reachable pose): not a 0 bar
        for dx, v in ((-0.2, p), (0.2, r)):
            if not np.isfinite(v):
                ax.text(x[i] + dx, 0.02, "n/a", ha="center", va="bottom", fontsize=6, rotation=90)
    ax.set_xticks(x, [f"{AGENT_TITLES.get(a, a)}\n({rows[a]['arm_selections']} arm)" for a in agents], fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.set_title(f"{title(env)}: arm selections vs the oracle (evaluation)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
