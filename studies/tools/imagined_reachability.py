"""Predictive reachability itself against the selector and the oracle, along greedy evaluation
episodes of a trained run (the episodes of `mmdirector eval`, the run's selector deciding; nothing in the run folder changes).

At every step N imagined arm rollouts from the current posterior state give the mean
reachability reward (beh.select_rollouts' value: the arm wins where it exceeds the base's 0,
P > 1/3 with the paper's table). Prints, per bin of base-goal distance, the steps, the oracle's
reachable share, the selector's arm share, the imagined value's mean and its arm share; then
precision / recall against the oracle of the selector and of the imagined rule. Where the
imagined rule agrees with the oracle and the selector does not, the selector's amortisation
fails; where neither does, the world model (or the arm worker it imagines) does.
The greedy columns imagine the same number of arm rollouts with the manager and worker taking
their modes (no worker epsilon), as the arm acts in evaluation: where they are far more
optimistic than the sampled ones (training's rollouts, which q(s, m) learns from), the
selector's pessimism near the goal comes from the exploration in imagination.

  python studies/tools/imagined_reachability.py RUN_DIR [episodes=20] [rollouts=32] [out.npz]
"""
from _args import arguments, integer

import numpy as np

from mmdirector.train.episodes import evaluation_episodes, forked_rng, save_traces, selection_metrics
from mmdirector.train.loop import trainer_on_copy

BINS = (0.0, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 99.0)


def imagined_values(agent, rollouts):
    """run_episode's on_step hook: the imagined arm value of every step (sampled and greedy
    rollouts) into the trace, drawn apart from the episode's own stream."""
    def on_step(t, carry, out, info):
        with forked_rng(agent.device):  # the episode itself draws what `mmdirector eval` draws
            out["arm_value"] = agent.imagined_selection(carry[0], rollouts)[1]
            out["arm_value_greedy"] = agent.imagined_selection(carry[0], rollouts, greedy=True)[1]
    return on_step


def precision_recall(chosen, truth):
    tp = int((chosen & truth).sum())
    return tp / max(int(chosen.sum()), 1), tp / max(int(truth.sum()), 1)


def main(src, episodes=20, rollouts=32, out=None):
    tr = trainer_on_copy(src)
    # the episodes of `mmdirector eval` (its first `episodes`; see Trainer.evaluate)
    seeds = 10_000_000 + np.arange(episodes) + 1000 * tr.counters["episodes"]
    results = evaluation_episodes(tr.eval_env, tr.agent, seeds, on_step=imagined_values(tr.agent, rollouts))
    metrics = selection_metrics(results, tr.eval_env)  # also the oracle's reachability of every step
    t = {k: np.concatenate([r["trace"][k] for r in results]) for k in ("goal_distance_2d", "selected", "arm_value", "arm_value_greedy", "reachable")}
    dist, sel, value, oracle = t["goal_distance_2d"], t["selected"] == 1, t["arm_value"], t["reachable"].astype(bool)
    imagined = value > tr.beh_cfg.reward_base
    value_greedy = t["arm_value_greedy"]
    imagined_greedy = value_greedy > tr.beh_cfg.reward_base
    print(f"{src}: {tr.counters['env_steps']} env steps; {episodes} episodes, success "
          f"{metrics['success_rate']:.2f}; {rollouts} imagined arm rollouts per step")
    print("| base-goal distance (m) | steps | oracle reachable | selector: arm | imagined value (mean) | imagined: arm "
          "| greedy imagined value (mean) | greedy imagined: arm |")
    print("|---|---|---|---|---|---|---|---|")
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        m = (dist >= lo) & (dist < hi)
        if m.any():
            print(f"| {lo:.1f}-{hi:.1f} | {int(m.sum())} | {oracle[m].mean():.2f} | {sel[m].mean():.2f} | "
                  f"{value[m].mean():.2f} | {imagined[m].mean():.2f} | {value_greedy[m].mean():.2f} | "
                  f"{imagined_greedy[m].mean():.2f} |")
    for name, chosen in (("selector", sel), ("imagined", imagined), ("greedy imagined", imagined_greedy)):
        p, r = precision_recall(chosen, oracle)
        print(f"{name}: arm at {int(chosen.sum())} of {len(chosen)} steps; oracle precision {p:.2f}, recall {r:.2f}")
    agree = (sel == imagined).mean()
    print(f"selector and imagined rule agree at {agree:.2f} of the steps")
    if out:
        save_traces(out, results)
    return {"distance": dist, "selected": sel, "value": value, "value_greedy": value_greedy, "oracle": oracle}


if __name__ == "__main__":
    args = arguments(__doc__, 1, 4)
    main(args[0], *(integer(a, n) for a, n in zip(args[1:3], ("episodes", "rollouts"))), *args[3:4])
