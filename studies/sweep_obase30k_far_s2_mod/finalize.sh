#!/usr/bin/env bash
# Collects the `modified` seed 2 run of this folder (README.md has the training and evaluation commands) into
# runs/ and writes the seed-2 reports (MMDirector, Director and modified) and the paired comparisons.
# Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_if, reports, paired, counts, far_arms
F=studies/sweep_obase30k_far_s2_mod
A=runs/sweep_obase30k_far_s2_mod
MOD=$F/runs/obstacle_base_modified_s2
export_if $A/obstacle_base_modified_s2/final_eval.json $A $F/runs  # the training machine: export the run\'s small files
# the seed-2 report: MMDirector (../sweep_obase30k_far_s2), Director (../sweep_obase30k_far_s2_director), modified (here)
reports $F /tmp/obfs2m mmd=studies/sweep_obase30k_far_s2/runs dir=studies/sweep_obase30k_far_s2_director/runs mod=$F/runs
MS2=studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
DS2=studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
{
  paired "MMDirector seed 2 against modified seed 2, final 50 (the same start poses)" $MS2/final_00030000.npz $MOD/eval_traces/final_*.npz
  paired "MMDirector seed 2 against modified seed 2, 200 further episodes (the same start poses)" $MS2/eval_00030000.npz $MOD/eval_traces/eval_*.npz
  paired "modified seed 2 against Director seed 2, final 50" $MOD/eval_traces/final_*.npz $DS2/final_*.npz
  paired "modified seed 2 against Director seed 2, 200 further episodes" $MOD/eval_traces/eval_*.npz $DS2/eval_*.npz
} > $F/paired.txt
counts $F $MOD/eval_traces/*.npz
far_arms $F $MOD/eval_traces/*.npz
