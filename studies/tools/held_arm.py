"""Why a trained run holds the arm still (failure_counts.py --held: arm_stalled): replays evaluation
episodes greedily from their start seeds in a traces file and, at each arm decision, measures what the
worker is given and what it would get.

  python studies/tools/held_arm.py RUN_DIR TRACES.npz [episode ...]
      e.g. runs/sweep_obase30k_noise30/obstacle_base_mmdirector_s0 \
           runs/sweep_obase30k_noise30/obstacle_base_mmdirector_s0/eval_traces/eval_00030000.npz

Without episode numbers: the traces' stalled episodes and as many successful ones with an arm stage
(for contrast). Per episode, the replay's outcome and, averaged over its arm decisions: the worker's
probability of arm_hold; Director's goal similarity (cosine_max on deter, the worker's reward) of the
current state to the manager's subgoal and to stg2; and, from the world model's one-step prediction
of every arm action, the similarity to the subgoal after arm_hold and after the best arm action (does
the worker's own reward prefer holding from here?) and the worker's critics (task, collision, goal,
each times its scale, and divided by its return scale as the actor's advantage weighs it) at those
two predicted states, as hold minus best. The replay seeds the episode's draws by its start seed,
as `mmdirector eval` has since 2026-12-21 (mmdirector.train.episodes.evaluation_episodes): for an
evaluation made since then the replay is the evaluated episode itself; older evaluations drew the
posterior's latents from the training's random stream, and their replays may take other turns.
Nothing in RUN_DIR changes.
"""
from _args import arguments, integer

import os

import numpy as np
import torch

from failure_counts import arm_stalled
from mmdirector.behavior.rewards import cosine_max
from mmdirector.experiments.runs import episodes
from mmdirector.sim import actions
from mmdirector.train.episodes import evaluation_episodes, forked_rng
from mmdirector.train.loop import trainer_on_copy

ARM_ACTIONS = np.flatnonzero(actions.GROUP == actions.ARM)


def chosen(path: str, n_contrast: int | None = None) -> tuple[list, list]:
    """(stalled episode indices, as many successful ones with an arm selection) of a traces file."""
    with np.load(path) as f:
        eps = episodes(dict(f))
    stalled = [i for i, e in enumerate(eps) if arm_stalled(e)]
    ok = [i for i, e in enumerate(eps) if e["success"] and np.any(e["selected"] == actions.ARM)]
    return stalled, ok[: len(stalled) if n_contrast is None else n_contrast]


class Probe:
    """run_episode's on_step hook: records, at each arm decision, the quantities of the module docstring."""

    def __init__(self, agent):
        self.agent, self.rows = agent, []

    def __call__(self, t, carry, out, info):
        if int(out["mask"].argmax()) == actions.ARM:
            mask = torch.as_tensor(out["mask"], device=out["feat"].device)[None]
            with torch.no_grad(), forked_rng(self.agent.device):  # the predictions' draws leave the episode's stream
                self.rows.append(self.measure(carry[0], out["feat"], out["subgoal"][None], mask))

    def measure(self, post, feat, subgoal, mask) -> dict:
        wm, beh = self.agent.wm, self.agent.beh
        deter = post["deter"].float()
        logits = beh.worker.logits(torch.cat([feat, subgoal, mask], -1), beh.allowed(mask))[0, 0]
        probs = logits.float().softmax(-1)
        n = len(ARM_ACTIONS)
        start = {k: v.expand(n, *v.shape[1:]) for k, v in post.items()}
        with wm.autocast():
            nxt = wm.rssm.img_step(start, torch.eye(actions.NUM_ACTIONS, device=deter.device)[ARM_ACTIONS])
        sim = cosine_max(nxt["deter"].float(), subgoal.expand(n, -1)).cpu().numpy()
        hold = int(np.flatnonzero(ARM_ACTIONS == actions.ARM_HOLD)[0])
        best = int(sim.argmax())
        # the worker's critics (weighted by their scales) at the predicted next states: which term
        # values holding above the best moving action
        inputs = torch.cat([wm.rssm.feat(nxt).float(), subgoal.expand(n, -1), mask.expand(n, -1)], -1)
        worker, values = beh.worker, {}
        for k, scale in worker.scales.items():
            v = worker.value(k, inputs)  # (n,)
            values[k] = float(scale * (v[hold] - v[best]))
        normed = {k: v / float(worker.norms[k].scale()) for k, v in values.items()}
        return {"values": values, "normed": normed, "p_hold": float(probs[actions.ARM_HOLD]),
                "greedy": actions.NAMES[int(probs.argmax())], "best": actions.NAMES[ARM_ACTIONS[best]],
                "now_subgoal": float(cosine_max(deter, subgoal)[0]),
                "now_stg2": float(cosine_max(deter, beh.stg2[None])[0]),
                "next_hold": float(sim[hold]), "next_best": float(sim[best])}


