"""Rewards computed on imagined states, and predictive reachability.

Shapes: H imagination steps, N rollouts (starts), D deter size.
"""
from __future__ import annotations

import torch


def cosine_max(state: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """Director's goal similarity (g . s) / max(|g|, |s|)^2: (..., D), (..., D) -> (...). 1 only at s = g."""
    norm = torch.maximum(state.norm(dim=-1), goal.norm(dim=-1)).clamp_min(1e-6)  # (...)
    return (state * goal).sum(-1) / norm.square()


def predictive_reachability(reward: torch.Tensor, collision: torch.Tensor, reward_threshold: float = 0.7,
                            collision_threshold: float = 0.3, until_success: bool = False) -> torch.Tensor:
    """Paper: reachable iff, over the rollout {s_t, s_t+1 .. s_t+H}, at least one predicted task
    reward exceeds r_th and every predicted collision is below c_th.

    until_success (ours; the configured default, `beh.collision_until_success`, is true and
    Hierarchy.reachable passes it): only the collisions up to and including the first step whose predicted
    reward exceeds r_th count, since an evaluation episode ends at success and what the arm does
    after reaching the goal does not decide whether it can reach it (in ObstacleArm the imagined
    arm, moving on after the goal, hits the block below it: studies/sweep_oarm30k/).

    reward, collision: (H + 1, N) predictions along each rollout -> (N,) bool, one per start.
    """
    success = reward > reward_threshold  # (H+1, N)
    clear = collision < collision_threshold
    if until_success:
        # steps after the first success: cumsum of success counts them from the first hit onwards
        after = (success.int().cumsum(0) - success.int()) > 0
        clear = clear | after
    return success.any(0) & clear.all(0)


def reachability_reward(arm_selected: torch.Tensor, reachable: torch.Tensor, arm_reachable: float = 2.0,
                        arm_unreachable: float = -1.0, base: float = 0.0) -> torch.Tensor:
    """The paper's Table I: arm & reachable -> 2, arm & not reachable -> -1, base -> 0. (N,) bools -> (N,)."""
    arm = torch.where(reachable, torch.full_like(reachable, arm_reachable, dtype=torch.float32),
                      torch.full_like(reachable, arm_unreachable, dtype=torch.float32))
    return torch.where(arm_selected, arm, torch.full_like(arm, base))


def bootstrap_base(reward: torch.Tensor, arm_selected: torch.Tensor, q_next: torch.Tensor,
                   discount: float) -> torch.Tensor:
    """(ours, beh.selector_discount) The base selections' reward plus the discounted value of the
    state one step later, discount * max_m q(s', m): the arm ends the selector's decision (its
    stage runs to the goal or fails), a base step leads to the next decision. The paper's
    selector is the one-step value (discount 0): it takes the arm wherever the arm's expected
    reward beats the base's constant, not where one more base step would make the arm surer.
    reward, arm_selected (N,), q_next (N, M) -> (N,)."""
    return torch.where(arm_selected, reward, reward + discount * q_next.max(-1).values)


def selector_mu(mu_predefined: float, l_rew: float, scale: float = 10.0) -> float:
    """mu = mu_predefined - 10 * l_rew, clipped to [0, 1] (paper)."""
    return float(min(1.0, max(0.0, mu_predefined - scale * l_rew)))


def lambda_return(reward: torch.Tensor, value: torch.Tensor, discount: float, lam: float) -> torch.Tensor:
    """TD(lambda) returns. reward (T, N) received on reaching step t+1, value (T + 1, N) -> (T, N).

    R_t = r_t + gamma * ((1 - lam) * v_{t+1} + lam * R_{t+1}),  R_T = v_T.
    """
    out = []
    last = value[-1]
    for t in reversed(range(reward.shape[0])):
        last = reward[t] + discount * ((1 - lam) * value[t + 1] + lam * last)
        out.append(last)
    return torch.stack(out[::-1])
