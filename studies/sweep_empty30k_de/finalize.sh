#!/usr/bin/env bash
# Collects the DE run of this folder (README.md has the training and evaluation commands) into runs/ and writes
# the reports (MMDirector, Director, DreamerV2 seed 0 of ../sweep_empty30k_v2 with DE and DG seed 0) and the
# paired comparisons with MMDirector. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_runs, pair, counts, far_arms
F=studies/sweep_empty30k_de
A=runs/sweep_empty30k_de
DE=$F/runs/empty_de_s0
if [ -f "$A/empty_de_s0/final_eval.json" ]; then  # the training machine: export the run's small files
  export_runs $A $F/runs
fi
rm -rf /tmp/de_all && mkdir -p /tmp/de_all && cp -r studies/sweep_empty30k_v2/runs/empty_* /tmp/de_all/ \
  && cp -r $DE studies/sweep_empty30k_demouse/runs/empty_dg_s0 /tmp/de_all/
$M report dir=/tmp/de_all out=$F/report >/dev/null
$M report dir=/tmp/de_all out=$F/report_eval200 evaluation=eval >/dev/null
rm -rf /tmp/de_all
MM=studies/sweep_empty30k_v2/runs/empty_mmdirector_s0/eval_traces
{
  echo "## MMDirector seed 0 against DE seed 0, final 50 (the same start poses)"
  pair $MM/final_00030020.npz $DE/eval_traces/final_*.npz
  echo "## MMDirector seed 0 against DE seed 0, 200 further episodes (the same start poses)"
  pair $MM/eval_00030020.npz $DE/eval_traces/eval_*.npz
} > $F/paired.txt
counts $F $DE/eval_traces/*.npz
far_arms $F $DE/eval_traces/*.npz
