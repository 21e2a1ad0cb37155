#!/usr/bin/env bash
# Collects the `modified` seed 2 run of this folder (README.md has the training and evaluation commands) into
# runs/ and writes the seed-2 reports (MMDirector, Director and modified) and the paired comparisons.
# Run from the repository root.
set -euo pipefail
source scripts/finalize_common.sh  # M, PY, export_runs, reports, pair, counts, far_arms
F=results/sweep_obase30k_far_s2_mod
A=runs/sweep_obase30k_far_s2_mod
MOD=$F/runs/obstacle_base_modified_s2
if [ -f "$A/obstacle_base_modified_s2/final_eval.json" ]; then  # the training machine: export the run's small files
  export_runs $A $F/runs
fi
# the seed-2 report: MMDirector (../sweep_obase30k_far_s2), Director (../sweep_obase30k_far_s2_director), modified (here)
reports $F /tmp/obfs2m mmd=results/sweep_obase30k_far_s2/runs dir=results/sweep_obase30k_far_s2_director/runs mod=$F/runs
MS2=results/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
DS2=results/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
{
  echo "## MMDirector seed 2 against modified seed 2, final 50 (the same start poses)"
  pair $MS2/final_00030000.npz $MOD/eval_traces/final_*.npz
  echo "## MMDirector seed 2 against modified seed 2, 200 further episodes (the same start poses)"
  pair $MS2/eval_00030000.npz $MOD/eval_traces/eval_*.npz
  echo "## modified seed 2 against Director seed 2, final 50"
  pair $MOD/eval_traces/final_*.npz $DS2/final_*.npz
  echo "## modified seed 2 against Director seed 2, 200 further episodes"
  pair $MOD/eval_traces/eval_*.npz $DS2/eval_*.npz
} > $F/paired.txt
counts $F $MOD/eval_traces/*.npz
far_arms $F $MOD/eval_traces/*.npz
