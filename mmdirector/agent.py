"""The agent: the world model plus the three-level policy, acting in the environment and training
from replay batches.

Acting (one environment, B = 1): the posterior state is filtered step by step
(representation model over the new observation and the previous action), then the hierarchy
decides on its features. Training: one world-model update on a replay batch, then the goal
autoencoder and the policies on one imagined rollout from every posterior state of that batch.
"""
from __future__ import annotations

import numpy as np
import torch

from mmdirector.behavior.hierarchy import Hierarchy
from mmdirector.data.replay import to_torch
from mmdirector.sim import actions as action_table
from mmdirector.worldmodel.model import WorldModel
from mmdirector.worldmodel.networks import set_amp


class Agent:
    def __init__(self, wm_cfg, beh_cfg, num_rays: int, device="cpu"):
        self.device = torch.device(device)
        self.wm = WorldModel(wm_cfg, num_rays, device)
        self.beh = Hierarchy(self.wm.rssm.feat_dim, wm_cfg.deter, beh_cfg, device)
        set_amp(self.beh, self.wm.amp)  # wm.amp: bf16 matmuls in the behaviour networks too
        self.beh_cfg = beh_cfg
        self.l_rew_decay = 0.9  # l_rew follows the current reward loss on demo rows (paper: "during world model optimization")

    # ------------------------------------------------------------------------ acting
    def initial_carry(self):
        """Recurrent carry of one environment: (posterior state with B = 1, previous action one-hot)."""
        return None

    @torch.no_grad()
    def observe(self, obs: dict, carry, is_first: bool) -> dict:
        """The world model's step over one observation in one environment: the posterior state
        (B = 1) from the carry (None at an episode's start) and obs (the env's dict, numpy). A
        caller that asks for more than one decision on one observation (run_episode's
        beh.arm_explore, studies/tools/arm_delay.py) observes once and decides from this state again."""
        wm = self.wm
        wm.eval()
        state, prev = carry if carry is not None else (wm.rssm.initial(1), torch.zeros(1, action_table.NUM_ACTIONS))
        batch = {k: torch.as_tensor(np.asarray(v))[None, None] for k, v in obs.items()}  # (1, 1, ...)
        batch["action"] = prev[:, None]
        batch["is_first"] = torch.tensor([[is_first]])
        with wm.autocast():
            inputs = wm.preprocess(batch)
            embed = wm.encode(inputs["pixels"], inputs["vector"])[:, 0]  # (1, E)
            post, _ = wm.rssm.obs_step(state, inputs["action"][:, 0], embed, inputs["is_first"][:, 0])
        return post

    @torch.no_grad()
    def decide(self, post: dict, greedy: bool, mask: torch.Tensor | None = None):
        """The hierarchy's decision on a posterior state (observe's). Returns the action index, its
        one-hot (1, A) (the next carry's previous action) and a dict with the chosen embodiment
        mask (M,), subgoal (D,) and the posterior features (1, F). mask (1, M) fixes the embodiment."""
        feat = self.wm.rssm.feat(post).float()  # (1, F)
        info = {}
        if mask is None and self.beh_cfg.select_rollouts:
            mask, info["arm_value"] = self.imagined_selection(post, self.beh_cfg.select_rollouts, self.beh_cfg.select_greedy)
        action, mask, subgoal = self.beh.act(feat, greedy, None if mask is None else mask.to(feat.device))
        index = int(action[0].argmax())
        return index, action.cpu(), {"mask": mask[0].cpu().numpy(), "subgoal": subgoal[0], "feat": feat, **info}

    def act(self, obs: dict, carry, is_first: bool, greedy: bool, mask: torch.Tensor | None = None):
        """One step in one environment: observe, then decide. Returns the action index, the new
        carry (posterior state, action one-hot) and decide's dict."""
        post = self.observe(obs, carry, is_first)
        index, action, out = self.decide(post, greedy, mask)
        return index, (post, action), out

    @torch.no_grad()
    def imagined_selection(self, post: dict, rollouts: int, greedy: bool = False):
        """`beh.select_rollouts` = N > 0 (ours): choose the embodiment by predictive reachability
        itself instead of the selector's policy. N = rollouts imagined arm rollouts from the posterior state
        (B = 1), as in training (manager and worker sampled, worker epsilon); the arm where the
        mean reachability reward over them, P r_reachable + (1 - P) r_unreachable, exceeds r_base
        (P > 1/3 with the paper's table): the Monte-Carlo estimate of what q(s, m) learns.
        greedy (beh.select_greedy): the arm rollouts' manager and worker take their modes, as in evaluation.
        Returns the mask (1, M) and that mean."""
        c = self.beh_cfg
        p = self.imagined_reachability(post, rollouts, greedy)
        value = p * c.reward_arm_reachable + (1 - p) * c.reward_arm_unreachable
        arm = torch.zeros(1, 2, device=post["deter"].device)
        arm[:, action_table.ARM] = 1.0
        mask = arm if value > c.reward_base else 1.0 - arm
        return mask, value

    @torch.no_grad()
    def imagined_reachability(self, post: dict, rollouts: int, greedy: bool = False) -> float:
        """The share of `rollouts` imagined arm rollouts from the posterior state post (B = 1) that
        predictive reachability calls reachable (Hierarchy.reachable); greedy: see imagined_selection."""
        start = {k: v.expand(rollouts, *v.shape[1:]) for k, v in post.items()}
        arm = torch.zeros(rollouts, 2, device=post["deter"].device)
        arm[:, action_table.ARM] = 1.0
        roll = self.beh.imagine(self.wm, start, mask=arm, greedy=greedy)
        return float(self.beh.reachable(roll["reward"], roll["collision"]).float().mean())

    # ----------------------------------------------------------------------- training
    def train_step(self, batch: dict) -> dict:
        """One world-model update and one behaviour update. batch: replay sample (numpy, (B, T, ...))."""
        batch = to_torch(batch, self.device)
        wm_metrics, post = self.wm.train_step(batch)
        if "l_rew" in wm_metrics:  # running mean of the reward loss on demo sequences (paper's l_rew)
            d = self.l_rew_decay
            self.beh.l_rew = wm_metrics["l_rew"] if self.beh.l_rew == 0.0 else d * self.beh.l_rew + (1 - d) * wm_metrics["l_rew"]
        start = {k: v.flatten(0, 1) for k, v in post.items()}  # (B*T, ...)
        if self.beh_cfg.starts and self.beh_cfg.starts < start["deter"].shape[0]:
            idx = torch.randperm(start["deter"].shape[0], device=start["deter"].device)[: self.beh_cfg.starts]
            start = {k: v[idx] for k, v in start.items()}
        self.beh.train()
        beh_metrics = self.beh.train_step(self.wm, start)
        if self.beh_cfg.worker_imitation > 0 or self.beh_cfg.manager_imitation > 0:
            beh_metrics.update(self.beh.imitation_step(post, self.wm.rssm.feat(post).float(), batch))
        out = {f"wm/{k}": v for k, v in wm_metrics.items()}
        out.update(beh_metrics)
        out["selector/l_rew"] = self.beh.l_rew
        return out

    def update_stage_goals(self, demo_episodes: list):
        """Recompute stg1, stg2 (means of the posterior deter at the demos' stage ends)."""
        stg1, stg2 = self.wm.stage_goals(demo_episodes)
        self.beh.stg1.copy_(stg1)
        self.beh.stg2.copy_(stg2)

    @torch.no_grad()
    def decode_subgoal(self, subgoal: torch.Tensor) -> np.ndarray:
        """A deter subgoal (D,) -> RGB image (R, R, 3) uint8 via the image decoder, with the prior's
        mode as stochastic part."""
        rssm = self.wm.rssm
        deter = subgoal.reshape(1, -1).float()
        logits = rssm.logits(rssm.img_out(deter))
        stoch = torch.nn.functional.one_hot(logits.argmax(-1), rssm.classes).float()
        feat = rssm.feat({"deter": deter, "stoch": stoch})
        image = self.wm.decode(feat)["image"][0].clamp(0, 1)
        return (image.cpu().numpy() * 255).astype(np.uint8)

    # --------------------------------------------------------------------- checkpoints
    def checkpoint_state(self) -> dict:
        # l_rew, the running mean train_step keeps, exactly: the behaviour's own copy is a float32
        # tensor, and a resume from its rounded value drifted from an uninterrupted run
        return {"wm": self.wm.checkpoint_state(), "beh": self.beh.checkpoint_state(), "l_rew": float(self.beh.l_rew)}

    def load_checkpoint_state(self, tree: dict):
        self.wm.load_checkpoint_state(tree["wm"])
        self.beh.load_checkpoint_state(tree["beh"])
        if "l_rew" in tree:  # checkpoints before it was kept exactly: the float32 copy
            self.beh.l_rew = float(tree["l_rew"])
