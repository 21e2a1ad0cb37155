"""Side by side with a peer, report-only: NM512/r2dreamer's update against ours, same machine, same run.

    .venv/bin/python benchmarks/peer_r2dreamer.py [--threads 2] [--rounds 3] [--source GIT_DIR_OR_URL] [--out results]

The peer is NM512/r2dreamer at the pinned commit PEER_COMMIT (MIT licence). It is fetched at benchmark
time into the ignored folder `.peer/` (`git clone`, or `git archive` from a local mirror given by
--source), with the two packages its model imports that this project does not use (tensordict,
omegaconf; installed with `pip --target .peer/site --no-deps`, not into the venv). Nothing of it
is copied into or committed with this repository. Where it cannot be fetched the benchmark writes
a note saying so and times ours alone.

What is timed (medians over interleaved rounds, one update each, after a warm-up update):
- the peer: its `Dreamer.update` (world model, imagination, actor, critic, replay value loss, its
  optimiser) at its size12M, batch 16 x 32, 64 px images, a 6-dimensional continuous action (DMC
  walker's), its default representation loss (`r2dreamer`, no decoder) and, as the closer match to
  ours, `rep_loss=dreamer` (with the image decoder). Its source hard-codes float16 autocast; the
  benchmark swaps that one name (`dreamer.autocast`) for fp32 (autocast off) or bf16 autocast, as
  fp16 on a CPU is not what anyone would run. torch.compile is off (its config's `compile`), as ours
  is not compiled either. torch.distributions' argument validation stays as the peer's code leaves
  it (on; ours no longer uses torch.distributions).
- ours: the whole update of the `cpu` and `paper` presets (world model, the imagined rollout,
  goal autoencoder, selector, worker, manager), as benchmarks/precision.py times it.
GFLOP per update from torch's FlopCounterMode (forward and backward) around one fp32 update of each.

Writes <out>/peer_r2dreamer_<cpu kind>.json and .md.
"""
import argparse
import contextlib
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from mmdirector.agent import Agent
from mmdirector.behavior.config import BehaviorConfig
from mmdirector.data.replay import to_torch
from mmdirector.train.configuration import BEHAVIOR_PRESETS
from mmdirector.worldmodel.presets import resolve

from precision import cpu_kind, parts
from train_iteration import synthetic_batch

PEER = "NM512/r2dreamer"
PEER_COMMIT = "546e4fab8146ea4b14e1d7726bbc1a8a1d50322f"
PEER_URL = f"https://github.com/{PEER}.git"
# what its model code imports beyond torch and numpy (pinned, pure Python wheels)
PEER_PACKAGES = ["tensordict==0.15.3", "cloudpickle==3.1.3", "pyvers==0.2.3", "omegaconf==2.4.0"]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def fetch_peer(source: str, folder: str) -> str:
    """The peer's tree at PEER_COMMIT under `folder`/src, and its packages under `folder`/site.
    Returns "" when ready, else why not (the note for the report)."""
    src, site = os.path.join(folder, "src"), os.path.join(folder, "site")
    stamp = os.path.join(src, ".commit")
    if not (os.path.exists(stamp) and open(stamp).read().strip() == PEER_COMMIT):
        os.makedirs(src, exist_ok=True)
        try:
            if os.path.isdir(source):  # a local git directory (a mirror): export the pinned commit
                tar = subprocess.run(["git", "--git-dir", source, "archive", PEER_COMMIT], check=True,
                                     capture_output=True).stdout
                subprocess.run(["tar", "x", "-C", src], input=tar, check=True, capture_output=True)
            else:
                clone = os.path.join(folder, "clone")
                if not os.path.isdir(clone):
                    subprocess.run(["git", "clone", "-q", source, clone], check=True, capture_output=True, timeout=300)
                tar = subprocess.run(["git", "-C", clone, "archive", PEER_COMMIT], check=True, capture_output=True).stdout
                subprocess.run(["tar", "x", "-C", src], input=tar, check=True, capture_output=True)
        except (subprocess.SubprocessError, OSError) as e:
            err = getattr(e, "stderr", b"") or b""
            return f"could not fetch {PEER} at {PEER_COMMIT[:7]} from {source}: {err.decode(errors='replace').strip() or e}"
        with open(stamp, "w") as f:
            f.write(PEER_COMMIT + "\n")
    if not os.path.isdir(os.path.join(site, "tensordict")):
        r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", site, *PEER_PACKAGES],
                           capture_output=True, text=True)
        if r.returncode:
            return f"could not install the peer's packages {PEER_PACKAGES}: {r.stderr.strip().splitlines()[-1:]}"
    return ""


