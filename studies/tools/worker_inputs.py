"""How well the trained worker reproduces the demonstrations' actions, depending on the subgoal it
is given: the demo's own state K steps ahead (raw deter: the input of the worker's imitation loss
before commit "fix: the worker imitates from decoded goal codes"), that state passed through the
goal autoencoder (the decoded most likely code: the only kind of subgoal the worker gets when
acting), the manager's greedy subgoal (what it gets in the environment), or stg2.

  python studies/tools/worker_inputs.py RUN_DIR [demos]      e.g. runs/empty_mmdirector_cpu_assisted_s0 40

Prints, per subgoal kind, the share of demo steps where the worker's greedy action equals the
demo's (all steps and arm-stage steps), and the goal autoencoder's reconstruction error of the
K-step targets relative to their spread. Nothing in RUN_DIR changes (a temporary copy is loaded).
"""
from _args import arguments, integer

import numpy as np
import torch

from mmdirector.train.loop import trainer_on_copy

KINDS = ("raw", "decoded", "manager", "stg2")


@torch.no_grad()
def agreement(agent, demos: list) -> dict:
    """{kind: (share over all demo steps, share over arm-stage steps)} plus "arm_rows", "rows" and
    "reconstruction" (mean squared error of the decoded targets over the targets' variance)."""
    wm, beh = agent.wm, agent.beh
    K = beh.cfg.subgoal_every
    hits = {k: [] for k in KINDS}
    arm, targets = [], []
    for post, ep in zip(wm.observe_episodes(demos), demos):
        feat, deter = wm.rssm.feat(post).float(), post["deter"].float()
        L = feat.shape[0]
        t = np.arange(L - 1)
        target = deter[np.minimum(t + K, L - 1)]  # the state K steps ahead (index t + 1 holds a_t)
        action = np.asarray(ep["action"]).argmax(-1)[t + 1]
        mask = torch.as_tensor(np.asarray(ep["mask"])[t + 1], dtype=torch.float32)
        f = feat[t]
        decoded = beh.goal_ae.autoencode(target)[1]
        targets.append(target)
        goals = {"raw": target, "decoded": decoded, "manager": beh.choose_subgoal(f, mask, greedy=True)[1],
                 "stg2": beh.stg2.expand_as(target)}
        for k, g in goals.items():
            hits[k].append(beh.choose_action(f, g, mask, 0.0, True).argmax(-1).cpu().numpy() == action)
        arm.append(mask[:, 1].numpy() > 0.5)
    arm = np.concatenate(arm)
    out = {k: (float(np.concatenate(v).mean()), float(np.concatenate(v)[arm].mean()) if arm.any() else float("nan"))
           for k, v in hits.items()}
    return out | {"arm_rows": int(arm.sum()), "rows": int(arm.size),
                  "reconstruction": beh.goal_ae.relative_error(torch.cat(targets))}


def main(src, count=40):
    torch.set_num_threads(1)
    tr = trainer_on_copy(src)
    res = agreement(tr.agent, tr.demos[:count])
    print(f"{src}: {tr.counters['env_steps']} env steps, {min(count, len(tr.demos))} demos, {res['rows']} steps "
          f"({res['arm_rows']} in the arm stage); goal autoencoder relative reconstruction error {res['reconstruction']:.2f}")
    for k in KINDS:
        print(f"worker greedy action == demo action, subgoal {k:8s}: all steps {res[k][0]:.2f}, arm stage {res[k][1]:.2f}")
    return res


if __name__ == "__main__":
    args = arguments(__doc__, 1, 2)
    main(args[0], integer(args[1], "demos") if len(args) > 1 else 40)
