#!/usr/bin/env bash
# Collects the Director seed 2 run of this folder (README.md has the training and evaluation commands) into runs/
# and writes the reports (MMDirector seeds 0, 1, 2 with Director seeds 0 and 2) and the paired comparisons.
# Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_if, reports, paired, counts, far_arms
F=studies/sweep_obase30k_far_s2_director
A=runs/sweep_obase30k_far_s2b
DS2=$F/runs/obstacle_base_director_s2
export_if $A/obstacle_base_director_s2/final_eval.json $A $F/runs  # the training machine: export the run\'s small files
# the report: MMDirector with probes + far misses, seeds 0 (../sweep_obase30k_far), 1 (../sweep_obase30k_far2),
# 2 (../sweep_obase30k_far_s2), Director seeds 0 (../sweep_obase30k_far2) and 2 (here)
reports $F /tmp/obfs2d s0=studies/sweep_obase30k_far/runs s1=studies/sweep_obase30k_far2/runs \
  s2=studies/sweep_obase30k_far_s2/runs d0=studies/sweep_obase30k_far2/director_s0 d2=$F/runs
MS2=studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
DS0=studies/sweep_obase30k_far2/director_s0/obstacle_base_director_s0/eval_traces
{
  paired "MMDirector seed 2 against Director seed 2, final 50 (the same start poses)" $MS2/final_00030000.npz $DS2/eval_traces/final_*.npz
  paired "MMDirector seed 2 against Director seed 2, 200 further episodes (the same start poses)" $MS2/eval_00030000.npz $DS2/eval_traces/eval_*.npz
  paired "Director seed 0 against Director seed 2, 200 further episodes" $DS0/eval_00030000.npz $DS2/eval_traces/eval_*.npz
} > $F/paired.txt
counts $F $DS2/eval_traces/*.npz
far_arms $F $DS2/eval_traces/*.npz
