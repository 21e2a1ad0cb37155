"""The paper's failure breakdown (mmdirector.experiments.metrics.failure_kind) for any traces file,
e.g. one 200-episode evaluation that `mmdirector eval` writes (`mmdirector report
evaluation=eval` gives the same counts pooled per agent).

  python scripts/failure_counts.py RUN_DIR/eval_traces/eval_00030020.npz [...]
"""
import collections
import sys

import numpy as np

from mmdirector.experiments.metrics import failure_kind
from mmdirector.experiments.runs import episodes


def counts(path: str) -> dict:
    with np.load(path) as f:
        eps = episodes(dict(f))
    kinds = collections.Counter(failure_kind(e) for e in eps if not e["success"])
    return {"episodes": len(eps), "successes": sum(e["success"] for e in eps), **kinds}


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(p, counts(p))
