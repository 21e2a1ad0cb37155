"""Environment steps per second of a run between given steps, from its metrics.jsonl.

  python studies/tools/steps_per_second.py RUN/metrics.jsonl 935 3145 20060

Each logged row carries the environment step and the wall time; between two consecutive
boundaries (e.g. where a run was resumed with other threads) this prints the steps over the
seconds of the first and last row logged in that span (periodic evaluations included).
"""
from _args import arguments, integer
import json


def main(path: str, bounds: list) -> None:
    with open(path) as f:
        rows = [(r["step"], r["time"]) for r in map(json.loads, f) if r["step"] > 0]
    for lo, hi in zip(bounds, bounds[1:]):
        span = [r for r in rows if lo < r[0] <= hi]
        if len(span) < 2:
            print(f"{lo}-{hi}: fewer than two rows")
            continue
        (s0, t0), (s1, t1) = span[0], span[-1]
        print(f"{lo}-{hi}: {(s1 - s0) / (t1 - t0):.2f} steps/s (rows at steps {s0}..{s1})")


if __name__ == "__main__":
    args = arguments(__doc__, 3)
    main(args[0], [integer(b, "step") for b in args[1:]])
