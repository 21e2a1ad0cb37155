"""Running one episode of the agent in an environment, in training-sample mode (epsilon-greedy,
fixed length, stored in the replay) or evaluation-sample mode (greedy, ends at success or
collision), recording what the metrics and figures need."""
from __future__ import annotations

import numpy as np
import torch

from mmdirector.scoring import agreement, arm_selection_stats, wilson_interval
from mmdirector.paper import NEAR_GOAL_M
from mmdirector.sim import actions as action_table

A = action_table.NUM_ACTIONS
# (1, 2) selection masks that force one embodiment (agent.decide's and agent.act's mask)
BASE_MASK = torch.eye(2)[[action_table.BASE]]
ARM_MASK = torch.eye(2)[[action_table.ARM]]


def run_episode(env, agent, seed: int, greedy: bool, keep_frames: bool = False, on_step=None) -> dict:
    """Returns {"steps": list of per-step dicts in the episode format (index t: o_t, a_{t-1}),
    "trace": per-decision arrays (base_pose, selected embodiment, action, ...), "success", ...}.
    on_step(t, carry, out, info), for diagnostics, is called after each action is chosen, before
    it is executed (carry: the agent's state after this step's observation, its posterior first;
    out: agent.decide's dict, whose arm_value keys, if the hook sets them, go into the trace; info:
    the environment's info of that observation)."""
    obs, info = env.reset(seed=int(seed))
    carry, first = None, True
    prev_action = np.zeros(A, np.float32)
    prev_mask = np.zeros(2, np.float32)
    reward, collision, terminated = 0.0, 0.0, False
    steps, trace, frames = [], {"base_pose": [], "selected": [], "action": [], "goal_distance_2d": []}, []
    uses_selector = agent.beh_cfg.selector
    latch = greedy and agent.beh_cfg.arm_latch  # beh.arm_latch (evaluation): the first arm selection holds
    latched = False
    explore = 0 if greedy else agent.beh_cfg.arm_explore  # beh.arm_explore (collection): arm steps to add
    arm_run = 0  # consecutive arm selections so far
    while True:
        post = agent.observe(obs, carry, first)
        action, onehot, out = agent.decide(post, greedy, mask=ARM_MASK if latched else None)
        if explore and arm_run >= 2 and int(np.argmax(out["mask"])) == action_table.BASE:  # (a selector: validated)
            explore -= 1  # the selector ends an arm stage: the arm acts once more, decided on the same state
            action, onehot, out = agent.decide(post, greedy, mask=ARM_MASK)
        carry = (post, onehot)
        if on_step is not None:
            on_step(len(steps), carry, out, info)
        step = {"image": obs["image"], "depth": obs["depth"], "proprio": obs["proprio"],
                "rays": obs.get("rays", np.zeros(0, np.float32)), "action": prev_action, "mask": prev_mask,
                "reward": np.float32(reward), "collision": np.float32(collision), "is_first": first,
                "is_last": False, "is_terminal": False}
        steps.append(step)
        # the embodiment selection: the selector's mask, or the action's group (post-hoc) without one
        selected = int(np.argmax(out["mask"])) if uses_selector else int(action_table.GROUP[action])
        latched = latched or (latch and selected == action_table.ARM)
        arm_run = arm_run + 1 if selected == action_table.ARM else 0
        trace["base_pose"].append(info["base_pose"])
        trace["selected"].append(selected)
        trace["action"].append(action)
        trace["goal_distance_2d"].append(info["goal_distance_2d"])
        for key in ("arm_value", "arm_value_greedy"):  # beh.select_rollouts / diagnostics: the imagined arm rollouts' mean reachability reward
            if key in out:
                trace.setdefault(key, []).append(out[key])
        if keep_frames:
            frames.append((obs["image"], out["subgoal"]))
        obs, reward, terminated, truncated, info = env.step(action)
        collision = float(info["collision"])
        prev_action = np.eye(A, dtype=np.float32)[action]
        prev_mask = np.eye(2, dtype=np.float32)[action_table.GROUP[action]]
        first = False
        if terminated or truncated:
            break
    steps.append({"image": obs["image"], "depth": obs["depth"], "proprio": obs["proprio"],
                  "rays": obs.get("rays", np.zeros(0, np.float32)), "action": prev_action, "mask": prev_mask,
                  "reward": np.float32(reward), "collision": np.float32(collision), "is_first": False,
                  "is_last": True, "is_terminal": bool(terminated)})
    if keep_frames:
        frames.append((obs["image"], None))
    return {"steps": steps, "trace": {k: np.asarray(v) for k, v in trace.items()}, "frames": frames,
            "success": bool(info["success"]), "collision": any(s["collision"] > 0 for s in steps),
            "length": len(steps) - 1, "final_pose": info["base_pose"], "seed": int(seed)}


