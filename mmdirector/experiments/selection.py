"""`mmdirector analyze selection`: embodiment selection at fixed base poses, scored against the oracle.

Predictive reachability tested directly, without a trained base: the base follows given paths
with the arm stowed, the agent's world model filters each path's observations and actions from
its start (as `Agent.act` sees them in an episode: `Agent.observe` step by step, the previous
action being the path's), and at every pose the agent is asked whether it would take the arm:

  - agents with a selector (beh.selector: mmdirector, modified, flat, de, dg, no, explore): the
    selector policy's P(arm) and its greedy choice;
  - agents without one (director, dreamerv2): the mass the worker's policy puts on the arm's
    actions (actions.MASKS), given the manager's greedy subgoal (stg2 without a manager), and
    whether its greedy action is an arm action.

Two kinds of paths, both from the run's start area:

  - expert: the base stage (up to the hand-over pose, before the arm moves) of held-out
    demonstrations of the project's expert (demos/expert.py), drawn from a seed stream that
    `mmdirector demos` never uses;
  - straight: from a start pose, forward along aim_yaw + a yaw offset (offset 0 aims the arm's
    plane at the goal), until `closest` metres from the goal, past the closest approach or at a
    collision.

Scores (`score_paths`), against the oracle (sim/reachability.py): precision and recall of the greedy
"arm" against path_reachable (a collision-free lattice path of arm actions from the stowed arm: the
headline) and against reachable (a collision-free IK solution), P(arm) over the base-goal 2-D
distance in bins, and the share of arm choices beyond NEAR_GOAL_M (0.8 m). The scoring takes
any policy, path -> P(arm) per pose, so a stand-in with known answers can check it
(tests/test_selection.py). Several runs (`runs=A,B,C out=DIR`) give one figure of their curves
and one table (docs/experiments.md, "Selection at fixed poses").

Shapes: T poses of a path; N poses of all paths together.
"""
from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from mmdirector import config
from mmdirector.config import ConfigError, option
from mmdirector.demos import collect
from mmdirector.experiments.metrics import agreement, arm_selection_stats, distance_curve
from mmdirector.paper import AGENT_TITLES, NEAR_GOAL_M
from mmdirector.sim import actions as action_table, robot
from mmdirector.sim.reachability import aim_yaw

# The seed streams of the paths. `mmdirector demos` draws demo i of a dataset made with seed s from
# the seed sequence (s, 0, i, attempt) and probe i from (s, 1, i, attempt) (collect.STREAMS), and
# training generates its demos with the run's seed (train/loop.py ensure_demos); the evaluation
# episodes use environment seeds 10000000 + i. The held-out demos here come from (seed, 2, i,
# attempt) and the straight paths' start poses from (seed, 3, i): streams no dataset uses, for any
# seed, so no held-out path is a training demonstration.
HELD_OUT_STREAM, STRAIGHT_STREAM = 2, 3
assert not {HELD_OUT_STREAM, STRAIGHT_STREAM} & set(collect.STREAMS.values())
EXPERT_RESOLUTION = 16  # the expert's own environment: only its actions are used, the run's env renders
OUTPUTS = ("selection.json", "selection.csv", "selection.png")
CSV_COLUMNS = ("kind", "path", "step", "x", "y", "yaw", "distance", "p_arm", "arm", "q_base", "q_arm",
               "imagined_reachable", "reachable", "path_reachable")
EXTRA_COLUMNS = ("q_base", "q_arm", "imagined_reachable")  # what agent_policy reports beside P(arm); nan where absent
# the options that make the paths and the curve: a run's selection.json made with others is made again
PATH_OPTIONS = ("episodes", "starts", "yaws", "closest", "seed", "bin", "imagined")
KINDS = ("expert", "straight")
VERSION = 2  # of selection.json's scores: a file of another version is made again, not reused


