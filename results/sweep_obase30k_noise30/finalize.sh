#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase seed 1 run on demos with arm noise (README.md has the commands) into
# runs/ and writes its report, the paired comparisons with seed 1 on the default demos (the same start poses),
# the failure counts, the first-arm distances and, once evaluated on 200 episodes, the near misses with the
# steps left; the demos' arm actions where the demo folders are (the training machine). Run from the
# repository root; rerun once more of it has finished.
set -euo pipefail
source scripts/finalize_common.sh
F=results/sweep_obase30k_noise30
A=runs/sweep_obase30k_noise30
u=$F/runs/obstacle_base_mmdirector_s1/eval_traces
p=results/sweep_obase30k_far2/runs/obstacle_base_mmdirector_s1/eval_traces  # seed 1, default demos
export_if $A/obstacle_base_mmdirector_s1/final_eval.json $A $F/runs
ev=$(ls $u/eval_*.npz 2>/dev/null | head -1 || true)  # the 200 further episodes, once evaluated
report_one $F /tmp/noise30 noise30 $F/runs "$ev"
{
  paired "MMDirector seed 1, default demos against demos with arm noise (here), final 50 (the same start poses)" \
    $p/final_00030000.npz $u/final_00030000.npz
  if [ -n "$ev" ]; then
    paired "the same, 200 further episodes (the same start poses)" $p/eval_00030000.npz "$ev"
  fi
} > $F/paired.txt
counts $F $u/*.npz
"$PY" scripts/first_arm_distance.py $u/final_00030000.npz $ev $p/final_00030000.npz $p/eval_00030000.npz 2>&1 \
  | grep -v "argv\[0\]" > $F/first_arm_distance.txt
if [ -n "$ev" ]; then near_misses $F "$ev" $p/eval_00030000.npz; fi
if [ -d data/demos/obase_noise30 ] && [ -d data/demos/obase_default ]; then
  "$PY" scripts/demo_stats.py --handover data/demos/obase_default data/demos/obase_noise30 > $F/demo_handover.txt
fi
