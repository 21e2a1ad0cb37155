"""fp32 against bf16 autocast (`wm.amp`), part by part, interleaved, with the FLOPs behind each part.

    .venv/bin/python benchmarks/precision.py [--preset cpu] [--threads 2] [--rounds 5] [--out results] [--device cuda] [--profile 6]

One agent per precision, the same initial weights and the same synthetic replay batch (the
preset's shape; the cost does not depend on the pixel values). Each round times, for fp32 and then
bf16, the world-model update, the imagined rollout (predictive reachability's) and each level's
policy update on that rollout (selector, worker, manager, and the goal autoencoder), so that the
two precisions see the same machine state; the medians over rounds are reported. torch's
FlopCounterMode counts each part's FLOPs once (forward and backward), which gives the achieved
GFLOP/s. The CPU kind (whether it has AVX-512 BF16, on which oneDNN's bf16 kernels depend) is
written beside every figure: compare timings only within one kind.

Writes <out>/precision_<preset>_<kind>.json and .md.
"""
import argparse
import dataclasses
import json
import os
import platform
import resource
import statistics
import time

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from mmdirector.agent import Agent
from mmdirector.behavior.config import BehaviorConfig
from mmdirector.cores import keep_freed_memory
from mmdirector.data.replay import to_torch
from mmdirector.train.configuration import BEHAVIOR_PRESETS
from mmdirector.worldmodel.model import cpu_has_fast_bf16
from mmdirector.worldmodel.presets import resolve

from train_iteration import synthetic_batch
from wm_update import matmul_rate


def cpu_kind() -> str:
    try:
        flags = open("/proc/cpuinfo").read()
    except OSError:
        flags = ""
    model = next((line.split(":", 1)[1].strip() for line in flags.splitlines() if line.startswith("model name")),
                 platform.processor() or "?")
    return ("avx512_bf16" if "avx512_bf16" in flags else "no_avx512_bf16"), model


def parts(agent, batch, starts):
    """{part: fn} of one update, in its order; fn() runs the part once (the rollout is made anew
    by "imagination" and reused by the levels after it)."""
    state = {}

    def wm():
        state["post"] = agent.wm.train_step(batch)[1]
        start = {k: v.flatten(0, 1).detach() for k, v in state["post"].items()}
        state["start"] = {k: v[:starts] for k, v in start.items()} if starts else start

    def imagination():
        state["roll"] = agent.beh.imagine(agent.wm, state["start"])

    out = {"world_model": wm, "imagination": imagination,
           "goal_autoencoder": lambda: agent.beh.goal_ae.update(state["start"]["deter"].float()),
           "selector": lambda: agent.beh.train_selector(state["roll"]),
           "worker": lambda: agent.beh.train_worker(state["roll"])}
    if agent.beh_cfg.manager:
        out["manager"] = lambda: agent.beh.train_manager(state["roll"])
    return out


# profiler operator names of the two FLOP-counted kinds of work (FlopCounterMode's aten.mm, aten.addmm,
# aten.convolution and aten.convolution_backward); everything else is elementwise, normalisation, copies, optimiser
KINDS = {"matrix products": ("aten::mm", "aten::addmm"),
         "convolutions": ("aten::_convolution", "aten::mkldnn_convolution", "aten::convolution_backward")}
FLOP_KINDS = {"matrix products": ("aten.mm", "aten.addmm"), "convolutions": ("aten.convolution", "aten.convolution_backward")}


