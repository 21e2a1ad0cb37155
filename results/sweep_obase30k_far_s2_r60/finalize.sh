#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with demos that hand over at 0.45-0.60 m (README.md has the commands)
# into runs/ and writes its reports, the paired comparisons with MMDirector (demos to 0.70 m) and Director
# seed 2, the failure counts, the first-arm distances and the near misses. Run from the repository root.
set -euo pipefail
source scripts/finalize_common.sh
seed2_variant results/sweep_obase30k_far_s2_r60 runs/sweep_obase30k_far_s2_r60 r60 \
  "demos to 0.70 m against 0.60 m (here)" "demos to 0.70 m"