@dataclass(frozen=True)
class AnalyzeOptions:
    run: str = option("", "run folder of `mmdirector train` (its latest checkpoint.pt)")
    runs: tuple[str, ...] = option((), "several run folders (comma list): each analysed (or its analysis reused), "
                                       "then one figure and one table of all of them in out")
    out: str = option("", "output folder; default RUN/analysis/selection (required with runs=)")
    episodes: int = option(10, "held-out expert demonstrations whose base stages are paths")
    starts: int = option(2, "start poses (drawn in the run's start area) of the straight paths")
    yaws: tuple[float, ...] = option((0.0, 0.03, -0.03, 0.1, -0.1, 0.3, -0.3),
                                     "yaw offsets [rad] from the aim at the goal of the straight paths, one path per "
                                     "start and offset (from the far area, offsets beyond about 0.05 rad pass the goal "
                                     "where the oracle says unreachable: near but turned away)")
    closest: float = option(0.3, "[m] a straight path stops this close to the goal (2-D)")
    seed: int = option(0, "seed of the held-out demos and the straight paths' starts (streams no dataset uses)")
    bin: float = option(0.1, "[m] width of the distance bins of the P(arm) curve")
    imagined: int = option(16, "imagined arm rollouts per pose (H steps each, manager and worker drawn as in training): "
                               "the share the world model predicts reachable is predictive reachability itself, "
                               "scored beside the policy's choice (is it the world model or the selector?); 0 = none")
    redo: bool = option(False, "with runs=: analyse every run again, also where its selection.json has these options")
    threads: int = option(1, "torch CPU threads")
    device: str = option("cpu", "cpu, cuda, cuda:N or auto")

    def validate(self):
        if self.episodes < 0 or self.starts < 0:
            raise ConfigError(f"options 'episodes' and 'starts' must be >= 0, got {self.episodes} and {self.starts}")
        if self.starts and not self.yaws:
            raise ConfigError("option 'yaws': give at least one yaw offset for the straight paths (or starts=0)")
        if self.imagined < 0:
            raise ConfigError(f"option 'imagined' must be >= 0 (0 = no imagined rollouts), got {self.imagined}")
        if self.closest < 0 or self.bin <= 0 or self.seed < 0 or self.threads < 0:
            raise ConfigError(f"options 'closest' and 'seed' must be >= 0, 'bin' > 0 and 'threads' >= 0, got "
                              f"closest={self.closest}, seed={self.seed}, bin={self.bin}, threads={self.threads}")


# ---------------------------------------------------------------------------------- paths
@dataclass
class Path:
    """One path of base poses with the arm stowed.

    poses (T, 3) base (x, y, yaw); actions (T,) the action index that led to each pose (-1 at
    t = 0); obs: T observation dicts of the environment (None for stand-ins); distance (T,)
    base-goal 2-D distance [m]; reachable, path_reachable (T,) bool, the oracle's labels."""
    kind: str
    id: int
    poses: np.ndarray
    actions: np.ndarray
    obs: list | None
    distance: np.ndarray
    reachable: np.ndarray
    path_reachable: np.ndarray


def drive(env, start, choose) -> tuple:
    """Drive env's base from pose `start` (3,): choose(t, info) -> the next action index or None
    (stop). Returns (observations (T,), infos (T,), actions (T,) with -1 at t = 0). A step that
    collides ends the path before its pose is recorded (the base did not move)."""
    obs, info = env.reset(options={"base_pose": np.asarray(start, float)})
    observations, infos, taken = [obs], [info], [-1]
    while (a := choose(len(infos) - 1, info)) is not None:
        if action_table.GROUP[a] != action_table.BASE:
            raise ValueError(f"drive: {action_table.NAMES[a]} moves the arm; a path keeps it stowed")
        obs, _, _, _, info = env.step(a)
        if info["collision"]:
            break
        observations.append(obs)
        infos.append(info)
        taken.append(a)
    return observations, infos, np.array(taken, np.int64)


def label(env, kind: str, index: int, observations, infos, taken) -> Path:
    """A Path with the oracle's labels at its poses (env: the MMDirectorEnv the path was driven in)."""
    oracle = env.unwrapped
    poses = np.stack([i["base_pose"] for i in infos])
    return Path(kind, index, poses, taken, observations, np.array([i["goal_distance_2d"] for i in infos]),
                oracle.reachable_many(poses), np.array([oracle.path_reachable(p) for p in poses], bool))