def profile_ops(fns, n, op_flops) -> dict:
    """{part: {"top": [{op, self_s, share, calls}] (the n operators with the most self CPU time in one run),
    "kinds": {kind: {self_s, share, gflop, gflops}}}}, the kinds being matrix products, convolutions and the rest."""
    from torch.profiler import ProfilerActivity, profile
    out = {}
    for part, fn in fns.items():
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            fn()
        events = [e for e in prof.key_averages() if e.self_cpu_time_total > 0]
        total = sum(e.self_cpu_time_total for e in events) or 1
        events.sort(key=lambda e: -e.self_cpu_time_total)
        kinds = {}
        for kind, names in KINDS.items():
            t = sum(e.self_cpu_time_total for e in events if e.key in names) / 1e6
            g = sum(op_flops[part].get(k, 0) for k in FLOP_KINDS[kind])
            kinds[kind] = {"self_s": t, "share": t * 1e6 / total, "gflop": g, "gflops": g / t if t else 0.0}
        rest = total / 1e6 - sum(k["self_s"] for k in kinds.values())
        kinds["the rest"] = {"self_s": rest, "share": rest * 1e6 / total, "gflop": 0.0, "gflops": 0.0}
        out[part] = {"top": [{"op": e.key, "self_s": e.self_cpu_time_total / 1e6, "share": e.self_cpu_time_total / total,
                              "calls": e.count} for e in events[:n]], "kinds": kinds}
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default="results")
    ap.add_argument("--device", default="cpu", help="cpu or cuda (benchmarks/gpu_check.sh)")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="also profile one fp32 round (torch.profiler) and write each part's N costliest operators")
    args = ap.parse_args()
    malloc = "tuned" if keep_freed_memory() else "system"  # as `mmdirector train` runs (MMDIRECTOR_ALLOCATOR=system: glibc's)
    torch.set_num_threads(args.threads)
    kind, model = cpu_kind()
    cuda = args.device.startswith("cuda")
    if cuda:  # the GPU's name for the file and the page; times wait for the kernels (synchronize)
        model = torch.cuda.get_device_name(args.device)
        kind = "cuda_" + "".join(c if c.isalnum() else "_" for c in model).strip("_").lower()
    sync = torch.cuda.synchronize if cuda else (lambda: None)
    agents, fns = {}, {}
    for name, amp in (("fp32", False), ("bf16", True)):
        torch.manual_seed(0)
        cfg = dataclasses.replace(resolve(args.preset), amp=amp)
        beh = dataclasses.replace(BehaviorConfig(), **BEHAVIOR_PRESETS[args.preset])
        agents[name] = Agent(cfg, beh, 0, args.device)
        batch = to_torch(synthetic_batch(cfg, 0, np.random.default_rng(0)), args.device)
        fns[name] = parts(agents[name], batch, beh.starts)
        for fn in fns[name].values():  # warm-up (oneDNN primitives, allocator)
            fn()
    flops, first, op_flops = {}, {}, {}
    for name in fns:
        flops[name] = {}
        for part, fn in fns[name].items():
            counter = FlopCounterMode(display=False)
            with counter:
                fn()
            flops[name][part] = counter.get_total_flops() / 1e9
            if name == "fp32":  # per operator, and the MLPs' first dense layers (over the wide state features), forward and backward
                op_flops[part] = {str(k): v / 1e9 for k, v in counter.get_flop_counts().get("Global", {}).items()}
                first[part] = sum(sum(v.values()) for k, v in counter.get_flop_counts().items()
                                  if k.endswith("MLP.hidden.0.0")) / 1e9
    times = {name: {part: [] for part in fns[name]} for name in fns}
    for _ in range(args.rounds):  # interleaved: fp32 then bf16 within each round
        for name in fns:
            for part, fn in fns[name].items():
                sync()
                t = time.perf_counter()
                fn()
                sync()
                times[name][part].append(time.perf_counter() - t)
    # peak matmul rates; without oneDNN bf16 kernels a bf16 matmul runs about 100x slower, so a smaller one is timed
    fast_bf16 = cpu_has_fast_bf16()
    slow_bf16 = not cuda and not fast_bf16
    peak_n = {"fp32": 2048, "bf16": 512 if slow_bf16 else 2048}
    peak = {} if cuda else {name: matmul_rate(dtype, n=peak_n[name], repeats=3 if slow_bf16 and name == "bf16" else 10)
                            for name, dtype in (("fp32", torch.float32), ("bf16", torch.bfloat16))}
    ops = profile_ops(fns["fp32"], args.profile, op_flops) if args.profile else {}
    rows = []
    for part in fns["fp32"]:
        t32, t16 = (statistics.median(times[n][part]) for n in ("fp32", "bf16"))
        g = flops["fp32"][part]
        rows.append({"part": part, "gflop": g, "first_layer_gflop": first.get(part, 0.0), "fp32_s": t32, "bf16_s": t16,
                     "fp32_gflops": g / t32, "bf16_gflops": g / t16, "speedup": t32 / t16})
    total = {k: sum(r[k] for r in rows) for k in ("gflop", "first_layer_gflop", "fp32_s", "bf16_s")}
    total.update(part="whole update", fp32_gflops=total["gflop"] / total["fp32_s"],
                 bf16_gflops=total["gflop"] / total["bf16_s"], speedup=total["fp32_s"] / total["bf16_s"])
    rows.append(total)
    meta = {"command": f"python benchmarks/precision.py --preset {args.preset} --threads {args.threads} "
                       f"--rounds {args.rounds}" + (f" --device {args.device}" if cuda else "") + (f" --profile {args.profile}" if args.profile else ""), "device": args.device, "preset": args.preset, "threads": args.threads,
            "rounds": args.rounds, "matmul_peak_gflops": peak, "matmul_peak_n": peak_n, "cpu_kind": kind, "cpu_model": model, "torch": torch.__version__,
            "mkldnn_bf16": fast_bf16, "malloc": malloc,
            "peak_resident_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    os.makedirs(args.out, exist_ok=True)
    base = os.path.join(args.out, f"precision_{args.preset}_{kind}")
    with open(base + ".json", "w") as f:
        json.dump({"meta": meta, "rows": rows, "bf16_gflop": flops["bf16"], "fp32_top_operators": ops}, f, indent=2)
    with open(base + ".md", "w") as f:
        where = (f"GPU: {model}, torch {torch.__version__} (CUDA {torch.version.cuda})" if cuda else
                 f"CPU: {model} ({kind}; oneDNN bf16: {meta['mkldnn_bf16']}), {args.threads} threads, torch "
                 f"{torch.__version__}, malloc {malloc} (mmdirector/cores.py), peak resident {meta['peak_resident_mb']:.0f} MB")
        f.write(f"# fp32 against bf16 autocast, preset `{args.preset}`\n\n`{meta['command']}`\n\n"
                f"{where}. Medians of {args.rounds} interleaved rounds; GFLOP from FlopCounterMode "
                f"(forward and backward, fp32 run)." + (
                    f" Peak matmul in the same run (n x n, median): fp32 {peak['fp32']:.0f} GFLOP/s (n = {peak_n['fp32']}), "
                    f"bf16 {peak['bf16']:.0f} GFLOP/s (n = {peak_n['bf16']}); the share of peak is the part's GFLOP/s over its dtype's peak"
                    + (" (for bf16 none: without oneDNN bf16 kernels autocast runs some operators in fp32, so its peak bounds "
                       "nothing)." if slow_bf16 else ".")
                    if peak else "") + "\n\n"
                "First layers: the GFLOP of the first dense layer of every MLP in the part (for the policies: over the 1024-wide state "
                "features and the goal, in every actor, critic and slow critic), forward and backward.\n\n"
                "| part | GFLOP | of it first layers | fp32 s | bf16 s | fp32 GFLOP/s | bf16 GFLOP/s | bf16 speed-up |"
                + (" fp32 share of peak | bf16 share of peak |" if peak else "") + "\n"
                + "|---" * (10 if peak else 8) + "|\n")
        for r in rows:
            f.write(f"| {r['part']} | {r['gflop']:.1f} | {r['first_layer_gflop']:.1f} | {r['fp32_s']:.3f} | {r['bf16_s']:.3f} | "
                    f"{r['fp32_gflops']:.0f} | {r['bf16_gflops']:.0f} | {r['speedup']:.2f}x |"
                    + (f" {r['fp32_gflops'] / peak['fp32']:.0%} | " + ("– |" if slow_bf16 else f"{r['bf16_gflops'] / peak['bf16']:.0%} |")
                       if peak else "") + "\n")
        if ops:
            f.write("\nWhere the fp32 time goes (each part once more under torch.profiler, its overhead included): the self CPU "
                    "time of matrix products (mm, addmm), of convolutions (forward and backward) and of everything else "
                    "(elementwise, normalisation, copies, the optimiser), with the GFLOP/s of the first two:\n\n"
                    "| part | profiled s | matrix products: share, GFLOP/s | convolutions: share, GFLOP/s | the rest: share |\n"
                    "|---|---|---|---|---|\n")
            for part, o in ops.items():
                k = o["kinds"]
                mp, cv = k["matrix products"], k["convolutions"]
                conv = f"{cv['share']:.0%}, {cv['gflops']:.0f}" if cv["gflop"] else "–"
                f.write(f"| {part} | {sum(v['self_s'] for v in k.values()):.3f} | {mp['share']:.0%}, {mp['gflops']:.0f} | "
                        f"{conv} | {k['the rest']['share']:.0%} |\n")
            f.write(f"\nThe {args.profile} costliest operators of each part (self CPU time, share of the part's profiled time):\n\n"
                    "| part | operator | self s | share | calls |\n|---|---|---|---|---|\n")
            for part, o in ops.items():
                for r in o["top"]:
                    f.write(f"| {part} | `{r['op']}` | {r['self_s']:.3f} | {r['share']:.0%} | {r['calls']} |\n")
    print(open(base + ".md").read())


if __name__ == "__main__":
    main()
