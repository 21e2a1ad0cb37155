"""How well the world model predicts: reward / collision detection quality and open-loop figures.

Detection at the paper's thresholds (success: r_hat > 0.7, collision: c_hat >= 0.3, i.e. not
below 0.3), counted per step with a tolerance of one step:
  precision = predicted-positive steps within 1 step of a true event step / predicted-positive steps
  recall    = true event steps with a predicted-positive step within 1 step / true event steps
Two modes: `posterior` (states from the representation model over the whole episode) and
`openloop` (the prior imagined for H = 18 steps under the episode's actions from a posterior start
state). Open-loop windows start H steps before the first step of each event run; an episode
without events contributes windows every 6 steps, so false alarms count too.
"""
from __future__ import annotations

import numpy as np
import torch

from mmdirector.sim.actions import BASE
from mmdirector.sim.env import SUCCESS_RADIUS

REWARD_THRESHOLD = 0.7
COLLISION_THRESHOLD = 0.3
HORIZON = 18
CONTEXT = 5
STRIDE = 6


def detection_counts(pred: np.ndarray, truth: np.ndarray, tolerance: int = 1) -> np.ndarray:
    """pred, truth (L,) bool -> [true-positive predictions, predictions, found events, events]."""
    pos, true = np.flatnonzero(pred), np.flatnonzero(truth)
    if len(pos) and len(true):
        dist = np.abs(pos[:, None] - true[None, :])  # (npos, ntrue)
        tp, found = int((dist.min(1) <= tolerance).sum()), int((dist.min(0) <= tolerance).sum())
    else:
        tp = found = 0
    return np.array([tp, len(pos), found, len(true)])


def summarize(counts: np.ndarray) -> dict:
    tp, npred, found, ntrue = (int(v) for v in counts)
    return {"precision": tp / npred if npred else float("nan"),
            "recall": found / ntrue if ntrue else float("nan"),
            "predicted_steps": npred, "true_steps": ntrue}


@torch.no_grad()
def predictions(wm, episodes: list) -> list:
    """Posterior states and predictions per episode: dicts of post (L, ...) tensors plus
    'reward' (L,) and 'collision' (L,) numpy arrays."""
    out = []
    for post, ep in zip(wm.observe_episodes(episodes), episodes):
        with wm.autocast():
            reward, collision = wm.predict(wm.rssm.feat(post))  # (L,) each
        out.append({"post": post, "reward": reward.cpu().numpy(), "collision": collision.cpu().numpy()})
    return out


def event_windows(truth: np.ndarray, horizon: int = HORIZON, stride: int = STRIDE) -> list:
    """Start indices of open-loop windows (start + horizon <= L - 1) for one episode's events (L,)."""
    last = len(truth) - 1 - horizon
    if last < 0:
        return []
    onsets = [t for t in np.flatnonzero(truth) if t == 0 or not truth[t - 1]]
    if onsets:
        return sorted({int(np.clip(t - horizon, 0, last)) for t in onsets})
    return list(range(0, last + 1, stride))


@torch.no_grad()
def openloop(wm, post: dict, episode: dict, starts: list, horizon: int = HORIZON) -> dict:
    """Imagine from post[start] under the episode's actions a_{start+1 .. start+H}.

    -> states (W, H, ...) and predicted reward, collision (W, H) numpy for steps start+1 .. start+H."""
    idx = torch.as_tensor(starts)
    state = {k: v[idx] for k, v in post.items()}  # (W, ...)
    act = np.stack([episode["action"][s + 1:s + 1 + horizon] for s in starts])  # (W, H, A)
    states = wm.imagine(state, torch.as_tensor(act))  # (W, H, ...)
    with wm.autocast():
        reward, collision = wm.predict(wm.rssm.feat(states))  # (W, H)
    return {"states": states, "reward": reward.cpu().numpy(), "collision": collision.cpu().numpy()}