def demo_band(demo_dir: str) -> tuple:
    """The hand-over band [m] of the run's demonstrations (their metadata.json; the expert's default
    where it cannot be read): the held-out demos come from the same expert."""
    try:
        with open(os.path.join(demo_dir, "metadata.json")) as f:
            band = json.load(f).get("stop_band_m", collect.LEGACY_STOP_BAND)
        return float(band[0]), float(band[1])
    except (OSError, ValueError, TypeError, IndexError):
        from mmdirector.demos.expert import STOP_BAND
        return STOP_BAND


def expert_base_stages(env_name: str, start_area: str, episodes: int, seed: int, band):
    """The base stages of `episodes` held-out demonstrations of the expert (demos/expert.py
    demo_episode, arm_noise 0), in the run's scene and start area: yields per demo (start pose (3,),
    base actions (K,), the expert's base poses (K + 1, 3) up to the hand-over pose). Demo i makes
    the attempts of `collect.collect_one` on the seed sequences (seed, HELD_OUT_STREAM, i, attempt),
    a failed attempt moving on to the next as there."""
    import mmdirector
    from mmdirector.demos import planner
    from mmdirector.demos.expert import demo_episode, stop_candidates
    from mmdirector.demos.rollout import ExpertFailure, Rollout
    if not episodes:
        return
    env = mmdirector.make_env(env_name, mode="train", resolution=EXPERT_RESOLUTION, start_area=start_area,
                              max_steps=collect.MAX_STEPS)
    try:
        rollout = Rollout(env, planner.ClearanceGrid(env.unwrapped.scene))
        candidates = stop_candidates(rollout, band)
        for i in range(episodes):
            for attempt in range(collect.MAX_ATTEMPTS):
                try:
                    ep = demo_episode(rollout, candidates, np.random.default_rng([seed, HELD_OUT_STREAM, i, attempt]))
                    break
                except ExpertFailure:
                    continue
            else:
                raise RuntimeError(f"{env_name}: held-out demo {i}: {collect.MAX_ATTEMPTS} attempts failed")
            end = int(ep["stage_ends"][0])  # the hand-over pose: the last observation of the base stage
            yield ep["priv_base_pose"][0].astype(np.float64), ep["action"][1:end + 1].argmax(-1), \
                ep["priv_base_pose"][:end + 1]
    finally:
        env.close()


def straight_starts(env, starts: int, yaws, seed: int) -> list:
    """Start poses (3,) of the straight paths: `starts` positions drawn uniformly in env's start
    area (seed sequence (seed, STRAIGHT_STREAM, i)), each heading aim_yaw + every offset in yaws;
    the poses whose stowed base collides are left out."""
    scene = env.unwrapped.scene
    lo, hi = (np.asarray(v, float) for v in scene.start_areas[env.unwrapped.start_area])
    goal = env.unwrapped.goal
    out = []
    for i in range(starts):
        x, y, _ = np.random.default_rng([seed, STRAIGHT_STREAM, i]).uniform(lo, hi)
        for offset in yaws:
            pose = np.array([x, y, aim_yaw((x, y), goal) + offset])
            if not env.unwrapped.world.collides(pose, robot.STOWED):
                out.append(pose)
    return out


def straight_chooser(closest: float):
    """choose(t, info) for `drive`: forward until the base is `closest` [m] from the goal or the
    distance grows again (past the closest approach; at most the steps of the start distance, 4 more)."""
    forward = action_table.index_of("forward")
    last, limit = math.inf, None

    def choose(t, info):
        nonlocal last, limit
        d = info["goal_distance_2d"]
        limit = int(d / action_table.BASE_STEP) + 4 if limit is None else limit
        if d <= closest or d > last + 1e-9 or t >= limit:
            return None
        last = d
        return forward
    return choose


def make_paths(env, opts: AnalyzeOptions, env_name: str, start_area: str, demo_dir: str,
               progress: bool = True) -> list:
    """The expert and straight paths of opts in env (the run's evaluation environment), labelled."""
    starts = straight_starts(env, opts.starts, opts.yaws, opts.seed)
    bar = tqdm(total=opts.episodes + len(starts), desc=f"selection paths {os.path.basename(env_name)}", unit="path",
               disable=not progress, leave=False)
    paths = []
    for i, (start, base_actions, poses) in enumerate(expert_base_stages(env_name, start_area, opts.episodes,
                                                                        opts.seed, demo_band(demo_dir))):
        path = label(env, "expert", i, *drive(env, start, lambda t, info: int(base_actions[t])
                                               if t < len(base_actions) else None))
        if len(path.poses) != len(poses) or not np.allclose(path.poses, poses, atol=1e-4):
            raise RuntimeError(f"held-out demo {i}: the replayed base stage left the expert's path")
        paths.append(path)
        bar.update(1)
    for i, start in enumerate(starts):
        paths.append(label(env, "straight", i, *drive(env, start, straight_chooser(opts.closest))))
        bar.update(1)
    bar.close()
    return paths


