"""Where the policy updates' FLOPs go (issue 52, item 2): per level (selector, manager, worker,
goal autoencoder), per network (actor, critic, slow critic, ...), forward and backward apart, and
how much of it is the first dense layer of each MLP (over the wide state features and the goal).

    .venv/bin/python benchmarks/flop_accounting.py [--preset cpu] [--out results]

Counts only (torch's FlopCounterMode, with the module tracker's backward flag): no timing, so it
may run beside other work. One update's behaviour parts on a synthetic batch of the preset's shape
(the rollout made once by imagination, as in training); writes results/flop_accounting_<preset>.md.
"""
import argparse
import collections
import dataclasses
import os

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from mmdirector.agent import Agent
from mmdirector.behavior.config import BehaviorConfig
from mmdirector.data.replay import to_torch
from mmdirector.train.configuration import BEHAVIOR_PRESETS
from mmdirector.worldmodel.networks import MLP
from mmdirector.worldmodel.presets import resolve

from precision import parts
from train_iteration import synthetic_batch


class SplitCounter(FlopCounterMode):
    """FlopCounterMode that also keeps the flops counted in the forward pass per module (exact; the
    tracker's module attribution in backward is not: a module used twice stays a parent), and names
    the behaviour's modules by their path in the Hierarchy (the tracker would name a network that is
    called on its own by its class; seeding its private name table is a benchmark's liberty)."""

    def __init__(self, root):
        super().__init__(display=False)
        self.forward = collections.defaultdict(int)
        for name, module in root.named_modules():
            self.mod_tracker._known_modules[module] = "Hierarchy" + ("." + name if name else "")

    def _count_flops(self, func_packet, out, args, kwargs):
        if func_packet in self.flop_registry and not self.mod_tracker.is_bw:
            flops = self.flop_registry[func_packet](*args, **kwargs, out_val=out)
            for parent in set(self.mod_tracker.parents):
                self.forward[parent] += flops
        return super()._count_flops(func_packet, out, args, kwargs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--out", default="results")
    args = ap.parse_args()
    torch.manual_seed(0)
    cfg = resolve(args.preset)
    beh = dataclasses.replace(BehaviorConfig(), **BEHAVIOR_PRESETS[args.preset])
    agent = Agent(cfg, beh, 0)
    batch = to_torch(synthetic_batch(cfg, 0, np.random.default_rng(0)))
    fns = parts(agent, batch, beh.starts)
    mlps = ["Hierarchy." + n for n, m in agent.beh.named_modules() if isinstance(m, MLP)]
    for fn in fns.values():  # one pass first (lazy state, stage goals)
        fn()
    rows = []
    for part, fn in fns.items():
        counter = SplitCounter(agent.beh)
        with counter:
            fn()
        counts = {k: sum(v.values()) for k, v in counter.get_flop_counts().items()}
        total = counts.get("Global", 0)
        fwd = counter.forward
        nets = {}  # MLP path -> [forward, first layer's forward]
        for name in mlps:
            if fwd.get(name):  # the first layer: what the MLP counts beyond its later layers (it may
                # project a networks.Concat's parts without calling its Linear module)
                depth = len(agent.beh.get_submodule(name.removeprefix("Hierarchy.")).hidden)
                later = sum(fwd.get(k, 0) for k in [f"{name}.out", *(f"{name}.hidden.{i}" for i in range(1, depth))])
                nets[name.removeprefix("Hierarchy.")] = [fwd[name], fwd[name] - later]
        rest = fwd.get("Global", 0) - sum(v[0] for v in nets.values())
        if rest > 0.05e9:
            nets["(outside the behaviour's MLPs)"] = [rest, 0]
        rows.append((part, total, total - fwd.get("Global", 0), nets))
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, f"flop_accounting_{args.preset}.md")
    lines = [f"# Where the FLOPs of one update go, preset `{args.preset}`", "",
             f"`python benchmarks/flop_accounting.py --preset {args.preset}` (FlopCounterMode counts, no timing; "
             f"torch {torch.__version__}). GFLOP of one update's parts on a synthetic batch of the preset's shape "
             f"({cfg.batch_size} x {cfg.seq_len}, {beh.starts or cfg.batch_size * cfg.seq_len} imagination starts, "
             f"horizon {beh.horizon}). Per part: its GFLOP, forward and backward; per MLP: its forward GFLOP "
             "and that of its first dense layer (over the state features and the goal); an MLP's backward is "
             "about twice its forward where its inputs need no gradient (the actors' and critics' inputs are "
             "detached), so a first layer's whole cost is about 3x its forward.", "",
             "| part | network (MLP) | GFLOP | forward | backward | first layer, forward |", "|---|---|---|---|---|---|"]
    grand = [0, 0, 0]
    for part, total, back, nets in rows:
        first = sum(v[1] for v in nets.values())
        lines.append(f"| **{part}** | (all) | **{total / 1e9:.1f}** | {(total - back) / 1e9:.1f} | {back / 1e9:.1f} | "
                     f"{first / 1e9:.1f} |")
        grand = [grand[0] + total, grand[1] + back, grand[2] + first]
        for net, (f, f1) in sorted(nets.items(), key=lambda kv: -kv[1][0]):
            if f >= 0.05e9:
                lines.append(f"| | {net} | | {f / 1e9:.1f} | | {f1 / 1e9:.1f} |")
    lines.append(f"| **whole update** | | **{grand[0] / 1e9:.1f}** | {(grand[0] - grand[1]) / 1e9:.1f} | "
                 f"{grand[1] / 1e9:.1f} | {grand[2] / 1e9:.1f} |")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
