#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with beh.reward_arm_unreachable=-2 of this folder (README.md has the
# commands) into runs/ and writes its reports, the paired comparisons with MMDirector and Director seed 2 at the
# paper's reward table, the failure counts and the first-arm distances. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh
seed2_variant studies/sweep_obase30k_far_s2_u2 runs/sweep_obase30k_far_s2_u2 u2 \
  "reward table 2 / -1 / 0 (paper) against 2 / -2 / 0 (here)" "paper's table"
