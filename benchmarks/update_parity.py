"""Learning parity of a change to the update (issue 52, item 2): the losses of the same updates,
this tree against a git ref, from the same initial weights on the same synthetic batches.

    .venv/bin/python benchmarks/update_parity.py REF [--updates 20] [--preset cpu] [--threads 1] [--amp]

A change that keeps the maths (a cheaper layout of the same sums) gives the same losses up to the
rounding of its floating-point sums, which the updates then carry on: in fp32 they should agree to
about 1e-4 relative over a few dozen updates; under bf16 autocast they drift more, by rounding.
A change that alters the maths shows up at the first update. REF is checked out in a temporary
git worktree; each side runs in its own process (no timing: it may run beside other work).
Writes results/update_parity_<preset>[_amp].md.
"""
import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile

KEYS = ("wm/loss", "wm/image_loss", "wm/reward_loss", "wm/kl", "goal_ae/goal_rec", "selector/critic_loss",
        "worker/critic_loss", "worker/actor_loss", "worker/entropy", "manager/critic_loss", "manager/actor_loss",
        "manager/entropy")


def losses(args):
    """This process's tree: the metrics of `updates` agent updates (one line of JSON)."""
    import numpy as np
    import torch

    from mmdirector.agent import Agent
    from mmdirector.behavior.config import BehaviorConfig
    from mmdirector.train.configuration import BEHAVIOR_PRESETS
    from mmdirector.worldmodel.presets import resolve
    from train_iteration import synthetic_batch

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    cfg = dataclasses.replace(resolve(args.preset), amp="true" if args.amp else "false")
    beh = dataclasses.replace(BehaviorConfig(), **BEHAVIOR_PRESETS[args.preset])
    agent = Agent(cfg, beh, 0)
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(args.updates):
        m = agent.train_step(synthetic_batch(cfg, 0, rng))
        rows.append({k: float(m[k]) for k in KEYS if k in m})
    print(json.dumps(rows))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ref", nargs="?")
    ap.add_argument("--updates", type=int, default=20)
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--amp", action="store_true", help="bf16 autocast (wm.amp=true) on both sides")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", default="results")
    args = ap.parse_args()
    if args.child:
        return losses(args)
    if not args.ref:
        ap.error("give the git ref to compare against (e.g. HEAD~1)")
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(here)
    ref = subprocess.run(["git", "rev-parse", "--short", args.ref], cwd=root, capture_output=True, text=True,
                         check=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                          check=True).stdout.strip()
    child = [sys.executable, os.path.join(here, "update_parity.py"), "--child", "--updates", str(args.updates),
             "--preset", args.preset, "--threads", str(args.threads)] + (["--amp"] if args.amp else [])
    with tempfile.TemporaryDirectory() as tmp:
        old = os.path.join(tmp, "old")
        subprocess.run(["git", "worktree", "add", "-f", "-q", old, ref], cwd=root, check=True)
        try:
            env = dict(os.environ, PYTHONPATH=os.pathsep.join([old, here]))
            a = json.loads(subprocess.run(child, env=env, capture_output=True, text=True, check=True).stdout)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", old], cwd=root, check=False)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, here]))
    b = json.loads(subprocess.run(child, env=env, capture_output=True, text=True, check=True).stdout)
    keys = [k for k in KEYS if k in a[0] and k in b[0]]
    rel = lambda x, y: abs(x - y) / max(abs(x), abs(y), 1e-8)
    name = f"update_parity_{args.preset}{'_amp' if args.amp else ''}.md"
    lines = [f"# The same {args.updates} updates: {ref} against the working tree at {head}", "",
             f"`python benchmarks/update_parity.py {args.ref} --updates {args.updates} --preset {args.preset}"
             f"{' --amp' if args.amp else ''}{f' --threads {args.threads}' if args.threads != 1 else ''}`: preset `{args.preset}`, {'bf16 autocast' if args.amp else 'fp32'}, "
             "the same initial weights and synthetic batches on both sides. Per loss: its value at the first "
             "and the last update on each side, and the largest relative difference over all updates.", "",
             f"| metric | first ({ref}) | first (tree) | last ({ref}) | last (tree) | largest relative difference |",
             "|---|---|---|---|---|---|"]
    for k in keys:
        worst = max(rel(x[k], y[k]) for x, y in zip(a, b))
        lines.append(f"| {k} | {a[0][k]:.6g} | {b[0][k]:.6g} | {a[-1][k]:.6g} | {b[-1][k]:.6g} | {worst:.1e} |")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, name), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
