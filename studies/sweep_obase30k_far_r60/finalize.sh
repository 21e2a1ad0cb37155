#!/usr/bin/env bash
# Collects MMDirector seeds 0 and 1 with demos that hand over at 0.45-0.60 m (README.md has the commands)
# into runs_s0/ and runs_s1/ (those that finished) and writes the reports over the nearer demos' seeds
# (seed 2 from ../sweep_obase30k_far_s2_r60) beside Director seeds 0 and 2, the paired comparisons with
# the same seed's run on the default demos (0.45-0.70 m) and with Director seed 0, the failure counts, the
# first-arm distances and yaw errors and, once evaluated on 200 episodes, the near misses. Run from the
# repository root; rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
F=studies/sweep_obase30k_far_r60
DIR0=${DIRECTOR_TRACES[0]%/*/*}
export_if runs/sweep_obase30k_far_r60_s0/obstacle_base_mmdirector_s0/final_eval.json runs/sweep_obase30k_far_r60_s0 $F/runs_s0
export_if runs/sweep_obase30k_far_r60/obstacle_base_mmdirector_s1/final_eval.json runs/sweep_obase30k_far_r60 $F/runs_s1
folders=(r60_s2=studies/sweep_obase30k_far_s2_r60/runs director_s0=$DIR0 director_s2=studies/sweep_obase30k_far_s2_director/runs)
for s in 0 1; do if [ -d $F/runs_s$s ]; then folders+=(r60_s$s=$F/runs_s$s); fi; done
reports $F /tmp/obase_r60 "${folders[@]}"
pair_seeds "$F/runs_s{s}/obstacle_base_mmdirector_s{s}/eval_traces" "the nearer demos" 0 1 > $F/paired.txt
counts $F "${traces[@]}"
far_arms $F "${traces[@]}"
"$PY" scripts/first_arm_distance.py --yaw "${traces[@]}" "${others[@]}" 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
if [ ${#evals[@]} -gt 0 ]; then near_misses $F "${evals[@]}"; fi
