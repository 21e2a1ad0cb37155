#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase seed 0 run with beh.arm_explore=6 (README.md has the commands) into
# runs/ and writes its reports, the paired comparisons with MMDirector seed 0 without it and with Director
# seed 0 (the same start poses), the failure counts, the far arm selections, the first-arm distances and,
# once evaluated, the near misses. Run from the repository root; rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
variant studies/sweep_obase30k_ae6 runs/sweep_obase30k_ae6 mmdirector "arm_explore 6 (here)" "arm_explore 0" 0
