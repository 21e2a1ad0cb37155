#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase seed 0 run on the arm-noise demos with the worker's task critic off
# (beh.worker_task_scale=0; README.md has the commands) into runs/ and writes its reports, the paired
# comparisons with the same seed and demos with the critic on (../sweep_obase30k_noise30) and with Director
# seed 0 (the same start poses), the failure counts with the held base and arm, the far arm selections, the
# first-arm distances and, once evaluated on 200 episodes, the near misses and the held-arm replays. Run
# from the repository root; rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
F=studies/sweep_obase30k_noise30_wts0
A=runs/sweep_obase30k_noise30_wts0
u=$F/runs/obstacle_base_mmdirector_s0/eval_traces
export_if $A/obstacle_base_mmdirector_s0/final_eval.json $A $F/runs
ev=$(ls $u/eval_*.npz 2>/dev/null | head -1 || true)  # the 200 further episodes, once evaluated
report_one $F /tmp/wts0 wts0 $F/runs "$ev"
pair_seeds "$F/runs/obstacle_base_mmdirector_s{s}/eval_traces" "arm-noise demos, worker task critic off (0, here)" \
  --baseline "studies/sweep_obase30k_noise30/runs/obstacle_base_mmdirector_s{s}/eval_traces" \
  "arm-noise demos, worker task critic on (1)" 0 > $F/paired.txt
counts $F "${traces[@]}" "${others[@]}"
far_arms $F "${traces[@]}"
"$PY" scripts/first_arm_distance.py "${traces[@]}" "${others[@]}" 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
if [ -n "$ev" ]; then
  near_misses $F "$ev"
  s0=$A/obstacle_base_mmdirector_s0  # the run folder (the training machine): does this worker still hold the arm?
  if [ -d $s0 ]; then
    "$PY" studies/tools/held_arm.py $s0 $s0/eval_traces/eval_00030000.npz 2>&1 | grep -v "argv\[0\]\|pybullet build\|^train: resumed" > $F/held_arm.txt
  fi
fi
