"""Behaviour options. Paper values are the defaults where the paper gives one; values marked
(Director) follow Director's public code; values marked (ours) are choices of this implementation."""
from __future__ import annotations

from dataclasses import dataclass

from mmdirector.config import ConfigError, option

EVAL_LEVELS = ("selector", "manager", "worker")
# the options by which an evaluation policy can differ from the default one (BehaviorConfig.evaluation_options)
EVALUATION_OPTIONS = ("eval_sample", "arm_latch", "select_rollouts", "select_greedy")


@dataclass(frozen=True)
class BehaviorConfig:
    # structure (baselines and ablations switch these)
    selector: bool = option(True, "three levels with the selector; false = no embodiment selection (Director, DreamerV2)")
    manager: bool = option(True, "manager + worker; false = flat worker conditioned on the final goal stg2")
    manager_reward: str = option("progress", "progress (paper) or explore (Director's exploration reward)")
    demos_as_goals: bool = option(True, "stage goals stg1/stg2 from the demos as policy inputs and progress reward; false (de, no): no stage goal enters any policy input, the manager's goal or its imitation, and none is computed")
    # the paper's modified MMDirector (and its ObstacleBase protocol)
    stage_goal_by_selection: bool = option(False, "modified: the manager's stage goal is stg1 while the base is selected, stg2 for the arm")
    separate_networks: bool = option(False, "modified: fully separate base and arm networks at manager and worker level")
    worker_imitation: float = option(0.0, "modified: weight of the imitation loss on the demos' arm actions (worker)")
    worker_imitation_on: str = option("arm", "which demo actions the worker imitates: arm (paper's modified model) or all (ours: base actions too, for short CPU budgets)")
    manager_imitation: float = option(0.0, "ObstacleBase protocol: weight of the manager's imitation loss on demo subgoal codes")
    # imagination (paper: H = 18, K = 6)
    horizon: int = option(18, "imagination horizon H (paper)")
    subgoal_every: int = option(6, "K: a new subgoal every K imagined steps (paper)")
    starts: int = option(0, "imagination starts per update; 0 = every posterior state of the batch (Director)")
    # predictive reachability and its reward (paper, Table I)
    reward_threshold: float = option(0.7, "r_th: reachable if some predicted task reward exceeds it (paper)")
    collision_threshold: float = option(0.3, "c_th: and every predicted collision is below it (paper)")
    collision_until_success: bool = option(True, "(ours) only collisions up to the first predicted success count (the paper counts the whole rollout: false); docs/behavior.md")
    reward_arm_reachable: float = option(2.0, "reachability reward, arm selected and reachable (paper)")
    reward_arm_unreachable: float = option(-1.0, "reachability reward, arm selected and not reachable (paper)")
    reward_base: float = option(0.0, "reachability reward, base selected (paper)")
    select_rollouts: int = option(0, "(ours) 0: the selector's policy chooses the embodiment in the environment (paper); N > 0: N imagined arm rollouts from the current state choose it, the arm where their mean reachability reward beats reward_base (the value the selector's critic learns); docs/behavior.md")
    select_greedy: bool = option(False, "(ours) with select_rollouts: the arm rollouts' manager and worker take their modes without epsilon, as the arm acts in evaluation (false: drawn as in training); docs/behavior.md")
    arm_explore: int = option(0, "(ours) training collection only: where the selector hands an arm stage of 2 or more steps back to the base, the arm keeps acting (the worker's training draws) for up to N more steps per episode, so the replay holds what the arm does after a near miss; 0 = the mask at every step (paper); docs/behavior.md")
    arm_latch: bool = option(False, "(ours) evaluation: once the selector picks the arm, the arm stays selected to the episode's end, the order of the two-stage demos (base, then arm); false = the mask is updated at every step (paper); docs/behavior.md")
    eval_sample: str = option("", "(ours) the levels that sample their output in evaluation instead of taking the mode: a comma list of selector, manager, worker; '' = every level takes its mode. Director's evaluation samples the manager's skill and takes the worker's mode (eval_sample=manager); docs/behavior.md")
    # selector critic target Q = mu r + (1 - mu) Q_slow, mu = mu_predefined - mu_loss_scale * l_rew
    mu_predefined: float = option(0.3, "(ours; the paper gives no value) see docs/behavior.md")
    mu_loss_scale: float = option(10.0, "the factor on l_rew in mu (paper)")
    selector_discount: float = option(0.0, "(ours) 0: the selector's q is the paper's one-step value of the reachability reward; gamma > 0: a base selection's reward is reward_base + gamma max_m q_slow(s', m), s' the imagined state one step later, so the base is kept where the next state's arm is surer (docs/behavior.md)")
    # exploration: epsilon-greedy for selector and worker (paper), in imagination and collection
    epsilon_selector: float = option(0.1, "(ours) selector epsilon in the environment (training-sample mode)")
    epsilon_selector_imagination: float = option(0.5, "(ours) selector epsilon at the start of imagined rollouts: q(s, m) keeps data for both embodiments")
    selector_actor: str = option("boltzmann", "(ours) the selector actor's loss: paper (-ln pi(m|s) sg(q(s, m)) on the sampled m), baseline (the same minus the policy's expected q) or boltzmann (cross-entropy to softmax(q(s, .) / selector_temperature)); see docs/behavior.md")
    selector_temperature: float = option(0.1, "(ours) temperature of the boltzmann selector actor, in units of the reachability reward")
    epsilon_worker: float = option(0.1, "(ours) worker epsilon")
    # reward scales of the critics
    task_scale: float = option(1.0, "task-reward critic weight (the manager's; the worker's is worker_task_scale)")
    worker_task_scale: float = option(1.0, "(ours) the worker's task-reward critic weight: the paper gives the worker the task reward without a weight; Director's worker has none (0); see docs/behavior.md")
    collision_coef: float = option(-0.1, "collision critic weight (paper: -0.1; Director and Dreamer in ObstacleBase also -0.01: the *_relaxed agents)")
    progress_scale: float = option(1.0, "manager progress (or exploration) critic weight")
    goal_scale: float = option(1.0, "worker goal-reward critic weight")
    # actor-critic (Director)
    discount: float = option(0.99, "discount (Director)")
    lam: float = option(0.95, "TD(lambda) (Director)")
    entropy_selector: float = option(3e-3, "(ours) selector entropy scale eta")
    entropy_manager: float = option(1e-3, "(ours) manager entropy scale")
    entropy_worker: float = option(1e-3, "(ours) worker entropy scale")
    entropy_target: float = option(0.0, "(Director) > 0: the manager's and the worker's entropy scales adapt, one per categorical group, so that the normalised entropy (entropy over its maximum, ln of the allowed classes) stays within 10% of this target: x1.1 per update below it, /1.1 above, from 1 within [1e-5, 100] (Director: 0.5 for both); 0 = the fixed scales entropy_manager and entropy_worker (ours); docs/behavior.md")
    advantage_norm: bool = option(False, "(Director) the manager's and the worker's summed advantage minus its running mean, over its running std (decay 0.99, Director's advnorm); false = not normalised after the per-critic return scales (ours); docs/behavior.md")
    actor_lr: float = option(1e-4, "actor learning rate (Director)")
    critic_lr: float = option(1e-4, "critic learning rate (Director)")
    grad_clip: float = option(100.0, "global-norm gradient clip (Director)")
    slow_every: int = option(100, "copy critics into their slow targets every N updates (Director)")
    selector_slow_every: int = option(1, "(ours) the same for the selector's q: its target mu r + (1 - mu) q_slow is a moving average of r at rate mu per copy, so copying every update makes mu the per-update rate")
    return_norm_decay: float = option(0.99, "decay of the running return-range estimate")
    return_norm_floor: float = option(1.0, "(ours) returns are divided by max(floor, range); Director's 0.01 amplifies noise of sparse critics")
    units: int = option(256, "policy / critic MLP width")
    layers: int = option(2, "policy / critic MLP depth")
    # goal autoencoder (Director: 8 x 8 code)
    code_groups: int = option(8, "goal code: number of categorical variables (Director)")
    code_classes: int = option(8, "goal code: classes per variable (Director)")
    goal_kl_scale: float = option(1.0, "goal autoencoder KL-to-uniform weight (the start value when goal_kl_target > 0)")
    goal_kl_target: float = option(0.0, "goal autoencoder: adapt the KL weight towards this many nats (Director: 10); 0 = fixed weight")
    goal_units: int = option(0, "goal autoencoder MLP width (Director: 512); 0 = units")
    goal_layers: int = option(0, "goal autoencoder MLP depth (Director: 4); 0 = layers")
    goal_lr: float = option(1e-4, "goal autoencoder learning rate (Director)")

    def sampled_in_eval(self) -> frozenset:
        """The levels named by eval_sample (validated)."""
        levels = frozenset(x.strip() for x in self.eval_sample.split(",") if x.strip())
        unknown = sorted(levels - set(EVAL_LEVELS))
        if unknown:
            raise ConfigError(f"option 'beh.eval_sample' names {', '.join(map(repr, unknown))}; valid levels are "
                              f"{', '.join(EVAL_LEVELS)} (a comma list, '' for none)")
        return levels

    def evaluation_options(self) -> dict:
        """How the evaluation policy differs from the default one (levels sampled, the arm latched,
        the selection by rollouts), as the eval.jsonl row and <tag>_latest.json name it; its keys
        are among EVALUATION_OPTIONS."""
        out = {}
        if sampled := sorted(self.sampled_in_eval()):
            out["eval_sample"] = ",".join(sampled)
        if self.arm_latch:
            out["arm_latch"] = True
        if self.select_rollouts:
            out["select_rollouts"], out["select_greedy"] = self.select_rollouts, self.select_greedy
        return out

    def validate(self):
        self.sampled_in_eval()
        if self.worker_imitation_on not in ("arm", "all"):
            raise ConfigError(f"option 'beh.worker_imitation_on' must be arm or all, got {self.worker_imitation_on!r}")
        if self.selector_actor not in ("paper", "baseline", "boltzmann"):
            raise ConfigError(f"option 'beh.selector_actor' must be paper, baseline or boltzmann, got {self.selector_actor!r}")
        if self.select_rollouts < 0:
            raise ConfigError(f"option 'beh.select_rollouts' must be >= 0 (0 = the selector's policy), got {self.select_rollouts}")
        if self.select_greedy and not self.select_rollouts:
            raise ConfigError("option 'beh.select_greedy' shapes the imagined arm rollouts of select_rollouts; set select_rollouts=N > 0 with it")
        if self.arm_explore < 0:
            raise ConfigError(f"option 'beh.arm_explore' must be >= 0 (0 = off), got {self.arm_explore}")
        if self.arm_explore and not self.selector:
            raise ConfigError("option 'beh.arm_explore' extends the selector's arm stages; this agent has no selector "
                              "(director, dreamerv2: the embodiment is the action's group)")
        if self.arm_latch and not self.selector:
            raise ConfigError("option 'beh.arm_latch' holds the selector's arm selection; this agent has no selector "
                              "(director, dreamerv2: the embodiment is the action's group)")
        if self.select_rollouts and not self.selector:
            raise ConfigError("option 'beh.select_rollouts' chooses between base and arm; this agent has no selector "
                              "(director, dreamerv2: the embodiment is the action's group)")
        if self.selector_temperature <= 0:
            raise ConfigError(f"option 'beh.selector_temperature' must be > 0, got {self.selector_temperature}")
        if self.manager_reward not in ("progress", "explore"):
            raise ConfigError(f"option 'beh.manager_reward' must be progress or explore, got {self.manager_reward!r}")
        if self.horizon <= 0 or self.subgoal_every <= 0 or self.horizon % self.subgoal_every:
            raise ConfigError(f"options 'horizon' ({self.horizon}) must be a positive multiple of "
                              f"'subgoal_every' ({self.subgoal_every})")
        for name in ("epsilon_selector", "epsilon_selector_imagination", "epsilon_worker", "mu_predefined", "discount", "lam"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"option 'beh.{name}' must be in [0, 1], got {getattr(self, name)}")
        if not 0.0 <= self.selector_discount < 1.0:  # at 1 a base that leads nowhere would keep any value
            raise ConfigError(f"option 'beh.selector_discount' must be in [0, 1), got {self.selector_discount}")
        if self.units <= 0 or self.layers < 1 or self.slow_every < 1 or self.selector_slow_every < 1 or self.starts < 0:
            raise ConfigError("options 'units', 'layers', 'slow_every' must be positive and 'starts' >= 0")
        if self.goal_units < 0 or self.goal_layers < 0 or self.goal_kl_target < 0:
            raise ConfigError("options 'goal_units', 'goal_layers' and 'goal_kl_target' must be >= 0")
        if not 0.0 <= self.entropy_target < 1.0:
            raise ConfigError(f"option 'beh.entropy_target' must be in [0, 1) (a share of the maximum entropy; "
                              f"0 = fixed scales), got {self.entropy_target}")
        if self.worker_imitation < 0 or self.manager_imitation < 0:
            raise ConfigError("options 'worker_imitation' and 'manager_imitation' must be >= 0")
        if self.separate_networks and not self.selector:
            raise ConfigError("separate_networks=true routes by the selector's embodiment; it needs selector=true")
        if self.stage_goal_by_selection and not (self.selector and self.demos_as_goals):
            raise ConfigError("stage_goal_by_selection=true needs selector=true and demos_as_goals=true")
        if not self.manager and not self.demos_as_goals:
            raise ConfigError("manager=false needs demos_as_goals=true (without a manager the worker's goal is "
                              "the final stage goal stg2)")
        if self.manager_reward == "progress" and not self.demos_as_goals:
            raise ConfigError("manager_reward=progress needs demos_as_goals=true (the progress reward is "
                              "the similarity to the final goal stg2); use manager_reward=explore")
