"""Figures of a training run, regenerated at every evaluation (PNG / GIF in the run folder):

  success_curve.png        evaluation success rate against environment steps, with the policy
                           right after pre-training and a random policy for comparison
  arm_selections.png       base placements where the arm was selected, over the oracle's map
  imagined_rollouts.png    one 18-step imagined arm rollout decoded to images, with its predicted
                           task rewards and collisions and the reachability decision, for a start
                           near and one far from the goal
  eval_episode.gif         an evaluation episode, camera image beside the decoded current subgoal
"""
from __future__ import annotations

import json
import os

import numpy as np
import torch

from mmdirector import config
from mmdirector.sim import actions as action_table
from mmdirector.sim.reachability import aim_yaw


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def write_all(trainer, results):
    run = trainer.run
    success_curve(run, random_policy_success(trainer))
    arm_selection_map(trainer.eval_env, results, os.path.join(run, "arm_selections.png"), reachability_map(trainer))
    imagined_rollouts(trainer.agent, trainer.eval_env, os.path.join(run, "imagined_rollouts.png"))
    frames = results[0]["frames"]
    if frames:
        eval_gif(trainer.agent, frames, os.path.join(run, "eval_episode.gif"))


def reachability_map(trainer):
    """The oracle's map, cached in the run folder."""
    path = os.path.join(trainer.run, "reachability_map.npz")
    if os.path.exists(path):
        with np.load(path) as d:
            return {k: d[k] for k in d.files}
    m = trainer.eval_env.reachability_map()
    np.savez_compressed(path, **m)
    return m


def random_policy_success(trainer, episodes=20):
    """Success rate of uniformly random actions in evaluation mode (cached in the run folder)."""
    path = os.path.join(trainer.run, "random_policy.json")
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)["success_rate"]
    env, rng, wins = trainer.eval_env, np.random.default_rng(0), 0
    for i in range(episodes):
        env.reset(seed=20_000_000 + i)
        while True:
            _, _, term, trunc, info = env.step(int(rng.integers(action_table.NUM_ACTIONS)))
            if term or trunc:
                wins += info["success"]
                break
    rate = wins / episodes
    with open(path, "w") as f:
        json.dump({"success_rate": rate, "episodes": episodes}, f)
    return rate


def success_curve(run, random_rate):
    plt = pyplot()
    rows = [config.loads_metrics(line) for line in open(os.path.join(run, "eval.jsonl")) if line.strip()]
    steps = [r["env_steps"] for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(steps, [r["success_rate"] for r in rows], "o-", label="MMDirector agent (greedy)")
    pre = [r for r in rows if r["tag"] == "pretrained"]
    if pre:
        ax.axhline(pre[0]["success_rate"], color="tab:orange", ls="--", label="after pre-training")
    ax.axhline(random_rate, color="grey", ls=":", label="random policy")
    ax.set_xlabel("environment steps (RL)")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(run, "success_curve.png"), dpi=110)
    plt.close(fig)


