"""Would a later hand-over mend MMDirector's failed arm stages? Re-evaluates a trained run on the
start poses of a traces file with its first D arm selections per episode replaced by base steps
(the base worker acts with the base mask where the selector chose the arm), so every arm stage
begins D base decisions after the selector first picked the arm: at the rim of the reachable disc
one base step (0.08 m) nearer. An evaluation-only test of the rim hypothesis, not an option of the
agent. Prints the success rate, the outcomes paired with the trace's, and success by the base-goal
distance at the first arm selection.

  python studies/tools/arm_delay.py RUN_DIR RUN_DIR/eval_traces/eval_00030000.npz D [episodes]
"""
from _args import arguments, bad_input_exits, integer

import numpy as np
import torch

from mmdirector.sim import actions as action_table
from mmdirector.train.episodes import BASE_MASK, evaluation_episodes
from mmdirector.train.loop import trainer_on_copy

BINS = ((0.0, 0.5), (0.5, 0.6), (0.6, 0.7), (0.7, 0.8), (0.8, np.inf))  # metres, as `mmdirector analyze first-arm`


def delay_arm(agent, delay: int):
    """Makes agent's decisions give the first `delay` arm selections of each episode to the base:
    the same posterior state decided again with the base mask. Forced masks stand; the count
    starts again at each episode's first observation."""
    observe, decide, given = agent.observe, agent.decide, [0]

    def observe_counting(obs, carry, is_first):
        if is_first:
            given[0] = 0
        return observe(obs, carry, is_first)

    def decide_delayed(post, greedy, mask=None):
        out = decide(post, greedy, mask)
        if mask is None and int(np.argmax(out[2]["mask"])) == action_table.ARM and given[0] < delay:
            given[0] += 1
            out = decide(post, greedy, BASE_MASK)
        return out
    agent.observe, agent.decide = observe_counting, decide_delayed


def main(run: str, traces: str, delay: int, episodes: int | None):
    with np.load(traces) as f:
        seeds = [int(s) for s in np.asarray(f["seed"])][:episodes]
        before = np.asarray(f["success"], bool)[:episodes]
    trainer = trainer_on_copy(run)  # nothing in run changes
    agent = trainer.agent
    delay_arm(agent, delay)
    results = evaluation_episodes(trainer.eval_env, agent, seeds)
    won = np.array([r["success"] for r in results], bool)
    first = np.array([float(r["trace"]["goal_distance_2d"][np.flatnonzero(r["trace"]["selected"] == action_table.ARM)[0]])
                      if (r["trace"]["selected"] == action_table.ARM).any() else np.nan for r in results])
    print(f"{run}, first {delay} arm selection(s) given to the base, {len(seeds)} start poses of {traces}")
    print(f"success {won.mean():.3f} (trace: {before.mean():.3f}); successful only here {int((won & ~before).sum())}, "
          f"only in the trace {int((before & ~won).sum())}; collisions {sum(r['collision'] for r in results)}")
    for lo, hi in BINS:
        m = (first >= lo) & (first < hi)
        print(f"  first arm selection at {lo:.1f}-{hi:.1f} m: {int(m.sum())} episodes, {int(won[m].sum())} successful")
    print(f"  no arm selection: {int(np.isnan(first).sum())}")


if __name__ == "__main__":
    args = arguments(__doc__, 3, 4)
    torch.set_num_threads(1)
    with bad_input_exits():
        main(args[0], args[1], integer(args[2], "D"), integer(args[3], "episodes") if len(args) > 3 else None)