# ---------------------------------------------------------------------------------- the agent
def load_agent(run: str, device: str = "cpu", threads: int = 1):
    """(agent, evaluation environment, TrainOptions as trained, checkpoint counters) of the run's
    latest checkpoint (mmdirector.policy.load_run)."""
    from mmdirector.policy import load_run
    return load_run(run, device, threads)


@torch.no_grad()
def arm_choice(agent, post: dict) -> tuple:
    """(P(arm), greedy choice is the arm) of the agent at a posterior state (B = 1): the selector's
    policy, or without a selector the worker's mass on the arm's actions given the manager's greedy
    subgoal (stg2 without a manager) and whether its greedy action is one of them."""
    feat = agent.wm.rssm.feat(post).float()  # (1, F), as Agent.decide
    beh = agent.beh
    if agent.beh_cfg.selector:
        logp = beh.selector.logits(beh.selector_inputs(feat))[0, 0]  # (M,)
        return float(logp[action_table.ARM].exp()), int(logp.argmax()) == action_table.ARM
    mask = beh.choose_mask(feat, 0.0, True)  # (1, M) all ones: every action allowed
    _, subgoal = beh.choose_subgoal(feat, mask, True)
    # (A,): the distribution Hierarchy.choose_action takes its greedy action from, on the same input
    logp = beh.worker.logits(torch.cat([feat, subgoal, mask], -1), beh.allowed(mask))[0, 0]
    arm = torch.as_tensor(action_table.MASKS[action_table.ARM], device=logp.device)
    return float(logp.exp()[arm].sum()), bool(action_table.GROUP[int(logp.argmax())] == action_table.ARM)


def path_seed(seed: int, path: Path) -> int:
    """The torch seed of a path's posterior draws (agent_policy)."""
    return int(np.random.default_rng([seed, KINDS.index(path.kind), path.id]).integers(2 ** 31))


def agent_policy(agent, seed: int = 0, imagined: int = 0):
    """policy(path) -> (P(arm) (T,), greedy arm (T,) bool, extra) of `score_paths`: the path's
    observations filtered from its start as in an episode (Agent.observe, the carry's previous
    action the path's), the posterior's draws seeded by (seed, path id) and kept apart from the
    caller's random stream. extra: {column: (T,)} of EXTRA_COLUMNS: the selector critic's q(s, base)
    and q(s, arm) (agents with a selector), and with imagined = N > 0 the share of N imagined arm
    rollouts from each pose that predictive reachability calls reachable (Hierarchy.reachable:
    some predicted reward above r_th, no predicted collision above c_th), drawn as in training."""
    from mmdirector.train.episodes import forked_rng

    def policy(path: Path):
        T = len(path.poses)
        p, arm, imag = np.zeros(T), np.zeros(T, bool), np.full(T, np.nan)
        q = np.full((T, 2), np.nan)
        carry = None
        with forked_rng(agent.device):
            torch.manual_seed(path_seed(seed, path))
            for t, obs in enumerate(path.obs):
                post = agent.observe(obs, carry, t == 0)
                p[t], arm[t] = arm_choice(agent, post)
                if agent.beh_cfg.selector:
                    q[t] = selector_q(agent, post)
                if imagined:  # on a stream of its own: the answers above do not depend on it
                    with forked_rng(agent.device):
                        torch.manual_seed(path_seed(seed, path) + 1 + t)
                        imag[t] = agent.imagined_reachability(post, imagined)
                if t + 1 < len(path.obs):
                    carry = (post, torch.eye(action_table.NUM_ACTIONS)[[int(path.actions[t + 1])]])
        return p, arm, {"q_base": q[:, action_table.BASE], "q_arm": q[:, action_table.ARM], "imagined_reachable": imag}
    return policy


