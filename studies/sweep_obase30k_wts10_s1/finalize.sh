#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase seed 1 run with the worker's task critic ten times its goal critic
# (beh.worker_task_scale=10; README.md has the commands) into runs/ and writes its reports, the paired
# comparisons with MMDirector seed 1 at the default scale (1) and with Director seed 1 (the same start
# poses), the failure counts, the far arm selections, the first-arm distances and, once evaluated on 200
# episodes, the near misses (studies/tools/finalize_common.sh's variant). Run from the repository root; rerun
# once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
variant studies/sweep_obase30k_wts10_s1 runs/sweep_obase30k_wts10_s1 mmdirector "worker task critic x10 (here)" \
  "MMDirector (worker task critic x1)" 1