def peer_agent(folder: str, rep_loss: str, batch_length: int):
    """(update function, its batch maker) of the peer's Dreamer at size12M on the CPU."""
    src, site = os.path.join(folder, "src"), os.path.join(folder, "site")
    for p in (site, src):
        if p not in sys.path:
            sys.path.insert(0, p)
    import gymnasium as gym
    from omegaconf import OmegaConf
    from tensordict import TensorDict
    import dreamer as peer

    def load(*parts):  # the raw YAML, without Hydra's keys (its `defaults`, `hydra`, and the logdir's ${now:})
        raw = OmegaConf.to_container(OmegaConf.load(os.path.join(src, "configs", *parts)), resolve=False)
        return {k: v for k, v in raw.items() if k not in ("defaults", "hydra", "logdir")}

    cfg = OmegaConf.create({**load("configs.yaml"), "env": load("env", "dmc_vision.yaml"),
                            "model": {**load("model", "_base_.yaml"), **load("model", "size12M.yaml")}})
    cfg.device, cfg.batch_length, cfg.model.compile, cfg.model.rep_loss = "cpu", batch_length, False, rep_loss
    obs = gym.spaces.Dict({"image": gym.spaces.Box(0, 255, (64, 64, 3), np.uint8)})
    act = gym.spaces.Box(-1.0, 1.0, (6,), np.float32)
    with contextlib.redirect_stdout(open(os.devnull, "w")):  # it prints its parameter counts
        agent = peer.Dreamer(cfg.model, obs, act).to("cpu")
    B, T = int(cfg.batch_size), batch_length
    rng = np.random.default_rng(0)
    fields = {"image": torch.as_tensor(rng.integers(0, 255, (B, T, 64, 64, 3), dtype=np.uint8)),
              "action": torch.as_tensor(rng.uniform(-1, 1, (B, T, 6)).astype(np.float32)),
              "reward": torch.as_tensor(rng.standard_normal((B, T, 1)).astype(np.float32)),
              "is_first": torch.zeros(B, T, dtype=torch.bool), "is_last": torch.zeros(B, T, 1),
              "is_terminal": torch.zeros(B, T, 1)}
    fields["is_first"][:, 0] = True
    initial = agent.rssm.initial(B)

    class Replay:  # the one batch, anew each time (its preprocess replaces the image in place)
        def sample(self):
            return TensorDict({k: v.clone() for k, v in fields.items()}, batch_size=(B, T)), None, initial

        def update(self, index, stoch, deter):
            pass

    replay = Replay()

    def run(dtype):
        peer.autocast = ((lambda device_type, dtype: torch.autocast("cpu", enabled=False)) if dtype is None else
                         (lambda device_type, dtype, _d=dtype: torch.autocast("cpu", dtype=_d)))
        agent.update(replay)
    return run, sum(p.numel() for p in agent._named_params.values()), B


def our_update(preset: str, amp: bool):
    torch.manual_seed(0)
    cfg = dataclasses.replace(resolve(preset), amp=amp)
    beh = dataclasses.replace(BehaviorConfig(), **BEHAVIOR_PRESETS[preset])
    agent = Agent(cfg, beh, 0, "cpu")
    batch = to_torch(synthetic_batch(cfg, 0, np.random.default_rng(0)), "cpu")
    fns = list(parts(agent, batch, beh.starts).values())
    modules = [m for m in vars(agent).values() if isinstance(m, torch.nn.Module)]
    params = sum(p.numel() for m in modules for p in m.parameters())
    return (lambda: [fn() for fn in fns]), (cfg.batch_size, cfg.seq_len, cfg.resolution), params