@torch.no_grad()
def selector_q(agent, post: dict) -> np.ndarray:
    """The selector critic's q(s, m) (M,) at a posterior state (B = 1)."""
    feat = agent.wm.rssm.feat(post).float()
    return agent.beh.selector.value("reach", agent.beh.selector_inputs(feat))[0].cpu().numpy()


# ---------------------------------------------------------------------------------- scores
# the reachability reward table (arm and reachable, arm and not, base): the paper's, BehaviorConfig's defaults
PAPER_REWARDS = (2.0, -1.0, 0.0)


def score_paths(paths: list, policy, near: float = NEAR_GOAL_M, width: float = 0.1, progress: bool = False,
                rewards: tuple = PAPER_REWARDS):
    """Ask policy at every pose of every path and score it against the oracle.

    policy(path) -> P(arm) (T,), or (P(arm) (T,), greedy arm (T,) bool or None[, extra]) (without
    the greedy choice: P(arm) > 0.5; extra: {column of EXTRA_COLUMNS: (T,)}, the CSV's, where
    imagined_reachable, the share of imagined arm rollouts predicted reachable, is scored as "arm"
    where its reachability value beats the base's, i.e. above 1/3 with the paper's reward table). Returns (rows: one dict per pose with CSV_COLUMNS, scores: precision and
    recall of the greedy arm against path_reachable and reachable (metrics.agreement), the same per
    path kind, base rates, the curve of P(arm) over distance (metrics.distance_curve) and the arm
    choices beyond `near` (metrics.arm_selection_stats, each path a trajectory))."""
    rows, parts = [], []
    for path in tqdm(paths, desc="selection", unit="path", disable=not progress, leave=False):
        out = policy(path)
        p, arm, extra = (out, None, None) if not isinstance(out, tuple) else (tuple(out) + (None,))[:3]
        p = np.asarray(p, float).ravel()
        extra = {k: np.full(len(p), np.nan) if (extra or {}).get(k) is None else np.asarray(extra[k], float).ravel()
                 for k in EXTRA_COLUMNS}
        imag = extra["imagined_reachable"]
        arm = p > 0.5 if arm is None else np.asarray(arm, bool).ravel()
        if len(p) != len(path.poses) or len(arm) != len(path.poses):
            raise ValueError(f"policy: {len(p)} answers for {len(path.poses)} poses of {path.kind} path {path.id}")
        parts.append((path, p, arm, imag, extra["q_arm"] - extra["q_base"]))
        for t in range(len(p)):
            x, y, yaw = (float(v) for v in path.poses[t])
            rows.append({"kind": path.kind, "path": path.id, "step": t, "x": x, "y": y, "yaw": yaw,
                         "distance": float(path.distance[t]), "p_arm": float(p[t]), "arm": bool(arm[t]),
                         **{k: float(v[t]) for k, v in extra.items()},
                         "reachable": bool(path.reachable[t]), "path_reachable": bool(path.path_reachable[t])})
    return rows, _scores(parts, near, width, rewards)


