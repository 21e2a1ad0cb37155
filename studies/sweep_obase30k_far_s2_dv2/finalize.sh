#!/usr/bin/env bash
# Collects the DreamerV2 seed 2 run of this folder (README.md has the training and evaluation commands) into
# runs/ and writes the seed-2 reports (MMDirector, Director, modified and DreamerV2) and the paired comparisons.
# Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_if, reports, paired, counts, far_arms
F=studies/sweep_obase30k_far_s2_dv2
A=runs/sweep_obase30k_far_s2_dv2
DV2=$F/runs/obstacle_base_dreamerv2_s2
export_if $A/obstacle_base_dreamerv2_s2/final_eval.json $A $F/runs  # the training machine: export the run\'s small files
# the seed-2 report: MMDirector (../sweep_obase30k_far_s2), Director (../sweep_obase30k_far_s2_director),
# modified (../sweep_obase30k_far_s2_mod), DreamerV2 (here)
reports $F /tmp/obfs2v mmd=studies/sweep_obase30k_far_s2/runs dir=studies/sweep_obase30k_far_s2_director/runs \
  mod=studies/sweep_obase30k_far_s2_mod/runs dv2=$F/runs
MS2=studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
DS2=studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
{
  paired "MMDirector seed 2 against DreamerV2 seed 2, final 50 (the same start poses)" $MS2/final_00030000.npz $DV2/eval_traces/final_*.npz
  paired "MMDirector seed 2 against DreamerV2 seed 2, 200 further episodes (the same start poses)" $MS2/eval_00030000.npz $DV2/eval_traces/eval_*.npz
  paired "DreamerV2 seed 2 against Director seed 2, final 50" $DV2/eval_traces/final_*.npz $DS2/final_*.npz
  paired "DreamerV2 seed 2 against Director seed 2, 200 further episodes" $DV2/eval_traces/eval_*.npz $DS2/eval_*.npz
} > $F/paired.txt
counts $F $DV2/eval_traces/*.npz
far_arms $F $DV2/eval_traces/*.npz
