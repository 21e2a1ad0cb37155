"""Means of logged training metrics over the last steps of each run: e.g. the worker's goal and
task returns, which its critics weigh (beh.goal_scale, beh.worker_task_scale).

  python studies/tools/metric_means.py [--last=10000] RUN_DIR [RUN_DIR ...]  (default keys: the worker's returns)
  python studies/tools/metric_means.py --keys=train/worker/goal_return,train/worker/task_return RUN_DIR

Reads each run's metrics.jsonl; a row counts when it holds every key and its env step is within
--last of the run's last such row. Prints per run the rows used, their step range and each mean.
"""
from _args import arguments, bad_input_exits, integer
import json
import os

from mmdirector.config import ConfigError

WORKER_RETURNS = ("train/worker/goal_return", "train/worker/task_return", "train/worker/collision_return")


def means(run: str, keys=WORKER_RETURNS, last: int = 10000) -> dict:
    path = os.path.join(run, "metrics.jsonl")
    if not os.path.isfile(path):
        raise ConfigError(f"{path}: no such file (not a run folder)")
    with open(path) as f:
        rows = [r for r in map(json.loads, filter(str.strip, f)) if all(k in r for k in keys)]
    if not rows:
        raise ConfigError(f"{path}: no row holds all of {', '.join(keys)}")
    end = rows[-1]["step"]
    rows = [r for r in rows if r["step"] > end - last]
    return {"rows": len(rows), "steps": (rows[0]["step"], end),
            **{k: sum(r[k] for r in rows) / len(rows) for k in keys}}


if __name__ == "__main__":
    args = arguments(__doc__, 1, flags=("--last=", "--keys="))
    opts = dict(a[2:].split("=", 1) for a in args if a.startswith("--"))
    keys = tuple(opts["keys"].split(",")) if "keys" in opts else WORKER_RETURNS
    last = integer(opts.get("last", "10000"), "--last")
    with bad_input_exits():
        for run in (a for a in args if not a.startswith("--")):
            m = means(run, keys, last)
            print(f"{run}: {m['rows']} rows, env steps {m['steps'][0]}-{m['steps'][1]}: "
                  + ", ".join(f"{k} {m[k]:.2f}" for k in keys))
