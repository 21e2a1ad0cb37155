#!/usr/bin/env bash
# Collects the Director ObstacleBase seed 1 run (README.md has the commands) into runs/ and writes its reports,
# the paired comparison with MMDirector seed 1 (the same start poses), the failure counts, the far arm
# selections, the first-arm distances and, once evaluated, the near misses. Run from the repository root;
# rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
variant studies/sweep_obase30k_dir_s1 runs/sweep_obase30k_dir_s1 director "Director seed 1 (here)" "MMDirector" 1
