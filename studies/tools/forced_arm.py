"""Diagnose embodiment selection on a trained run: drive with the run's greedy base policy until
the ground-truth oracle says the goal is reachable from the base pose, then force the arm.

Prints per episode the real outcome and, along the way, the selector's q(s, base), q(s, arm),
pi(arm) and the predicted reachability of imagined arm rollouts from the current posterior
state (32 rollouts), with the medians of their largest predicted reward and collision. It
separates the three parts that must all work for the agent to succeed: the critic (q), the
actor (pi) and the arm worker (success when forced).

  python studies/tools/forced_arm.py runs/empty_mmd_v3 [episodes]
"""
from _args import arguments, integer
import json

import numpy as np
import torch

from mmdirector.train.episodes import ARM_MASK, oracle_handover_episode
from mmdirector.train.loop import trainer_on_copy


def main(src, episodes=10, reps=32):
    tr = trainer_on_copy(src)  # nothing in src changes
    agent, env, beh, wm = tr.agent, tr.eval_env, tr.agent.beh, tr.agent.wm
    torch.manual_seed(0)

    def imagined_arm(post):
        """Over `reps` imagined arm rollouts: the share predicted reachable, and the medians of each
        rollout's largest predicted reward and collision (which of the two thresholds decides)."""
        start = {k: v.expand(reps, *v.shape[1:]).clone() for k, v in post.items()}
        roll = beh.imagine(wm, start, mask=ARM_MASK.expand(reps, 2))
        reach = beh.reachable(roll["reward"], roll["collision"]).float().mean()
        return {"imagined_arm_reachable": round(float(reach), 2),
                "imagined_reward_max": round(float(roll["reward"].max(0).values.median()), 2),
                "imagined_collision_max": round(float(roll["collision"].max(0).values.median()), 2)}

    results = []
    print(f"{src}: {tr.counters['env_steps']} env steps, {tr.counters['updates']} updates")
    for i in range(episodes):
        rows = []

        def on_step(t, t_arm, carry, out, info):
            forced = t_arm is not None
            if t % 5 == 0 or (forced and t - t_arm < 2):
                with torch.no_grad():
                    sel_in = beh.selector_inputs(out["feat"])
                    q = beh.selector.value("reach", sel_in)[0].tolist()
                    p_arm = float(beh.selector.logits(sel_in)[0, 0, 1].exp())
                rows.append({"t": t, "dist": round(info["goal_distance_2d"], 2), "oracle": forced,
                             "q_base": round(q[0], 2), "q_arm": round(q[1], 2), "pi_arm": round(p_arm, 3),
                             **imagined_arm(carry[0])})

        results.append({"episode": i, **oracle_handover_episode(agent, env, 10_000_000 + i, on_step), "rows": rows})
        print(json.dumps({k: v for k, v in results[-1].items() if k != "rows"}))
        for r in rows:
            print("   ", json.dumps(r))
    reached = [r for r in results if r["oracle_reachable_at"] is not None]
    at_reach = [row for r in reached for row in r["rows"] if row["oracle"]][:]
    print(f"base reached an oracle-reachable pose in {len(reached)}/{episodes} episodes; forced arm succeeded "
          f"in {sum(r['success'] for r in results)}/{episodes}")
    if at_reach:
        print(f"at oracle-reachable poses: mean q_arm {np.mean([r['q_arm'] for r in at_reach]):.2f}, "
              f"mean pi_arm {np.mean([r['pi_arm'] for r in at_reach]):.3f}, "
              f"mean imagined arm reachability {np.mean([r['imagined_arm_reachable'] for r in at_reach]):.2f}, "
              f"median largest imagined reward {np.median([r['imagined_reward_max'] for r in at_reach]):.2f} "
              f"(threshold {beh.cfg.reward_threshold}), collision {np.median([r['imagined_collision_max'] for r in at_reach]):.2f} "
              f"(threshold {beh.cfg.collision_threshold})")
    return results


if __name__ == "__main__":
    args = arguments(__doc__, 1, 2)
    main(args[0], integer(args[1], "episodes") if len(args) > 1 else 10)
