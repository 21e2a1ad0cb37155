#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase runs with the selector's base value bootstrapped
# (beh.selector_discount=0.9; README.md has the commands; seeds 0 and 2 in one sweep folder) into runs/
# (the finished ones) and writes their reports, the paired comparisons with the same seed on the default
# demos (the paper's one-step selector) and with Director of that seed (the same start poses), the failure
# counts, the far arm selections, the first-arm distances and, once evaluated on 200 episodes, the near
# misses. Run from the repository root; rerun once more of it has finished.
set -euo pipefail
source scripts/finalize_common.sh
F=results/sweep_obase30k_sd90
A=runs/sweep_obase30k_sd90
if [ -f $A/obstacle_base_mmdirector_s0/final_eval.json ]; then
  export_runs $A $F/runs
  for r in $F/runs/obstacle_base_*; do [ -f $r/final_eval.json ] || rm -rf $r; done  # still training
fi
[ -d $F/runs ] || { echo "$F: no finished run yet"; exit 0; }
ev=$(ls $F/runs/obstacle_base_mmdirector_s*/eval_traces/eval_*.npz 2>/dev/null | head -1 || true)
report_one $F /tmp/sd90 sd90 $F/runs "$ev"
pair_seeds "$F/runs/obstacle_base_mmdirector_s{s}/eval_traces" "selector_discount 0.9 (here)" \
  --baseline "" "the paper's one-step selector (selector_discount 0)" 0 2 > $F/paired.txt
counts $F "${traces[@]}" "${others[@]}"
far_arms $F "${traces[@]}" "${others[@]}"
"$PY" scripts/first_arm_distance.py "${traces[@]}" "${others[@]}" 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
if [ ${#evals[@]} -gt 0 ]; then near_misses $F "${evals[@]}" "${default_evals[@]}"; fi