def detection_report(wm, episodes: list, preds: list, key: str, threshold: float) -> dict:
    """Precision / recall of predictor `key` ('reward' or 'collision') in both modes."""
    post_counts, ol_counts = np.zeros(4, int), np.zeros(4, int)
    for ep, p in zip(episodes, preds):
        truth = np.asarray(ep[key]) > 0.5  # (L,)
        post_counts += detection_counts(_positive(p[key], key, threshold), truth)
        starts = event_windows(truth)
        if starts:
            ol = openloop(wm, p["post"], ep, starts)
            for w, s in enumerate(starts):
                window_truth = truth[s + 1:s + 1 + HORIZON]
                ol_counts += detection_counts(_positive(ol[key][w], key, threshold), window_truth)
    return {"posterior": summarize(post_counts), "openloop": summarize(ol_counts), "threshold": threshold}


def near_miss_report(probes: list, preds: list, goal=None) -> dict:
    """Predicted rewards on probe episodes: the maximum over each episode and, when privileged
    fingertip positions and the goal are known, the value at the closest approach."""
    rows = []
    for ep, p in zip(probes, preds):
        row = {"max_pred": float(p["reward"].max()), "true_success_steps": int((ep["reward"] > 0.5).sum())}
        if goal is not None and "priv_ee_position" in ep and np.any(ep["priv_ee_position"]):
            dist = np.linalg.norm(ep["priv_ee_position"] - np.asarray(goal), axis=-1)
            t = int(dist.argmin())
            row.update(closest_distance=float(dist[t]), pred_at_closest=float(p["reward"][t]))
        rows.append(row)
    values = np.array([r["max_pred"] for r in rows]) if rows else np.zeros(0)
    return {"episodes": len(rows), "max_pred_quantiles": _quantiles(values),
            "above_threshold": int((values > REWARD_THRESHOLD).sum()), "per_episode": rows}


# Bands of the hand-goal distance inside the success sphere, as fractions of its radius
# (0-5, 5-7.5, 7.5-10 cm at the env's 0.1 m): the rim is where the predictor is least sure.
SUCCESS_DISTANCE_BANDS = tuple((round(lo * SUCCESS_RADIUS, 4), round(hi * SUCCESS_RADIUS, 4))
                               for lo, hi in ((0.0, 0.5), (0.5, 0.75), (0.75, 1.0)))


def contact_report(probes: list, preds: list) -> dict:
    """The collision predictor at each contact step of the probes, split by what touched (the mask
    at the step: the base driven into an obstacle, or the arm): the largest posterior c_hat within
    one step of it, its quantiles and the share at or above the 0.3 threshold (the recall of that
    kind). Where the recall falls short, this says which contacts the model misses."""
    kinds = {"base_contact": [], "arm_contact": []}
    for ep, p in zip(probes, preds):
        for t in np.flatnonzero(np.asarray(ep["collision"]) > 0.5):
            kind = "base_contact" if ep["mask"][t][BASE] > 0.5 else "arm_contact"
            kinds[kind].append(float(p["collision"][max(0, t - 1):t + 2].max()))
    out = {}
    for kind, best in kinds.items():
        best = np.array(best)
        out[kind] = {"steps": len(best), "max_pred_quantiles": _quantiles(best),
                     f"at_or_above_{COLLISION_THRESHOLD}": float((best >= COLLISION_THRESHOLD).mean()) if len(best) else None}
    return out


