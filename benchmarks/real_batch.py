"""Does the synthetic batch of the update benchmarks cost what a real one does? Times the whole
`Agent.train_step` of a run's checkpoint on its demonstration replay batches and on synthetic
batches of the same shape (benchmarks/train_iteration.py), alternating, ABBA, on a copy of the run.

    .venv/bin/python benchmarks/real_batch.py RUN [--threads 2] [--rounds 6]

Prints each batch kind's times and their median (the first round left out: warm-up).
"""
import argparse
import statistics
import time

import numpy as np
import torch

from mmdirector.cores import keep_freed_memory
from mmdirector.train.loop import trainer_on_copy
from train_iteration import synthetic_batch


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=6)
    args = ap.parse_args()
    keep_freed_memory()
    torch.set_num_threads(args.threads)
    trainer = trainer_on_copy(args.run)
    rng = np.random.default_rng(0)
    cfg = trainer.wm_cfg
    real = lambda: trainer.replay.sample(cfg.batch_size, trainer.rng, demo_share=1.0)  # noqa: E731
    rays = real()["rays"].shape[-1]
    kinds = {"real": real, "synthetic": lambda: synthetic_batch(cfg, rays, rng)}
    times = {k: [] for k in kinds}
    for i in range(args.rounds):
        for name in (("real", "synthetic") if i % 2 == 0 else ("synthetic", "real")):
            batch = kinds[name]()
            t = time.perf_counter()
            trainer.agent.train_step(batch)
            times[name].append(time.perf_counter() - t)
    print(f"{args.run}: wm.amp={cfg.amp}, beh.starts={trainer.beh_cfg.starts}, {args.threads} threads")
    for name, v in times.items():
        print(f"{name}: {' '.join(f'{x:.3f}' for x in v)} s; median {statistics.median(v[1:]):.3f} s")


if __name__ == "__main__":
    main()