def arm_selection_map(env, results, path, rmap, title=None):
    """Base placements of the arm selections (successful trajectories filled) over the oracle map."""
    from mmdirector.sim.pictures import plot_reachability_map
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    plot_reachability_map(ax, env.unwrapped.scene, rmap)
    for e in results:
        poses = e["trace"]["base_pose"][e["trace"]["selected"] == 1]
        if len(poses):
            ax.scatter(poses[:, 0], poses[:, 1], s=9, c="tab:blue" if e["success"] else "none",
                       edgecolors="tab:blue", linewidths=0.6)
    ax.set_title(title or "arm selections (filled: successful episodes) over the reachability map", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@torch.no_grad()
def imagine_from(agent, obs, arm=True):
    """Posterior of one observation, then an H-step imagined rollout with the embodiment fixed.
    Returns images (H+1, R, R, 3) uint8, reward (H+1,), collision (H+1,), reachable bool."""
    state = agent.observe(obs, None, True)  # the posterior only: no decision is needed here
    beh, wm, c = agent.beh, agent.wm, agent.beh_cfg
    mask = torch.tensor([[0.0, 1.0] if arm else [1.0, 0.0]], device=agent.device)
    if not c.selector:
        mask = torch.ones_like(mask)
    feats = [wm.rssm.feat(state).float()]
    for t in range(c.horizon):
        if t % c.subgoal_every == 0:
            _, subgoal = beh.choose_subgoal(feats[-1], mask, greedy=True)
        action = beh.choose_action(feats[-1], subgoal, mask, 0.0, greedy=True)
        state = wm.rssm.img_step(state, action)
        feats.append(wm.rssm.feat(state).float())
    feat = torch.cat(feats)  # (H+1, F)
    reward, collision = wm.predict(feat)
    images = (wm.decode(feat)["image"].clamp(0, 1).cpu().numpy() * 255).astype(np.uint8)
    reach = bool(beh.reachable(reward[:, None], collision[:, None])[0])
    return images, reward.cpu().numpy(), collision.cpu().numpy(), reach


def imagined_rollouts(agent, env, path):
    plt = pyplot()
    goal = env.unwrapped.goal
    near_xy = goal[:2] - np.array([0.55, 0.0])
    lo, hi = env.unwrapped.scene.start_areas["far"]
    far_xy = (np.array(lo[:2]) + np.array(hi[:2])) / 2
    starts = {"near the goal": [*near_xy, aim_yaw(near_xy, goal)], "far from the goal": [*far_xy, aim_yaw(far_xy, goal)]}
    H = agent.beh_cfg.horizon
    fig, axes = plt.subplots(4, H + 1, figsize=(H + 1, 5.2), gridspec_kw={"height_ratios": [1, 1.1, 1, 1.1]})
    for row, (name, pose) in enumerate(starts.items()):
        try:
            obs, _ = env.reset(options={"base_pose": pose})
        except ValueError:  # the pose collides in this scene: use a start-area pose instead
            obs, _ = env.reset(seed=0)
        images, reward, collision, reach = imagine_from(agent, obs)
        for t in range(H + 1):
            ax = axes[2 * row, t]
            ax.imshow(images[t])
            ax.axis("off")
            ax.set_title(f"{reward[t]:.2f}", fontsize=6, color="green" if reward[t] > agent.beh_cfg.reward_threshold else "black")
        gs = axes[2 * row + 1, 0].get_gridspec()
        for ax in axes[2 * row + 1]:
            ax.remove()
        ax = fig.add_subplot(gs[2 * row + 1, :])
        ax.plot(reward, "o-", ms=3, label="predicted task reward")
        ax.plot(collision, "s-", ms=3, label="predicted collision")
        ax.axhline(agent.beh_cfg.reward_threshold, color="green", ls="--", lw=0.8)
        ax.axhline(agent.beh_cfg.collision_threshold, color="red", ls="--", lw=0.8)
        ax.set_xlim(-0.5, H + 0.5)
        ax.set_ylabel(name, fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6, loc="upper left")
        ax.set_title(f"arm rollout from a start {name}: predictive reachability = {reach}"
                     f" -> {'arm' if reach else 'base'} preferred", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def eval_gif(agent, frames, path):
    import imageio.v2 as imageio
    out = []
    for image, subgoal in frames:
        goal_img = agent.decode_subgoal(subgoal) if subgoal is not None else np.zeros_like(image)
        if goal_img.shape != image.shape:
            goal_img = np.asarray(torch.nn.functional.interpolate(
                torch.as_tensor(goal_img).permute(2, 0, 1)[None].float(), size=image.shape[:2])[0].permute(1, 2, 0)
            ).astype(np.uint8)
        pair = np.concatenate([image, np.full((image.shape[0], 2, 3), 255, np.uint8), goal_img], 1)
        out.append(np.kron(pair, np.ones((3, 3, 1), np.uint8)))
    imageio.mimsave(path, out, duration=0.15, loop=0)
