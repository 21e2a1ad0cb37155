"""How sharp is a trained run's reward predictor at the success radius? Drive with the run's
greedy base policy until the ground-truth oracle says the goal is reachable, force the arm (as
studies/tools/forced_arm.py), and at every arm step compare the world model's reward prediction from
the posterior (filtered, not imagined) state with the real end-effector-goal distance.

Prints, per distance bin, the arm steps, the share predicted above the reachability threshold
r_th, and the mean prediction. The task reward is 1 only inside the success radius (0.1 m):
a prediction above r_th at 0.1-0.2 m is a false success that predictive reachability and the
arm worker both trust (the "arm failed at a reachable pose" failures of ObstacleBase).
Evaluation episodes end at success, so the successful step itself is not scored: the table
shows how often the model claims success where there is none.

  python studies/tools/reward_by_distance.py RUN_DIR [episodes]
"""
from _args import arguments, integer

import numpy as np
import torch

from mmdirector.sim.env import SUCCESS_RADIUS
from mmdirector.train.episodes import oracle_handover_episode
from mmdirector.train.loop import trainer_on_copy

BINS = (0.0, SUCCESS_RADIUS, 0.15, 0.2, 0.3, 10.0)


def main(src, episodes=20):
    tr = trainer_on_copy(src)  # nothing in src changes
    agent, env, wm = tr.agent, tr.eval_env, tr.agent.wm
    r_th = agent.beh.cfg.reward_threshold
    dist, pred, wins = [], [], 0

    def on_step(t, t_arm, carry, out, info):
        if t_arm is not None and t - t_arm < 20:  # the arm stage; later steps sit at a joint limit
            with torch.no_grad():
                reward, _ = wm.predict(out["feat"])
            dist.append(info["ee_goal_distance"])
            pred.append(float(reward.flatten()[0]))

    for i in range(episodes):
        wins += oracle_handover_episode(agent, env, 10_000_000 + i, on_step)["success"]
    dist, pred = np.array(dist), np.array(pred)
    print(f"{src}: {tr.counters['env_steps']} env steps, {tr.counters['updates']} updates; "
          f"forced arm succeeded in {wins}/{episodes}; {len(dist)} arm steps; r_th {r_th}")
    print("| ee-goal distance [m] | arm steps | predicted reward > r_th | mean prediction |")
    print("|---|---|---|---|")
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        sel = (dist >= lo) & (dist < hi)
        if sel.any():
            print(f"| {lo:.2f}-{hi:.2f} | {sel.sum()} | {(pred[sel] > r_th).mean():.2f} | {pred[sel].mean():.2f} |")
    false = (pred > r_th) & (dist >= SUCCESS_RADIUS)
    print(f"predicted success outside the radius: {false.sum()} of {(pred > r_th).sum()} steps predicted above r_th")


if __name__ == "__main__":
    args = arguments(__doc__, 1, 2)
    main(args[0], integer(args[1], "episodes") if len(args) > 1 else 20)
