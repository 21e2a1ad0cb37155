"""Diagnose the base that holds after a failed arm stage (the largest failure class of the Empty
runs): replay greedy evaluation episodes of a trained run and, at the first base step after an
arm stage that did not reach the goal, print

  - the worker's probabilities of the five base actions given the manager's subgoal;
  - the world model's imagined arm reachability after forcing k base steps forward (k = 0..4),
    i.e. whether the model knows that a short approach would make the arm succeed;
  - the real outcome when the base is forced forward k steps and the agent then continues.

  python studies/tools/stuck_base.py RUN_DIR [episodes] [TRACE]

Episodes use the final evaluation's seeds 10000000 + i, or with TRACE (an eval_traces/*.npz of
the run) the seeds of its failed episodes.

Nothing in RUN_DIR changes (the run is loaded from a temporary copy without its episodes).
"""
from _args import arguments, integer

import numpy as np
import torch

from mmdirector.sim import actions as A
from mmdirector.train.episodes import ARM_MASK, BASE_MASK
from mmdirector.train.loop import trainer_on_copy

BASE_ACTIONS = [i for i in range(A.NUM_ACTIONS) if A.GROUP[i] == A.BASE]
FORWARD = A.index_of("forward")


def main(src, episodes=20, trace=None, reps=32):
    tr = trainer_on_copy(src)
    agent, env, beh, wm = tr.agent, tr.eval_env, tr.agent.beh, tr.agent.wm
    eye = torch.eye(A.NUM_ACTIONS)

    def to_arm_end(seed):
        """Play the greedy agent from the episode seed to the first base decision after an arm
        stage. Returns (obs, info, carry before that decision, the posterior and decide's dict of
        that decision) there, or the episode's success (bool) when it ends first."""
        obs, info = env.reset(seed=seed)
        carry, was_arm = None, False
        while True:
            post = agent.observe(obs, carry, carry is None)
            index, onehot, out = agent.decide(post, True)
            arm_now = bool(out["mask"][1] > 0.5)
            if was_arm and not arm_now:
                return obs, info, carry, post, out
            carry, was_arm = (post, onehot), arm_now
            obs, _, terminated, truncated, info = env.step(index)
            if terminated or truncated:
                return bool(info["success"])

    def forced_then_greedy(seed, forced):
        """Replay to the end of the arm stage (a fresh sample of that decision), force `forced`
        forward steps, then play greedily; the episode's success (a replay may end first: the
        posterior latents are sampled)."""
        end = to_arm_end(seed)
        if isinstance(end, bool):
            return end
        obs, _, carry, _, _ = end
        t = 0
        while True:
            post = agent.observe(obs, carry, False)
            if t < forced:
                index, onehot = FORWARD, eye[FORWARD][None]
            else:
                index, onehot, _ = agent.decide(post, True)
            carry = (post, onehot)
            obs, _, terminated, truncated, info = env.step(index)
            t += 1
            if terminated or truncated:
                return bool(info["success"])

    @torch.no_grad()
    def imagined_arm_after_forward(post, k):
        state = {key: v.expand(reps, *v.shape[1:]).clone() for key, v in post.items()}
        for _ in range(k):
            state = wm.rssm.img_step(state, eye[FORWARD].expand(reps, -1))
        roll = beh.imagine(wm, state, mask=ARM_MASK.expand(reps, 2))
        return float(beh.reachable(roll["reward"], roll["collision"]).float().mean())

    found = []
    torch.manual_seed(0)
    print(f"{src}: {tr.counters['env_steps']} env steps")
    if trace:
        t = np.load(trace)
        seeds = [int(x) for x, ok in zip(t["seed"], t["success"]) if not ok][:episodes]
    else:
        seeds = [10_000_000 + i for i in range(episodes)]
    for i, seed in enumerate(seeds):
        end = to_arm_end(seed)
        if isinstance(end, bool):
            print(f"episode {i}: {'success' if end else 'failed'} without a failed arm stage")
            continue
        _, info, _, post, out = end
        with torch.no_grad():
            feat = wm.rssm.feat(post).float()
            probs = beh.worker.logits(torch.cat([feat, out["subgoal"][None], BASE_MASK], -1),
                                      beh.allowed(BASE_MASK))[0, 0].exp()
        imag = [round(imagined_arm_after_forward(post, k), 2) for k in range(5)]
        print(f"episode {i} (seed {seed}): arm stage ended at {info['goal_distance_2d']:.2f} m; worker base "
              + ", ".join(f"{A.NAMES[j]} {float(probs[j]):.2f}" for j in BASE_ACTIONS)
              + f"; imagined arm reachability after k forward steps (k=0..4) {imag}")
        real = [forced_then_greedy(seed, k) for k in range(5)]  # same seed and greedy prefix
        print(f"    real success after k forced forward steps (k=0..4): {real}")
        found.append({"seed": seed, "distance": float(info["goal_distance_2d"]),
                      "base_probs": {A.NAMES[j]: float(probs[j]) for j in BASE_ACTIONS},
                      "imagined_after_forward": imag, "real_after_forward": real})
    print(f"{len(found)} of {len(seeds)} episodes had a failed arm stage")
    return found


if __name__ == "__main__":
    args = arguments(__doc__, 1, 3)
    main(args[0], integer(args[1], "episodes") if len(args) > 1 else 20, args[2] if len(args) > 2 else None)