def _scores(parts: list, near: float, width: float, rewards: tuple = PAPER_REWARDS) -> dict:
    """score_paths' scores of [(path, P(arm) (T,), greedy arm (T,))]."""
    def cat(arrays, dtype):  # -> (N,)
        return np.concatenate([np.asarray(a, dtype) for a in arrays]) if parts else np.zeros(0, dtype)

    paths = [x[0] for x in parts]
    p, arm = cat([x[1] for x in parts], float), cat([x[2] for x in parts], bool)
    dist, kinds = cat([q.distance for q in paths], float), cat([[q.kind] * len(q.poses) for q in paths], object)
    reach, preach = cat([q.reachable for q in paths], bool), cat([q.path_reachable for q in paths], bool)
    stats = arm_selection_stats([{"selected": a.astype(int), "goal_distance_2d": path.distance, "length": len(a)}
                                 for path, _, a, _, _ in parts], near)
    imag = cat([x[3] for x in parts], float)
    q_gap = cat([x[4] for x in parts], float)  # q(s, arm) - q(s, base): the selector's critic
    have_q = ~np.isnan(q_gap)
    have = ~np.isnan(imag)
    # predictive reachability's own verdict: the arm where P r_reachable + (1 - P) r_unreachable > r_base
    imag_arm = imag * rewards[0] + (1 - imag) * rewards[1] > rewards[2]
    beyond = stats["arm_selections"] - stats["arm_near"]
    nan = float("nan")
    return {"poses": int(len(p)), "paths": {k: sum(x[0].kind == k for x in parts) for k in KINDS},
            "arm_choices": int(arm.sum()), "mean_p_arm": float(p.mean()) if len(p) else nan,
            "path_reachable_rate": float(preach.mean()) if len(p) else nan,
            "reachable_rate": float(reach.mean()) if len(p) else nan,
            "vs_path_reachable": agreement(arm, preach), "vs_reachable": agreement(arm, reach),
            # the selector's critic's verdict (the arm where q(s, arm) > q(s, base)): what an actor that
            # followed it would choose
            "critic": {"poses": int(have_q.sum()),
                       "vs_path_reachable": agreement(q_gap[have_q] > 0, preach[have_q]),
                       "vs_reachable": agreement(q_gap[have_q] > 0, reach[have_q])},
            "imagined": {"poses": int(have.sum()),
                         "mean": float(imag[have].mean()) if have.any() else nan,
                         "vs_path_reachable": agreement(imag_arm[have], preach[have]),
                         "vs_reachable": agreement(imag_arm[have], reach[have])},
            "near_m": near, "arm_beyond_near": beyond,
            "arm_beyond_near_share": beyond / stats["arm_selections"] if stats["arm_selections"] else nan,
            "by_kind": {k: {"poses": int((kinds == k).sum()),
                            "vs_path_reachable": agreement(arm[kinds == k], preach[kinds == k]),
                            "vs_reachable": agreement(arm[kinds == k], reach[kinds == k])} for k in KINDS},
            "curve": distance_curve(dist, {"p_arm": p, "arm": arm, "path_reachable": preach, "reachable": reach,
                                           **({"imagined_reachable": np.where(have, imag, 0.0)} if have.all() else {})},
                                    width) if len(p) else None}


