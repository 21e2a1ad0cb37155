#!/usr/bin/env bash
# Collects the DreamerV2 ObstacleBase seed 0 run (README.md has the commands) into runs/ and writes its reports,
# the paired comparisons with MMDirector and Director seed 0 (the same start poses), the failure counts, the far
# arm selections, the first-arm distances and the near misses. Run from the repository root; rerun once more of
# it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
variant studies/sweep_obase30k_dv2_s0 runs/sweep_obase30k_dv2_s0 dreamerv2 "DreamerV2 seed 0 (here)" "MMDirector" 0
