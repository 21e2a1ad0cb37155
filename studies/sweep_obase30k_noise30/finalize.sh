#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase runs on demos with arm noise (README.md has the commands; seeds 1, 0
# and 2 in one sweep folder) into runs/ (the finished ones) and writes the reports beside Director seeds 0
# and 2, the paired comparisons with the same seed on the default demos and with Director seeds 0 and 2 (the
# same start poses), the failure counts, the far arm selections, the first-arm distances and, once
# evaluated on 200 episodes, the near misses with the steps left; the demos' arm actions where the demo
# folders are (the training machine). Run from the repository root; rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
F=studies/sweep_obase30k_noise30
A=runs/sweep_obase30k_noise30
DIR0=${DIRECTOR_TRACES[0]%/*/*}
if [ -f $A/obstacle_base_mmdirector_s1/final_eval.json ]; then
  export_runs $A $F/runs
  for r in $F/runs/obstacle_base_*; do [ -f $r/final_eval.json ] || rm -rf $r; done  # still training
fi
reports $F /tmp/noise30 noise30=$F/runs director_s0=$DIR0 director_s2=studies/sweep_obase30k_far_s2_director/runs
pair_seeds "$F/runs/obstacle_base_mmdirector_s{s}/eval_traces" "demos with arm noise" 1 0 2 > $F/paired.txt
sw=$F/runs/obstacle_base_mmdirector_s0/eval_traces/sampled_worker_00030000.npz  # seed 0, `sample=worker`
if [ -f $sw ]; then
  paired "seed 0 on demos with arm noise: greedy against the worker sampled, 200 further episodes" ${sw%/*}/eval_00030000.npz $sw >> $F/paired.txt
fi
counts $F "${traces[@]}" $(ls $sw 2>/dev/null || true)
far_arms $F "${traces[@]}" "${others[@]}"
"$PY" scripts/first_arm_distance.py "${traces[@]}" "${others[@]}" 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
if [ ${#evals[@]} -gt 0 ]; then near_misses $F "${evals[@]}" "${default_evals[@]}"; fi
if [ -d data/demos/obase_noise30 ] && [ -d data/demos/obase_default ]; then
  "$PY" scripts/demo_stats.py --handover data/demos/obase_default data/demos/obase_noise30 > $F/demo_handover.txt
fi
s0=$A/obstacle_base_mmdirector_s0  # the run folder (the training machine): why seed 0 holds the arm
if [ -f $s0/eval_traces/eval_00030000.npz ]; then
  "$PY" studies/tools/held_arm.py $s0 $s0/eval_traces/eval_00030000.npz 2>&1 | grep -v "argv\[0\]\|pybullet build\|^train: resumed" > $F/held_arm.txt
fi
