#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with beh.reward_arm_unreachable=-2 of this folder (README.md has the
# commands) into runs/ and writes its reports, the paired comparisons with MMDirector and Director seed 2 at the
# paper's reward table, the failure counts and the first-arm distances. Run from the repository root.
set -euo pipefail
source scripts/finalize_common.sh  # M, PY, export_if, report_one, paired, counts, far_arms
F=results/sweep_obase30k_far_s2_u2
A=runs/sweep_obase30k_far_s2_u2
U=$F/runs/obstacle_base_mmdirector_s2/eval_traces
export_if $A/obstacle_base_mmdirector_s2/final_eval.json $A $F/runs
EVAL=$(ls $U/eval_*.npz 2>/dev/null | head -1 || true)  # the 200 further episodes, once evaluated
report_one $F /tmp/obfs2u u2 $F/runs "$EVAL"  # this run alone: a report pools the runs of one agent as seeds
P=results/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
D=results/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
{
  paired "MMDirector seed 2, reward table 2 / -1 / 0 (paper) against 2 / -2 / 0 (here), final 50 (the same start poses)" \
    $P/final_00030000.npz $U/final_*.npz
  paired "Director seed 2 against this run, final 50" $D/final_00030000.npz $U/final_*.npz
  if [ -n "$EVAL" ]; then
    paired "MMDirector seed 2 (paper's table) against this run, 200 further episodes (the same start poses)" \
      $P/eval_00030000.npz $EVAL
    paired "Director seed 2 against this run, 200 further episodes" $D/eval_00030000.npz $EVAL
  fi
} > $F/paired.txt
counts $F $U/*.npz
far_arms $F $U/final_*.npz $EVAL
"$PY" scripts/first_arm_distance.py $U/final_*.npz $EVAL $P/final_00030000.npz $P/eval_00030000.npz 2>&1 \
  | grep -v "argv\[0\]" > $F/first_arm_distance.txt