# ---------------------------------------------------------------------------------- files
def _clean(x):
    """nan -> None (selection.json is strict JSON), numpy scalars -> Python."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_rows(path: str, rows: list, columns=CSV_COLUMNS):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: int(v) if isinstance(v, bool) else (round(v, 6) if isinstance(v, float) else v)
                        for k, v in r.items()})
    os.replace(tmp, path)


def _label(result: dict) -> str:
    return f"{AGENT_TITLES.get(result['agent'], result['agent'])} ({result['name']})"


def figure(path: str, results: list, title: str = ""):
    """P(arm) over the base-goal 2-D distance, one line per result (selection.json dicts), with the
    oracle's path_reachable rate over the same poses as reference (one per environment)."""
    from mmdirector.experiments.plots import pyplot, color
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    oracles = {}
    for i, r in enumerate(results):
        c = r["scores"]["curve"]
        if not c:
            continue
        mid = (np.array(c["lo"]) + np.array(c["hi"])) / 2
        ax.plot(mid, c["p_arm"], "o-", ms=3, color=color(r["agent"], i), label=f"{_label(r)}: P(arm)")
        if len(results) == 1:
            ax.plot(mid, c["arm"], ":", color=color(r["agent"], i), label="greedy arm rate")
        if "imagined_reachable" in c:  # the world model's own verdict: imagined arm rollouts predicted reachable
            ax.plot(mid, c["imagined_reachable"], "x-.", ms=3, lw=0.8, color=color(r["agent"], i),
                    label=f"{_label(r)}: imagined reachable")
        oracles.setdefault(r["env"], (mid, c["path_reachable"]))
    for j, (env, (mid, rate)) in enumerate(oracles.items()):
        ax.plot(mid, rate, "--", color="0.4" if j == 0 else f"C{7 + j}", lw=1.2,
                label="oracle path_reachable rate" + (f" ({env})" if len(oracles) > 1 else ""))
    ax.axvline(NEAR_GOAL_M, color="0.7", lw=0.8)
    ax.set_xlabel("base-goal 2-D distance [m]")
    ax.set_ylabel("P(arm) / rate")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(title or "arm selection at fixed base poses", fontsize=9)
    ax.legend(fontsize=6.5, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def analyze_run(run: str, opts: AnalyzeOptions, out: str = "", progress: bool = True) -> dict:
    """Analyse one run folder; writes out (default RUN/analysis/selection)/selection.json, .csv and
    .png and returns the json's content."""
    out = out or os.path.join(run, "analysis", "selection")
    agent, env, train_opts, counters = load_agent(run, opts.device, opts.threads)
    env.unwrapped.max_steps = max(env.unwrapped.max_steps, collect.MAX_STEPS)  # a path is no episode: never truncate it
    try:
        paths = make_paths(env, opts, train_opts.env, train_opts.start_area, train_opts.demo_dir, progress)
        c = agent.beh_cfg  # the run's own reachability reward table decides imagination's verdict
        rows, scores = score_paths(paths, agent_policy(agent, opts.seed, opts.imagined), NEAR_GOAL_M, opts.bin, progress,
                                   (c.reward_arm_reachable, c.reward_arm_unreachable, c.reward_base))
    finally:
        env.close()
    result = {"name": os.path.basename(os.path.normpath(run)), "run": os.path.abspath(run),
              "agent": train_opts.agent, "recipe": getattr(train_opts, "recipe", None), "env": train_opts.env,
              "start_area": train_opts.start_area, "selector": bool(agent.beh_cfg.selector),
              "asked": ("the selector's policy" if agent.beh_cfg.selector else
                        "the worker's mass on arm actions (manager's greedy subgoal)"),
              "select_rollouts": agent.beh_cfg.select_rollouts, "env_steps": counters.get("env_steps"),
              "updates": counters.get("updates"), "scores": scores, "version": VERSION,
              "options": {**config.to_dict(opts), "out": out, "stop_band_m": list(demo_band(train_opts.demo_dir)),
                          "held_out_stream": HELD_OUT_STREAM, "straight_stream": STRAIGHT_STREAM}}
    result = _clean(result)
    os.makedirs(out, exist_ok=True)
    config.write_json(os.path.join(out, "selection.json"), result)
    write_rows(os.path.join(out, "selection.csv"), rows)
    figure(os.path.join(out, "selection.png"), [result],
           f"{_label(result)}, {result['env']}: {scores['poses']} poses on {sum(scores['paths'].values())} paths")
    return result


def reusable(run: str, opts: AnalyzeOptions) -> tuple:
    """(RUN/analysis/selection/selection.json, what it was checked against) where it was made with
    opts' paths and bins from the run's present checkpoint (the same env steps and updates), else
    (None, None). A folder without a checkpoint (a finished run's small files, `report export=` or
    results/paper/runs/) is compared with its final_eval.json: the checkpoint it was analysed from
    was the final one."""
    from mmdirector.checkpoint import CheckpointError, load_checkpoint
    try:
        with open(os.path.join(run, "analysis", "selection", "selection.json")) as f:
            old = json.load(f)
        checkpoint = os.path.join(run, "checkpoint.pt")
        if os.path.exists(checkpoint):
            source, counters = "checkpoint", load_checkpoint(checkpoint)["counters"]
        else:
            with open(os.path.join(run, "final_eval.json")) as f:
                source, counters = "final evaluation", json.load(f)
        have = (int(counters["env_steps"]), int(counters["updates"]))
    except (OSError, json.JSONDecodeError, CheckpointError, KeyError, TypeError, ValueError):
        return None, None
    want = _clean(config.to_dict(opts))
    same_paths = old.get("version") == VERSION and all(old.get("options", {}).get(k) == want[k] for k in PATH_OPTIONS)
    same_model = (old.get("env_steps"), old.get("updates")) == have
    return (old, source) if same_paths and same_model else (None, None)


def _critic(s: dict) -> list:
    """[precision, recall] of the selector critic's verdict against path_reachable (None without a selector)."""
    c = s.get("critic") or {}
    if not c.get("poses"):
        return [None, None]
    return [c["vs_path_reachable"]["precision"], c["vs_path_reachable"]["recall"]]


def _imagined(s: dict) -> list:
    """[mean share of imagined arm rollouts predicted reachable, precision, recall of its verdict
    against path_reachable] of a scores dict (None where the analysis imagined nothing)."""
    im = s.get("imagined") or {}
    if not im.get("poses"):
        return [None, None, None]
    return [im["mean"], im["vs_path_reachable"]["precision"], im["vs_path_reachable"]["recall"]]


def table_rows(results: list) -> tuple:
    """(header, rows) of the combined table: one row per run."""
    header = ["run", "agent", "recipe", "env", "env steps", "paths", "poses", "arm choices",
              "precision (path_reachable)", "recall (path_reachable)", "precision (reachable)", "recall (reachable)",
              f"arm beyond {NEAR_GOAL_M} m", "share beyond", "imagined reachable (mean)",
              "imagination precision (path_reachable)", "imagination recall (path_reachable)",
              "critic precision (path_reachable)", "critic recall (path_reachable)"]
    rows = []
    for r in results:
        s = r["scores"]
        rows.append([r["name"], r["agent"], r.get("recipe"), r["env"], r.get("env_steps"), sum(s["paths"].values()),
                     s["poses"],
                     s["arm_choices"], s["vs_path_reachable"]["precision"], s["vs_path_reachable"]["recall"],
                     s["vs_reachable"]["precision"], s["vs_reachable"]["recall"], s["arm_beyond_near"],
                     s["arm_beyond_near_share"], *_imagined(s), *_critic(s)])
    return header, rows


def combine(results: list, out: str):
    """One figure (selection.png) and one table (selection.md, selection.csv) of several runs'
    selection.json dicts in out."""
    from mmdirector.experiments.tables import Table
    os.makedirs(out, exist_ok=True)
    header, rows = table_rows(results)
    rows = [[float("nan") if v is None else v for v in row] for row in rows]
    table = Table(header, rows)
    o = results[0]["options"] if results else {}
    with open(os.path.join(out, "selection.md"), "w") as f:
        f.write(f"# Arm selection at fixed base poses ({len(results)} runs)\n\n"
                f"Greedy arm choice against the oracle at the poses of {o.get('episodes')} held-out expert base "
                f"stages and up to {o.get('starts')} x {len(o.get('yaws') or ())} straight approaches per run "
                f"(`mmdirector analyze selection`, docs/experiments.md). Precision = arm and oracle / arm; "
                f"recall = arm and oracle / oracle; share beyond = arm choices at >= {NEAR_GOAL_M} m / arm "
                f"choices.\n\n" + table.markdown())
    table.write_csv(os.path.join(out, "selection.csv"))
    figure(os.path.join(out, "selection.png"), results, f"arm selection at fixed base poses: {len(results)} runs")


def analyze_command(opts: AnalyzeOptions) -> int:
    opts.validate()
    if opts.run and opts.runs:
        raise ConfigError("give either option 'run' (one run) or option 'runs' (several, with out=), not both")
    if not opts.runs:
        result = analyze_run(opts.run, opts, opts.out)
        _print([result])
        return 0
    if not opts.out:
        raise ConfigError("option 'out' is required with runs=: the folder of the combined figure and table")
    results = []
    for run in opts.runs:
        old, source = (None, None) if opts.redo else reusable(run, opts)
        if old is not None:
            print(f"analyze selection: {run}: its analysis/selection/selection.json has these paths and this "
                  f"{source}; reused")
        results.append(old if old is not None else analyze_run(run, opts, os.path.join(run, "analysis", "selection")))
    combine(results, opts.out)
    _print(results)
    print(f"analyze selection: {len(results)} runs -> {opts.out}/selection.png, selection.md, selection.csv")
    return 0


def _print(results: list):
    from mmdirector.experiments.tables import fmt
    for r in results:
        s = r["scores"]
        a, b = s["vs_path_reachable"], s["vs_reachable"]
        print(f"{r['name']} ({r['agent']}): {s['poses']} poses, {s['arm_choices']} arm choices; vs path_reachable "
              f"precision {fmt(a['precision'])} recall {fmt(a['recall'])} ({a['reachable']} reachable); vs reachable "
              f"precision {fmt(b['precision'])} recall {fmt(b['recall'])}; beyond {NEAR_GOAL_M} m "
              f"{s['arm_beyond_near']} ({fmt(s['arm_beyond_near_share'])})"
              + ("; imagined arm rollouts: reachable {} on average, verdict precision {} recall {}".format(
                  *map(fmt, _imagined(s))) if _imagined(s)[0] is not None else "") + f" -> {r['options']['out']}")
