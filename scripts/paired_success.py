"""Paired comparison of two evaluations on the same start poses (the same episode seeds).

  python scripts/paired_success.py A/eval_traces/eval_00030005.npz B/eval_traces/eval_00030005.npz

Reads two evaluation trace files (`mmdirector eval` writes them; equal episode counts give equal
start poses, and a longer one is cut to the shorter one's first episodes), checks that their episode seeds agree, and prints each success rate, the episodes
where only A or only B succeeded, and the two-sided exact sign test over those (binomial, p = 1/2).
"""
from _args import arguments
import json
from math import comb

import numpy as np


def sign_test(a_only: int, b_only: int) -> float:
    """Two-sided exact binomial sign test: the chance of a split at least this uneven."""
    n, k = a_only + b_only, min(a_only, b_only)
    if n == 0:
        return 1.0
    return min(1.0, 2 * sum(comb(n, i) for i in range(k + 1)) / 2 ** n)


def main(path_a, path_b):
    a, b = np.load(path_a), np.load(path_b)
    # a longer evaluation of the same run is cut to the shorter one's episodes: `mmdirector eval`
    # draws its first N start poses alike whatever the episode count
    n = min(a["seed"].size, b["seed"].size)
    if (a["seed"][:n] != b["seed"][:n]).any():
        raise SystemExit(f"{path_a} and {path_b}: the episode seeds differ; not the same start poses")
    sa, sb = a["success"][:n].astype(bool), b["success"][:n].astype(bool)
    out = {"episodes": int(sa.size), "success_a": float(sa.mean()), "success_b": float(sb.mean()),
           "a_only": int((sa & ~sb).sum()), "b_only": int((sb & ~sa).sum())}
    out["sign_test_p"] = round(sign_test(out["a_only"], out["b_only"]), 4)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main(*arguments(__doc__, 2, 2))