def forked_rng(device: torch.device):
    """torch.random.fork_rng over the CPU's and, on CUDA, `device`'s generator: the draws made
    inside leave the caller's random stream as it was."""
    return torch.random.fork_rng(devices=[device.index or 0] if device.type == "cuda" else [])


def evaluation_episodes(env, agent, seeds, keep_first_frames: bool = False, on_step=None) -> list:
    """Greedy episodes from the environment seeds `seeds` (any iterable, a progress bar too), as
    `Trainer.evaluate` runs them. Each episode's own random draws (the posterior's latents, and
    the levels that sample in evaluation: beh.eval_sample, beh.select_rollouts) are seeded by its
    environment seed, under fork_rng: an evaluation episode replays exactly from its seed
    (studies/tools/held_arm.py), and the caller's random stream (training's) is left as it was."""
    results = []
    with forked_rng(agent.device):
        for i, seed in enumerate(seeds):
            torch.manual_seed(int(seed))
            results.append(run_episode(env, agent, int(seed), greedy=True,
                                       keep_frames=keep_first_frames and i == 0, on_step=on_step))
    return results


def oracle_handover_episode(agent, env, seed: int, on_step=None) -> dict:
    """One greedy episode that drives the base until the ground-truth oracle says the goal is
    reachable from the base pose, then forces the arm (the diagnostic scripts' "what if the
    selection were perfect" episode). on_step(t, t_arm, carry, out, info) is called after each
    action is chosen, before it is executed (t_arm: the first oracle-reachable step or None;
    carry: the agent's state after this step's observation; info: the environment's info of that
    observation). Returns success, oracle_reachable_at and length."""
    obs, info = env.reset(seed=int(seed))
    carry, t_arm = None, None
    for t in range(env.max_steps):
        if t_arm is None and env.unwrapped.reachable(info["base_pose"]):
            t_arm = t
        index, carry, out = agent.act(obs, carry, t == 0, True, mask=ARM_MASK if t_arm is not None else BASE_MASK)
        if on_step is not None:
            on_step(t, t_arm, carry, out, info)
        obs, _, terminated, truncated, info = env.step(index)
        if terminated or truncated:
            break
    return {"success": bool(info["success"]), "oracle_reachable_at": t_arm, "length": t + 1}


def selection_metrics(episodes: list, env=None, near: float = NEAR_GOAL_M) -> dict:
    """The paper's selection metrics (Table II, arm_selection_stats) plus oracle agreement: with
    env, precision and recall of "arm selected" against the ground-truth oracle
    env.reachable(base_pose) at every decision."""
    wins = sum(bool(e["success"]) for e in episodes)
    out = {"success_rate": wins / len(episodes),
           "success_ci95": list(wilson_interval(wins, len(episodes))),
           "collision_rate": float(np.mean([e["collision"] for e in episodes])),
           "episode_length": float(np.mean([e["length"] for e in episodes])),
           **arm_selection_stats([dict(e["trace"], length=e["length"]) for e in episodes], near)}
    if env is not None:
        arm = np.concatenate([e["trace"]["selected"] for e in episodes]) == 1
        reach = env.unwrapped.reachable_many(np.concatenate([e["trace"]["base_pose"] for e in episodes]))
        ends = np.cumsum([len(e["trace"]["base_pose"]) for e in episodes])
        for e, part in zip(episodes, np.split(reach, ends[:-1])):  # for the traces file and the failure breakdown
            e["trace"]["reachable"] = part
        agree = agreement(arm, reach)
        out["oracle_precision"], out["oracle_recall"] = agree["precision"], agree["recall"]
        out["reachable_decisions"] = agree["reachable"]
    return out


def save_traces(path, episodes: list):
    """Evaluation traces for reports, one .npz: per decision (concatenated over episodes)
    episode index, base_pose (x, y, yaw), selected embodiment (0 base, 1 arm), action, goal
    distance, oracle reachability; per episode success, collision, length, seed."""
    import os
    idx = np.concatenate([np.full(len(e["trace"]["selected"]), i) for i, e in enumerate(episodes)])
    data = {"episode": idx, **{k: np.concatenate([e["trace"][k] for e in episodes]) for k in episodes[0]["trace"]},
            "success": np.array([e["success"] for e in episodes]), "collision": np.array([e["collision"] for e in episodes]),
            "length": np.array([e["length"] for e in episodes]), "seed": np.array([e["seed"] for e in episodes])}
    tmp = path + ".tmp.npz"
    np.savez_compressed(tmp, **data)
    os.replace(tmp, path)
