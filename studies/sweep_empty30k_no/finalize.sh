#!/usr/bin/env bash
# Collects the `no` run of this folder (README.md has the training and evaluation commands) into runs/ and
# writes the reports (MMDirector, Director, DreamerV2 seed 0 of ../sweep_empty30k_v2 with DE, DG and NO seed 0)
# and the paired comparisons with MMDirector and DE. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_if, paired, counts, far_arms
F=studies/sweep_empty30k_no
A=runs/sweep_empty30k_no
NO=$F/runs/empty_no_s0/eval_traces
export_if $A/empty_no_s0/final_eval.json $A $F/runs
rm -rf /tmp/no_all && mkdir -p /tmp/no_all && cp -r studies/sweep_empty30k_v2/runs/empty_* /tmp/no_all/ \
  && cp -r $F/runs/empty_no_s0 studies/sweep_empty30k_de/runs/empty_de_s0 studies/sweep_empty30k_demouse/runs/empty_dg_s0 /tmp/no_all/
EVAL=$(ls $NO/eval_*.npz 2>/dev/null | head -1 || true)  # the 200 further episodes, once evaluated
"$M" report dir=/tmp/no_all out=$F/report >/dev/null
if [ -n "$EVAL" ]; then "$M" report dir=/tmp/no_all out=$F/report_eval200 evaluation=eval >/dev/null; fi
rm -rf /tmp/no_all
MM=studies/sweep_empty30k_v2/runs/empty_mmdirector_s0/eval_traces
DE=studies/sweep_empty30k_de/runs/empty_de_s0/eval_traces
{
  paired "MMDirector seed 0 against NO seed 0, final 50 (the same start poses)" $MM/final_00030020.npz $NO/final_*.npz
  paired "DE seed 0 against NO seed 0, final 50" $DE/final_*.npz $NO/final_*.npz
  if [ -n "$EVAL" ]; then
    paired "MMDirector seed 0 against NO seed 0, 200 further episodes (the same start poses)" $MM/eval_00030020.npz $EVAL
    paired "DE seed 0 against NO seed 0, 200 further episodes" $DE/eval_*.npz $EVAL
  fi
} > $F/paired.txt
counts $F $NO/*.npz
far_arms $F $NO/*.npz
