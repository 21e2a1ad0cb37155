"""When do imagined arm rollouts cross the reward and collision thresholds, relative to each other?

Drives the run's greedy base policy until the ground-truth oracle says the goal is reachable from
the base pose, then forces the arm (as studies/tools/forced_arm.py) and, at the first `steps` arm steps,
imagines `reps` arm rollouts from the posterior state. Per such state it prints the share of
rollouts whose predicted reward exceeds r_th somewhere; among all rollouts, the share with a
predicted collision >= c_th at or before the first success step, only after it, or never; the
median first-success and first-collision steps; the share reachable under the paper's rule and
under `collision_until_success`.

  python studies/tools/collision_order.py runs/sweep_oarm30k/obstacle_arm_mmdirector_s0 [episodes]
"""
from _args import arguments, integer
import json

import torch

from mmdirector.behavior.rewards import predictive_reachability
from mmdirector.train.episodes import ARM_MASK, oracle_handover_episode
from mmdirector.train.loop import trainer_on_copy


def first_step(x: torch.Tensor) -> torch.Tensor:
    """(H+1, N) bool -> (N,) index of the first True, -1 where there is none."""
    return torch.where(x.any(0), x.float().argmax(0), torch.full((x.shape[1],), -1, dtype=torch.long))


def order_stats(reward: torch.Tensor, collision: torch.Tensor, r_th: float, c_th: float) -> dict:
    """Shares over the N rollouts of (H+1, N) predictions (see the module docstring)."""
    fr, fc = first_step(reward > r_th), first_step(collision >= c_th)
    hit, col = fr >= 0, fc >= 0
    share = lambda b: round(float(b.float().mean()), 3)
    return {"reward_hit": share(hit),
            "collision_by_success": share(hit & col & (fc <= fr)),
            "collision_only_after_success": share(hit & col & (fc > fr)),
            "no_collision": share(hit & ~col),
            "first_success_median": float(fr[hit].float().median()) if hit.any() else None,
            "first_collision_median": float(fc[col].float().median()) if col.any() else None,
            "reachable_paper": share(predictive_reachability(reward, collision, r_th, c_th)),
            "reachable_until_success": share(predictive_reachability(reward, collision, r_th, c_th, True))}


def main(src, episodes=5, reps=64, steps=3):
    tr = trainer_on_copy(src)  # nothing in src changes
    agent, env, beh, wm = tr.agent, tr.eval_env, tr.agent.beh, tr.agent.wm
    torch.manual_seed(0)
    print(f"{src}: {tr.counters['env_steps']} env steps, {tr.counters['updates']} updates")
    rows = []
    for i in range(episodes):
        def on_step(t, t_arm, carry, out, info):
            if t_arm is not None and t - t_arm < steps:
                start = {k: v.expand(reps, *v.shape[1:]).clone() for k, v in carry[0].items()}
                with torch.no_grad():
                    roll = beh.imagine(wm, start, mask=ARM_MASK.expand(reps, 2))
                rows.append({"episode": i, "t": t, **order_stats(roll["reward"], roll["collision"],
                                                                 beh.cfg.reward_threshold, beh.cfg.collision_threshold)})
                print("   ", json.dumps(rows[-1]))

        print(json.dumps({"episode": i, **oracle_handover_episode(agent, env, 10_000_000 + i, on_step)}))
    return rows


if __name__ == "__main__":
    args = arguments(__doc__, 1, 2)
    main(args[0], integer(args[1], "episodes") if len(args) > 1 else 5)
