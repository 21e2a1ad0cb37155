#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with beh.reward_arm_unreachable=-2 of this folder (README.md has the
# commands) into runs/ and writes its reports, the paired comparisons with MMDirector and Director seed 2 at the
# paper's reward table, the failure counts and the first-arm distances. Run from the repository root.
set -euo pipefail
source scripts/finalize_common.sh  # M, PY, export_runs, reports, pair, counts, far_arms
F=results/sweep_obase30k_far_s2_u2
A=runs/sweep_obase30k_far_s2_u2
U=$F/runs/obstacle_base_mmdirector_s2/eval_traces
if [ -f "$A/obstacle_base_mmdirector_s2/final_eval.json" ]; then  # the training machine: export the run's small files
  export_runs $A $F/runs
fi
EVAL=$(ls $U/eval_*.npz 2>/dev/null | head -1 || true)  # the 200 further episodes, once evaluated
if [ -n "$EVAL" ]; then
  reports $F /tmp/obfs2u u2=$F/runs  # this run alone: the report pools runs of one agent as seeds
else  # the final evaluation's report only
  rm -rf /tmp/obfs2u && mkdir -p /tmp/obfs2u && cp -r $F/runs /tmp/obfs2u/u2
  "$M" report dir=/tmp/obfs2u out=$F/report >/dev/null && rm -rf /tmp/obfs2u
fi
P=results/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
D=results/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
{
  echo "## MMDirector seed 2, reward table 2 / -1 / 0 (paper) against 2 / -2 / 0 (here), final 50 (the same start poses)"
  pair $P/final_00030000.npz $U/final_*.npz
  echo "## Director seed 2 against this run, final 50"
  pair $D/final_00030000.npz $U/final_*.npz
  if [ -n "$EVAL" ]; then
    echo "## MMDirector seed 2 (paper's table) against this run, 200 further episodes (the same start poses)"
    pair $P/eval_00030000.npz $EVAL
    echo "## Director seed 2 against this run, 200 further episodes"
    pair $D/eval_00030000.npz $EVAL
  fi
} > $F/paired.txt
counts $F $U/*.npz
far_arms $F $U/final_*.npz $EVAL
"$PY" scripts/first_arm_distance.py $U/final_*.npz $EVAL $P/final_00030000.npz $P/eval_00030000.npz 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
