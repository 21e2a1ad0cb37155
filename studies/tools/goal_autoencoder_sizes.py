"""Goal autoencoder size and KL weight, measured offline on a trained run's world model: fresh
autoencoders are trained on the posterior deter states of the first 80 demos and tested on the
others (relative reconstruction error = squared error of the decoded most likely code over the
test states' variance; lower is better). The run's own autoencoder is measured on the same states.

  python studies/tools/goal_autoencoder_sizes.py RUN_DIR [updates]      e.g. runs/empty_mmdirector_cpu_assisted_s0 2000

Nothing in RUN_DIR changes (a temporary copy is loaded).
"""
from _args import arguments, integer
import time

import torch

from mmdirector.behavior.goal_autoencoder import GoalAutoencoder
from mmdirector.train.loop import trainer_on_copy

SETTINGS = ((256, 2, 1.0), (256, 2, 0.1), (512, 4, 1.0), (512, 4, 0.1), (512, 4, 0.01))  # units, layers, KL weight


def fit(train: torch.Tensor, units: int, layers: int, kl_scale: float, updates: int, groups=8, classes=8,
        batch=256, seed=0, lr=1e-4) -> tuple:
    """A fresh autoencoder after `updates` Adam steps on random batches of train -> (ae, last metrics)."""
    torch.manual_seed(seed)
    ae = GoalAutoencoder(train.shape[1], groups, classes, units, layers, lr, kl_scale)
    metrics = {}
    for _ in range(updates):
        metrics = ae.update(train[torch.randint(len(train), (batch,))])
    return ae, metrics


def main(src, updates=2000):
    torch.set_num_threads(1)
    tr = trainer_on_copy(src)
    with torch.no_grad():
        deters = [p["deter"].float() for p in tr.agent.wm.observe_episodes(tr.demos)]
    train, test = torch.cat(deters[:80]), torch.cat(deters[80:])
    print(f"{src}: {len(train)} train / {len(test)} test states; the run's own goal autoencoder: "
          f"{tr.agent.beh.goal_ae.relative_error(test):.3f}")
    for units, layers, beta in SETTINGS:
        t = time.time()
        ae, m = fit(train, units, layers, beta, updates)
        print(f"{layers} x {units}, KL weight {beta}: relative error {ae.relative_error(test):.3f}, "
              f"KL {m['goal_kl']:.1f} nats ({time.time() - t:.0f} s)", flush=True)


if __name__ == "__main__":
    args = arguments(__doc__, 1, 2)
    main(args[0], integer(args[1], "updates") if len(args) > 1 else 2000)
