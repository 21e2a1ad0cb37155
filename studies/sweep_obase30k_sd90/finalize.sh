#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase runs with the selector's base value bootstrapped
# (beh.selector_discount=0.9; README.md has the commands; seeds 0 and 2 in one sweep folder) into runs/
# (the finished ones) and writes their reports, the paired comparisons with the same seed on the default
# demos (the paper's one-step selector) and with Director of that seed (the same start poses), the failure
# counts, the far arm selections, the first-arm distances and, once evaluated on 200 episodes, the near
# misses (studies/tools/finalize_common.sh's variant). Run from the repository root; rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
variant studies/sweep_obase30k_sd90 runs/sweep_obase30k_sd90 mmdirector "selector_discount 0.9 (here)" \
  "the paper's one-step selector (selector_discount 0)" 0 2