def gflop(fn) -> float:
    counter = FlopCounterMode(display=False)
    with counter:
        fn()
    return counter.get_total_flops() / 1e9


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--source", default=os.environ.get("R2DREAMER_SOURCE", PEER_URL),
                    help="where to fetch the peer: a git URL, or a local git directory (a mirror)")
    ap.add_argument("--peer-dir", default=os.path.join(ROOT, ".peer", "r2dreamer"))
    ap.add_argument("--presets", default="cpu,paper")
    ap.add_argument("--out", default="results")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    kind, model = cpu_kind()
    note = fetch_peer(args.source, args.peer_dir)
    candidates = {}  # name: {dtype: fn}, their shapes
    shapes = {}
    if not note:
        for rep in ("r2dreamer", "dreamer"):
            run, n, batch = peer_agent(args.peer_dir, rep, 32)
            name = f"r2dreamer size12M rep_loss={rep}"
            candidates[name] = {"fp32": (lambda r=run: r(None)), "bf16": (lambda r=run: r(torch.bfloat16))}
            shapes[name] = (batch, 32, 64, n)
    for preset in args.presets.split(","):
        f32, shape, n = our_update(preset, False)
        b16, _, _ = our_update(preset, True)
        name = f"mmdirector preset={preset}"
        candidates[name] = {"fp32": f32, "bf16": b16}
        shapes[name] = (*shape, n)
    for fns in candidates.values():  # warm-up: oneDNN primitives, allocator, the optimisers' state
        for fn in fns.values():
            fn()
    flops = {name: gflop(fns["fp32"]) for name, fns in candidates.items()}
    times = {name: {d: [] for d in fns} for name, fns in candidates.items()}
    for _ in range(args.rounds):  # interleaved: every candidate and dtype once per round
        for name, fns in candidates.items():
            for d, fn in fns.items():
                t = time.perf_counter()
                fn()
                times[name][d].append(time.perf_counter() - t)
    rows = []
    for name in candidates:
        B, T, R, n = shapes[name]
        row = {"model": name, "batch": f"{B} x {T}", "resolution": R, "parameters": n, "gflop": flops[name]}
        for d in ("fp32", "bf16"):
            s = statistics.median(times[name][d])
            row[f"{d}_s"], row[f"{d}_gflops"] = s, flops[name] / s
        rows.append(row)
    peer_rows = [r for r in rows if r["model"].startswith("r2dreamer")]
    ratios = {}
    for r in rows:
        if r["model"].startswith("mmdirector") and peer_rows:
            for p in peer_rows:
                for d in ("fp32", "bf16"):
                    ratios[f"{r['model']} / {p['model']} ({d})"] = r[f"{d}_gflops"] / p[f"{d}_gflops"]
    meta = {"command": f"python benchmarks/peer_r2dreamer.py --threads {args.threads} --rounds {args.rounds}",
            "peer": PEER, "peer_commit": PEER_COMMIT, "note": note, "threads": args.threads, "rounds": args.rounds,
            "cpu_kind": kind, "cpu_model": model, "torch": torch.__version__}
    os.makedirs(args.out, exist_ok=True)
    base = os.path.join(args.out, f"peer_r2dreamer_{kind}")
    with open(base + ".json", "w") as f:
        json.dump({"meta": meta, "rows": rows, "achieved_gflops_ratio": ratios}, f, indent=2)
    with open(base + ".md", "w") as f:
        f.write(f"# One update beside {PEER} ({PEER_COMMIT[:7]}), report-only\n\n`{meta['command']}`\n\n"
                f"CPU: {model} ({kind}), {args.threads} threads, torch {torch.__version__}. Medians of {args.rounds} "
                "interleaved rounds, one update each; GFLOP from FlopCounterMode (forward and backward, fp32). "
                "The peer's update is its own `Dreamer.update` with its float16 autocast swapped for fp32 or bf16 "
                "and torch.compile off; ours is the whole update (world model, imagination, every level's policy "
                "update). See the docstring of benchmarks/peer_r2dreamer.py.\n\n")
        if note:
            f.write(f"**Peer skipped**: {note}\n\n")
        f.write("| model | batch | px | parameters | GFLOP/update | fp32 s | fp32 GFLOP/s | bf16 s | bf16 GFLOP/s |\n"
                "|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['model']} | {r['batch']} | {r['resolution']} | {r['parameters'] / 1e6:.1f}M | {r['gflop']:.1f} | "
                    f"{r['fp32_s']:.3f} | {r['fp32_gflops']:.0f} | {r['bf16_s']:.3f} | {r['bf16_gflops']:.0f} |\n")
        if ratios:
            f.write("\nAchieved GFLOP/s, ours over the peer's:\n\n| pair | ratio |\n|---|---|\n")
            for k, v in ratios.items():
                f.write(f"| {k} | {v:.2f}x |\n")
    print(open(base + ".md").read())


if __name__ == "__main__":
    main()
