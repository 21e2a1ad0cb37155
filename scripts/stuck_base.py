"""Diagnose the base that holds after a failed arm stage (the largest failure class of the Empty
runs): replay greedy evaluation episodes of a trained run and, at the first base step after an
arm stage that did not reach the goal, print

  - the worker's probabilities of the five base actions given the manager's subgoal;
  - the world model's imagined arm reachability after forcing k base steps forward (k = 0..4),
    i.e. whether the model knows that a short approach would make the arm succeed;
  - the real outcome when the base is forced forward k steps and the agent then continues.

  python scripts/stuck_base.py RUN_DIR [episodes] [TRACE]

Episodes use the final evaluation's seeds 10000000 + i, or with TRACE (an eval_traces/*.npz of
the run) the seeds of its failed episodes.

Nothing in RUN_DIR changes (the run is loaded from a temporary copy without its episodes).
"""
import sys

import numpy as np
import torch

from mmdirector.behavior.rewards import predictive_reachability
from mmdirector.sim import actions as A
from mmdirector.train.loop import trainer_on_copy

BASE_ACTIONS = [i for i in range(A.NUM_ACTIONS) if A.GROUP[i] == A.BASE]
FORWARD = A.index_of("forward")


def main(src, episodes=20, trace=None, reps=32):
    tr = trainer_on_copy(src)
    agent, env, beh, wm = tr.agent, tr.eval_env, tr.agent.beh, tr.agent.wm
    wm.eval()
    arm_mask, base_mask = torch.tensor([[0.0, 1.0]]), torch.tensor([[1.0, 0.0]])
    eye = torch.eye(A.NUM_ACTIONS)

    def observe(post, prev, obs, first):
        batch = {k: torch.as_tensor(np.asarray(v))[None, None] for k, v in obs.items()}
        batch["action"], batch["is_first"] = prev[:, None], torch.tensor([[first]])
        inp = wm.preprocess(batch)
        state = post if post is not None else wm.rssm.initial(1)
        post, _ = wm.rssm.obs_step(state, inp["action"][:, 0], wm.encode(inp["pixels"], inp["vector"])[:, 0],
                                   inp["is_first"][:, 0])
        return post

    def imagined_arm_after_forward(post, k):
        state = {key: v.expand(reps, *v.shape[1:]).clone() for key, v in post.items()}
        for _ in range(k):
            state = wm.rssm.img_step(state, eye[FORWARD].expand(reps, -1))
        roll = beh.imagine(wm, state, mask=arm_mask.expand(reps, 2))
        return float(predictive_reachability(roll["reward"], roll["collision"], beh.cfg.reward_threshold,
                                             beh.cfg.collision_threshold).float().mean())

    def continue_greedy(e, post, prev, obs, info, forced):
        """Play the agent greedily from here, the first `forced` steps forced to `forward`."""
        t = 0
        while True:
            with torch.no_grad():
                post = observe(post, prev, obs, False)
                action, _, _ = beh.act(wm.rssm.feat(post).float(), True)
            index = FORWARD if t < forced else int(action[0].argmax())
            prev = eye[index][None]
            obs, _, terminated, truncated, info = e.step(index)
            t += 1
            if terminated or truncated:
                return bool(info["success"])

    found = []
    torch.manual_seed(0)
    print(f"{src}: {tr.counters['env_steps']} env steps")
    if trace:
        t = np.load(trace)
        seeds = [int(x) for x, ok in zip(t["seed"], t["success"]) if not ok][:episodes]
    else:
        seeds = [10_000_000 + i for i in range(episodes)]
    for i, seed in enumerate(seeds):
        obs, info = env.reset(seed=seed)
        post, prev, first, was_arm = None, torch.zeros(1, A.NUM_ACTIONS), True, False
        while True:
            with torch.no_grad():
                post = observe(post, prev, obs, first)
                feat = wm.rssm.feat(post).float()
                action, mask, subgoal = beh.act(feat, True)
            first = False
            arm_now = bool(mask[0, 1] > 0.5)
            if was_arm and not arm_now:
                with torch.no_grad():
                    probs = beh.worker.logits(torch.cat([feat, subgoal, base_mask], -1), beh.allowed(base_mask))[0, 0].exp()
                    imag = [round(imagined_arm_after_forward(post, k), 2) for k in range(5)]
                print(f"episode {i} (seed {seed}): arm stage ended at {info['goal_distance_2d']:.2f} m; worker base "
                      + ", ".join(f"{A.NAMES[j]} {float(probs[j]):.2f}" for j in BASE_ACTIONS)
                      + f"; imagined arm reachability after k forward steps (k=0..4) {imag}")
                # the real outcome of k forced forward steps, from the same episode seed and prefix
                real = []
                for k in range(5):
                    real.append(replay_and_force(tr, seed, k, observe, continue_greedy))
                print(f"    real success after k forced forward steps (k=0..4): {real}")
                found.append({"seed": seed, "distance": float(info["goal_distance_2d"]),
                              "base_probs": {A.NAMES[j]: float(probs[j]) for j in BASE_ACTIONS},
                              "imagined_after_forward": imag, "real_after_forward": real})
                break
            was_arm = arm_now
            prev = action
            obs, _, terminated, truncated, info = env.step(int(action[0].argmax()))
            if terminated or truncated:
                print(f"episode {i}: {'success' if info['success'] else 'failed'} without a failed arm stage")
                break
    print(f"{len(found)} of {len(seeds)} episodes had a failed arm stage")
    return found


def replay_and_force(tr, seed, k, observe, continue_greedy):
    """Replay the greedy episode up to the end of its first arm stage, then force k forward steps."""
    env, beh, wm = tr.eval_env, tr.agent.beh, tr.agent.wm
    eye = torch.eye(A.NUM_ACTIONS)
    obs, info = env.reset(seed=seed)
    post, prev, first, was_arm = None, torch.zeros(1, A.NUM_ACTIONS), True, False
    while True:
        with torch.no_grad():
            post = observe(post, prev, obs, first)
            action, mask, _ = beh.act(wm.rssm.feat(post).float(), True)
        first = False
        arm_now = bool(mask[0, 1] > 0.5)
        if was_arm and not arm_now:
            # undo the observation of this step: continue_greedy observes obs again
            return continue_greedy(env, post_before, prev, obs, info, k)
        was_arm, post_before = arm_now, post
        prev = action
        obs, _, terminated, truncated, info = env.step(int(action[0].argmax()))
        if terminated or truncated:
            return bool(info["success"])


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20, sys.argv[3] if len(sys.argv) > 3 else None)
