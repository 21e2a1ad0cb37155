"""Diagnose the manager's subgoal refresh in the environment: greedy evaluation episodes of a
trained run with the subgoal refreshed every step (the paper's protocol) or held for HOLD steps,
on the final evaluation's episodes (seeded as `mmdirector eval` seeds them: hold 1 replays them).

  python studies/tools/hold_subgoal.py RUN_DIR [episodes] [hold ...]     e.g. runs/empty_mmd_rs10 20 1 6

Prints per setting the success rate and, over the decisions where the arm was selected, how often
the arm action repeats the one two steps earlier but not the previous one (a two-step cycle).
Nothing in RUN_DIR changes (the run is loaded from a temporary copy without its episodes).
"""
from _args import arguments, integer

import numpy as np

from mmdirector.train.episodes import evaluation_episodes
from mmdirector.train.loop import trainer_on_copy


def held(beh, hold):
    """Wrap beh.choose_subgoal so that a subgoal chosen in the environment is kept for `hold` calls."""
    choose, state = beh.choose_subgoal, {"n": 0, "last": None}

    def choose_held(feat, mask, greedy):
        if state["last"] is None or state["n"] % hold == 0 or state["mask"] != int(mask[0].argmax()):
            state["last"], state["mask"] = choose(feat, mask, greedy), int(mask[0].argmax())
        state["n"] += 1
        return state["last"]

    def reset():
        state.update(n=0, last=None)
    return choose_held, reset


def main(src, episodes=20, holds=(1, 6)):
    tr = trainer_on_copy(src)
    beh, original = tr.agent.beh, tr.agent.beh.choose_subgoal
    print(f"{src}: {tr.counters['env_steps']} env steps")
    for hold in holds:
        wins, cycles, arm_steps = 0, 0, 0
        for i in range(episodes):
            beh.choose_subgoal, reset = held(beh, hold)
            reset()
            (ep,) = evaluation_episodes(tr.eval_env, tr.agent, [10_000_000 + i])
            wins += ep["success"]
            sel, act = np.asarray(ep["trace"]["selected"]), np.asarray(ep["trace"]["action"])
            arm = np.flatnonzero(sel == 1)
            arm = arm[arm >= 2]
            arm_steps += len(arm)
            cycles += int(np.sum((act[arm] == act[arm - 2]) & (act[arm] != act[arm - 1]) & (sel[arm - 1] == 1)))
        beh.choose_subgoal = original
        print(f"subgoal held for {hold} step(s): success {wins}/{episodes}, arm decisions {arm_steps}, "
              f"two-step cycles {cycles}")


if __name__ == "__main__":
    args = arguments(__doc__, 1)
    main(args[0], integer(args[1], "episodes") if len(args) > 1 else 20,
         tuple(integer(h, "hold") for h in args[2:]) or (1, 6))