def replay(tr, probe: Probe, seed: int) -> tuple[dict, list]:
    """The evaluation episode from `seed` -> (episode, its arm decisions' rows)."""
    probe.rows = []
    (ep,) = evaluation_episodes(tr.eval_env, tr.agent, [seed], on_step=probe)
    return ep, probe.rows


def summary(i: int, ep: dict, rows: list) -> str:
    outcome = "success" if ep["success"] else "failure"
    if not rows:
        return f"  episode {i:3d}: replay {outcome}, no arm decision"
    mean = {k: np.mean([r[k] for r in rows]) for k in ("p_hold", "now_subgoal", "now_stg2", "next_hold", "next_best")}
    held = sum(r["greedy"] == "arm_hold" for r in rows)
    first = rows[0]
    critics = lambda key: ", ".join(f"{k} {np.mean([r[key][k] for r in rows]):+.3f}" for k in first[key])
    return (f"  episode {i:3d}: replay {outcome}, {len(rows)} arm decisions, {held} arm_hold; mean p(arm_hold) "
            f"{mean['p_hold']:.2f}, similarity now: to the subgoal {mean['now_subgoal']:.3f}, to stg2 "
            f"{mean['now_stg2']:.3f}; one step on: after arm_hold {mean['next_hold']:.3f}, after the best arm "
            f"action {mean['next_best']:.3f}; first decision: greedy {first['greedy']} (p hold "
            f"{first['p_hold']:.2f}), best by the reward {first['best']}; critics after arm_hold minus after "
            f"the best, scaled: {critics('values')}; over the return scales: {critics('normed')}")


def main(run: str, traces: str, picked: list | None = None, threads: int = 1) -> dict:
    """Prints the summaries; returns {episode index: (replayed episode, rows)}."""
    if not os.path.exists(traces):
        raise SystemExit(f"{traces}: no such traces file")
    tr = trainer_on_copy(run)
    torch.set_num_threads(threads)  # a diagnostic beside training: one core
    if tr.agent.beh.cfg.separate_networks:
        raise SystemExit(f"{run}: separate base and arm networks (the modified model) are not probed here")
    probe = Probe(tr.agent)
    with np.load(traces) as f:
        seeds = np.asarray(f["seed"])
    bad = [i for i in picked or () if not 0 <= i < len(seeds)]
    if bad:
        raise SystemExit(f"episode {bad[0]}: {traces} has episodes 0-{len(seeds) - 1}")
    if picked:
        groups = {"chosen": picked}
    else:
        stalled, ok = chosen(traces)
        groups = {"stalled in the traces": stalled, "successful in the traces": ok}
    print(f"{run}: {tr.counters['env_steps']} env steps; {traces}")
    w = tr.agent.beh.worker
    print("worker return scales: " + ", ".join(f"{k} {float(w.norms[k].scale()):.2f}" for k in w.scales))
    out = {}
    for name, idx in groups.items():
        print(f"## {name}: {len(idx)} episodes")
        for i in idx:
            out[i] = replay(tr, probe, seeds[i])
            print(summary(i, *out[i]))
    return out


if __name__ == "__main__":
    args = arguments(__doc__, 2)
    main(args[0], args[1], [integer(a, "episode") for a in args[2:]] or None)
