#!/usr/bin/env bash
# ObstacleBase with probes and far misses, 30000 steps, seeds 0-2 of MMDirector, Director and DreamerV2
# pooled in one report (final 50 per seed: report/; the 200 further episodes per seed: report_eval200/),
# from the run folders committed in the linked results folders (README.md). Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh
R=results
reports $R/obase30k_far_seeds012 /tmp/obase30k_far_seeds012 \
  mmd_s0=$R/sweep_obase30k_far/runs mmd_s1=$R/sweep_obase30k_far2/runs mmd_s2=$R/sweep_obase30k_far_s2/runs \
  dir_s0=$R/sweep_obase30k_far2/director_s0 dir_s1=$R/sweep_obase30k_dir_s1/runs dir_s2=$R/sweep_obase30k_far_s2_director/runs \
  dv2_s0=$R/sweep_obase30k_dv2_s0/runs dv2_s1=$R/sweep_obase30k_dv2_s1/runs dv2_s2=$R/sweep_obase30k_far_s2_dv2/runs
