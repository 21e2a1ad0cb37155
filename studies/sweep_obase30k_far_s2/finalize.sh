#!/usr/bin/env bash
# Collects the MMDirector seed 2 run of this folder (README.md has the training and evaluation commands) into
# runs/ and writes the reports (seeds 0, 1, 2 with Director seed 0) and the comparisons. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_runs, reports, pair, counts, far_arms
F=studies/sweep_obase30k_far_s2
A=runs/sweep_obase30k_far_s2
MS2=$F/runs/obstacle_base_mmdirector_s2
if [ -d "$A/obstacle_base_mmdirector_s2" ]; then  # the training machine: export the run folder's small files
  export_runs $A $F/runs  # with every tagged evaluation (selsampled, sampled, imaggreedy, imagsampled)
fi
# the report: MMDirector with probes + far misses, seeds 0 (../sweep_obase30k_far), 1 and Director seed 0
# (../sweep_obase30k_far2) and 2 (here)
reports $F /tmp/obfs2 s0=studies/sweep_obase30k_far/runs s1=studies/sweep_obase30k_far2/runs s2=$F/runs \
  d0=studies/sweep_obase30k_far2/director_s0
{
  echo "## MMDirector seed 2, greedy against the selector sampled, the same 200 start poses"
  pair $MS2/eval_traces/eval_00030000.npz $MS2/eval_traces/selsampled_00030000.npz
  echo "## MMDirector seed 2, greedy against the manager sampled (Director's evaluation rule), the same 200 start poses"
  pair $MS2/eval_traces/eval_00030000.npz $MS2/eval_traces/sampled_00030000.npz
  echo "## MMDirector seed 2, the selector against imagined selection (select_rollouts=16), sampled and greedy rollouts, the first 100 start poses"
  for t in imagsampled imaggreedy; do
    pair $MS2/eval_traces/eval_00030000.npz $MS2/eval_traces/${t}_00030000.npz
  done
  echo "## imagined selection: sampled against greedy rollouts"
  pair $MS2/eval_traces/imagsampled_00030000.npz $MS2/eval_traces/imaggreedy_00030000.npz
  echo "## MMDirector seed 2, the selector's mask at every step against the first arm selection held (arm_latch=true), the same 200 start poses"
  pair $MS2/eval_traces/eval_00030000.npz $MS2/eval_traces/latch_00030000.npz
  echo "## MMDirector seed 2, the plain evaluation again with two threads (eval2t): the same outcomes?"
  pair $MS2/eval_traces/eval_00030000.npz $MS2/eval_traces/eval2t_00030000.npz
} > $F/paired.txt
"$PY" scripts/first_arm_distance.py $MS2/eval_traces/{eval,latch}_00030000.npz \
  studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces/eval_00030000.npz 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
counts $F $MS2/eval_traces/*.npz
far_arms $F $MS2/eval_traces/*.npz