def success_step_prediction(demos, preds, goal=None):
    """How confident the reward predictor is where the demos succeed: quantiles over the demos of
    the largest posterior prediction within one step of each success step, and the shares above
    0.7 / 0.5 / 0.3; where the episodes record whether the goal was in the head camera's view
    (priv_goal_in_view), the share above 0.7 for success steps with and without it; given the
    goal position and episodes with priv_ee_position, the same share per band of the hand's
    distance to the goal (is it the success boundary the model cannot see?)."""
    best, view, dist = [], [], []
    for ep, p in zip(demos, preds):
        seen, ee = ep.get("priv_goal_in_view"), ep.get("priv_ee_position")
        for t in np.flatnonzero(np.asarray(ep["reward"]) > 0.5):
            best.append(float(p["reward"][max(0, t - 1):t + 2].max()))
            view.append(None if seen is None else bool(seen[t]))
            dist.append(None if ee is None or goal is None else float(np.linalg.norm(ee[t] - np.asarray(goal))))
    if not best:
        return {"steps": 0}
    best = np.array(best)
    qs = (0, .1, .25, .5, .75, .9, 1)
    out = {"steps": len(best), "quantiles": {f"q{round(q * 100)}": round(float(np.quantile(best, q)), 3) for q in qs},
           **{f"above_{x}": float((best > x).mean()) for x in (REWARD_THRESHOLD, 0.5, 0.3)}}
    if None not in view:
        view = np.array(view)
        for name, sel in (("goal_in_view", view), ("goal_out_of_view", ~view)):
            out[name] = _share_above(best, sel)
    if None not in dist:
        dist = np.array(dist)
        out["by_distance_m"] = {f"{lo}-{hi}": _share_above(best, (dist >= lo) & (dist < hi))
                                for lo, hi in SUCCESS_DISTANCE_BANDS}
    return out


def _share_above(best, sel):
    return {"steps": int(sel.sum()),
            f"above_{REWARD_THRESHOLD}": float((best[sel] > REWARD_THRESHOLD).mean()) if sel.any() else None}


def _positive(values, key, threshold):
    return values > threshold if key == "reward" else values >= threshold


def _quantiles(v):
    if not len(v):
        return {}
    return {f"q{int(q * 100)}": float(np.quantile(v, q)) for q in (0.0, 0.5, 0.9, 1.0)}


# ------------------------------------------------------------------------------- figures
@torch.no_grad()
def openloop_figure(wm, episodes: list, preds: list, context: int = CONTEXT, horizon: int = HORIZON) -> np.ndarray:
    """Rows truth / prediction / error (RGB, then depth) per episode: `context` posterior frames,
    then `horizon` imagined frames under the episode's actions, ending at its last step.

    -> (rows * R, (context + horizon) * R, 3) uint8."""
    blocks = []
    for ep, p in zip(episodes, preds):
        length = len(ep["reward"])
        if length < context + horizon:
            continue
        c0 = length - context - horizon
        post = {k: v[c0:c0 + context] for k, v in p["post"].items()}  # (context, ...)
        ol = openloop(wm, p["post"], ep, [c0 + context - 1], horizon)["states"]
        ol = {k: v[0] for k, v in ol.items()}  # (H, ...)
        feat = torch.cat([wm.rssm.feat(post), wm.rssm.feat(ol)])  # (context + H, F)
        with wm.autocast():
            dec = wm.decode(feat)
        steps = slice(c0, c0 + context + horizon)
        truth = torch.as_tensor(ep["image"][steps]).permute(0, 3, 1, 2).float() / 255  # (n, 3, H, W)
        depth = torch.as_tensor(ep["depth"][steps]).permute(0, 3, 1, 2).float() / 255  # (n, 1, H, W)
        r = wm.cfg.resolution
        truth = torch.nn.functional.interpolate(truth, size=(r, r), mode="area").permute(0, 2, 3, 1)
        depth = torch.nn.functional.interpolate(depth, size=(r, r), mode="area").permute(0, 2, 3, 1)
        pred_img, pred_depth = dec["image"].cpu(), dec["depth"].cpu()  # (n, R, R, 3), (n, R, R, 1)
        rows = [truth, pred_img, (pred_img - truth).abs(),
                depth.expand(-1, -1, -1, 3), pred_depth.expand(-1, -1, -1, 3),
                (pred_depth - depth).abs().expand(-1, -1, -1, 3)]
        for row in rows:
            blocks.append(torch.cat(list(row), 1))  # (R, n * R, 3)
        blocks.append(torch.ones(2, blocks[-1].shape[1], 3))  # separator
    if not blocks:
        return np.zeros((8, 8, 3), np.uint8)
    return (torch.cat(blocks[:-1], 0).clamp(0, 1).numpy() * 255).astype(np.uint8)
