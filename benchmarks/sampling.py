"""Categorical sampling at the shapes of one update: torch's Categorical.sample (multinomial) and
Gumbel noise from Tensor.exponential_ (what the RSSM and the policies used) against
worldmodel.networks.categorical_index (Gumbel-max with -log(-log U) noise, what they use now).

    .venv/bin/python benchmarks/sampling.py [--threads 2] [--repeats 50] [--out results]

Writes <out>/sampling_<cpu kind>.json and .md: medians over `repeats`, interleaved.
"""
import argparse
import json
import os
import statistics
import time

import torch

from mmdirector.worldmodel.networks import categorical_index

from precision import cpu_kind

SHAPES = {"RSSM stoch, imagination (256 starts, 32 x 16)": (256, 32, 16),
          "RSSM stoch, world-model step (batch 16, 32 x 16)": (16, 32, 16),
          "one action of 32 classes, imagination (256 starts)": (256, 1, 32)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--out", default="results")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    kind, model = cpu_kind()
    methods = {"Categorical.sample": lambda x: torch.distributions.Categorical(logits=x, validate_args=False).sample(),
               "exponential_ Gumbel": lambda x: (x - torch.empty_like(x).exponential_().log()).argmax(-1),
               "categorical_index": categorical_index}
    rows = []
    for label, shape in SHAPES.items():
        x = torch.randn(shape).log_softmax(-1)
        times = {m: [] for m in methods}
        for fn in methods.values():
            fn(x)
        for _ in range(args.repeats):
            for m, fn in methods.items():
                t = time.perf_counter()
                fn(x)
                times[m].append(time.perf_counter() - t)
        rows.append({"shape": label, **{m: statistics.median(v) * 1e3 for m, v in times.items()}})
    cmd = f"python benchmarks/sampling.py --threads {args.threads} --repeats {args.repeats}"
    os.makedirs(args.out, exist_ok=True)
    base = os.path.join(args.out, f"sampling_{kind}")
    with open(base + ".json", "w") as f:
        json.dump({"meta": {"command": cmd, "cpu_kind": kind, "cpu_model": model, "threads": args.threads,
                            "torch": torch.__version__}, "rows_ms": rows}, f, indent=2)
    with open(base + ".md", "w") as f:
        f.write(f"# Categorical sampling, milliseconds per call\n\n`{cmd}`\n\nCPU: {model} ({kind}), {args.threads} "
                f"threads, torch {torch.__version__}. Medians of {args.repeats} interleaved repeats.\n\n"
                "| shape | " + " | ".join(methods) + " |\n|---|" + "---|" * len(methods) + "\n")
        for r in rows:
            f.write(f"| {r['shape']} | " + " | ".join(f"{r[m]:.3f}" for m in methods) + " |\n")
    print(open(base + ".md").read())


if __name__ == "__main__":
    main()
