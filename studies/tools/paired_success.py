"""Paired comparison of two evaluations on the same start poses (the same episode seeds); the
same as `mmdirector analyze paired a=A b=B`.

  python studies/tools/paired_success.py A/eval_traces/eval_00030005.npz B/eval_traces/eval_00030005.npz

Reads two evaluation trace files (`mmdirector eval` writes them; equal episode counts give equal
start poses, and a longer one is cut to the shorter one's first episodes), checks that their episode seeds agree, and prints each success rate, the episodes
where only A or only B succeeded, and the two-sided exact sign test over those (binomial, p = 1/2).
"""
from _args import arguments
import json

import numpy as np

from mmdirector.config import ConfigError
from mmdirector.experiments.analyses import paired, sign_test  # noqa: F401 (sign_test: the scripts' import)


def main(path_a, path_b):
    try:
        out = paired(dict(np.load(path_a)), dict(np.load(path_b)), (path_a, path_b))
    except ConfigError as e:
        raise SystemExit(str(e)) from None
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main(*arguments(__doc__, 2, 2))
