#!/usr/bin/env bash
# Collects the MMDirector and Director seed 2 runs of this folder (README.md has the commands: the
# 30000-step runs continued to 45000 steps) into runs/, DreamerV2's (continued later in its own sweep
# folder) into runs_dv2/, and writes the report, the paired comparisons, the failure counts and the
# first-arm distances and the near misses. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_runs, reports, paired, counts, far_arms, near_misses
F=studies/sweep_obase45k_far_s2
A=runs/sweep_obase45k_far_s2
MS=$F/runs/obstacle_base_mmdirector_s2/eval_traces
DS=$F/runs/obstacle_base_director_s2/eval_traces
VS=$F/runs_dv2/obstacle_base_dreamerv2_s2/eval_traces
if grep -qs '"env_steps": 45000' $A/obstacle_base_mmdirector_s2/final_eval.json; then  # the training machine
  export_runs $A $F/runs
fi
if grep -qs '"env_steps": 45000' runs/sweep_obase45k_far_s2_dv2/obstacle_base_dreamerv2_s2/final_eval.json; then
  export_runs runs/sweep_obase45k_far_s2_dv2 $F/runs_dv2
fi
reports $F /tmp/obfs45 s2=$F/runs dv2=$F/runs_dv2
V30=studies/sweep_obase30k_far_s2_dv2/runs/obstacle_base_dreamerv2_s2/eval_traces
M30=studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
D30=studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
{
  paired "MMDirector against Director at 45000 steps, final 50 (the same start poses)" $MS/final_00045000.npz $DS/final_00045000.npz
  paired "MMDirector against Director at 45000 steps, 200 further episodes (the same start poses)" $MS/eval_00045000.npz $DS/eval_00045000.npz
  paired "MMDirector at 30000 against 45000 steps, final 50 (the final evaluation's start poses do not change with the steps)" $M30/final_00030000.npz $MS/final_00045000.npz
  paired "Director at 30000 against 45000 steps, final 50" $D30/final_00030000.npz $DS/final_00045000.npz
  paired "MMDirector against DreamerV2 at 45000 steps, final 50" $MS/final_00045000.npz $VS/final_00045000.npz
  paired "MMDirector against DreamerV2 at 45000 steps, 200 further episodes" $MS/eval_00045000.npz $VS/eval_00045000.npz
  paired "DreamerV2 at 30000 against 45000 steps, final 50" $V30/final_00030000.npz $VS/final_00045000.npz
} > $F/paired.txt
counts $F $MS/{final,eval}_00045000.npz $DS/{final,eval}_00045000.npz $VS/{final,eval}_00045000.npz
far_arms $F $MS/{final,eval}_00045000.npz $DS/{final,eval}_00045000.npz $VS/{final,eval}_00045000.npz
"$PY" scripts/first_arm_distance.py $MS/eval_00045000.npz $DS/eval_00045000.npz $VS/eval_00045000.npz 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
near_misses $F $MS/eval_00045000.npz $DS/eval_00045000.npz $VS/eval_00045000.npz
