#!/usr/bin/env bash
# Collects the MMDirector seed 1 and Director seed 0 runs of this folder (README.md has the training and evaluation
# commands) into runs/ and writes the reports and comparisons. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh  # M, PY, export_runs, pair, counts, far_arms
F=studies/sweep_obase30k_far2
A=runs/sweep_obase30k_far
MS1=$F/runs/obstacle_base_mmdirector_s1
if [ -d "$A/obstacle_base_mmdirector_s1" ]; then  # the training machine: export the run folder's small files
  export_runs $A $F/runs  # with the tagged evaluation sampled
fi
AD=runs/sweep_obase30k_far_dir
DS0=$F/director_s0/obstacle_base_director_s0
if [ -f "$AD/obstacle_base_director_s0/final_eval.json" ]; then  # Director seed 0, resumed to 30000 steps
  export_runs $AD $F/director_s0
fi
MS0=studies/sweep_obase30k_far/runs/obstacle_base_mmdirector_s0
# the report: MMDirector with probes + far misses, seeds 0 (../sweep_obase30k_far) and 1, and Director seed 0
rm -rf /tmp/obf2 && mkdir -p /tmp/obf2 && cp -r studies/sweep_obase30k_far/runs /tmp/obf2/s0 && cp -r $F/runs /tmp/obf2/s1 \
  && cp -r $F/director_s0 /tmp/obf2/d0
$M report dir=/tmp/obf2 out=$F/report >/dev/null
$M report dir=/tmp/obf2 out=$F/report_eval200 evaluation=eval >/dev/null
rm -rf /tmp/obf2
P=studies/sweep_obase30k_probes/runs
{
  echo "## MMDirector seed 1: 150 probes (../sweep_obase30k_probes) against 150 probes + 60 far misses (final 50)"
  pair $P/obstacle_base_mmdirector_s1/eval_traces/final_00030000.npz $MS1/eval_traces/final_00030000.npz
  echo "## Director seed 1 with the 150 probes (../sweep_obase30k_probes) against MMDirector seed 1 with probes + far misses (final 50)"
  pair $P/obstacle_base_director_s1/eval_traces/final_00030000.npz $MS1/eval_traces/final_00030000.npz
  echo "## MMDirector seed 1, greedy against the manager sampled, the same 200 start poses"
  pair $MS1/eval_traces/eval_00030000.npz $MS1/eval_traces/sampled_00030000.npz
  echo "## Director seed 0 against MMDirector seed 0 (../sweep_obase30k_far), both with probes + far misses (final 50)"
  pair $DS0/eval_traces/final_00030000.npz $MS0/eval_traces/final_00030000.npz
  echo "## the same, 200 further episodes (the same 200 start poses)"
  pair $DS0/eval_traces/eval_00030000.npz $MS0/eval_traces/eval_00030000.npz
} > $F/paired.txt
counts $F $MS1/eval_traces/*.npz $DS0/eval_traces/*.npz
far_arms $F $MS1/eval_traces/*.npz
