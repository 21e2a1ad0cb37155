#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with demos that hand over up to 0.775 m (README.md has the commands)
# into runs/ and writes its reports, the paired comparisons with MMDirector (demos to 0.70 m) and Director
# seed 2, the failure counts and the first-arm distances. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh
seed2_variant studies/sweep_obase30k_far_s2_r78 runs/sweep_obase30k_far_s2_r78 r78 \
  "demos to 0.70 m against 0.775 m (here)" "demos to 0.70 m"
