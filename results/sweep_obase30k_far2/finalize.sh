#!/usr/bin/env bash
# Collects the two runs of this folder (see README.md for the training and evaluation commands)
# into runs/, and writes the reports and the comparisons. Run from the repository root.
set -euo pipefail
M=${MMDIRECTOR:-.venv/bin/mmdirector}; PY=${PYTHON:-.venv/bin/python}
F=results/sweep_obase30k_far2
A=runs/sweep_obase30k_far; D=runs/sweep_obase30k_far_dir
if [ -d "$A" ]; then  # the training machine: export the run folders' small files
  rm -rf /tmp/f2a_export /tmp/f2d_export $F/runs
  $M report dir=$A out=/tmp/f2a export=/tmp/f2a_export >/dev/null
  $M report dir=$D out=/tmp/f2d export=/tmp/f2d_export >/dev/null
  mkdir -p $F/runs && cp -r /tmp/f2a_export $F/runs/mmdirector_s1 && cp -r /tmp/f2d_export $F/runs/director_s0
  for r in $A/obstacle_base_mmdirector_s1 $D/obstacle_base_director_s0; do
    dst=$F/runs/$([ "$(basename $r)" = obstacle_base_mmdirector_s1 ] && echo mmdirector_s1 || echo director_s0)/$(basename $r)
    cp $r/eval_traces/sampled_*.npz $dst/eval_traces/ 2>/dev/null || true
    cp $r/sampled_latest.json $dst/ 2>/dev/null || true
  done
fi
MS1=$F/runs/mmdirector_s1/obstacle_base_mmdirector_s1
DS0=$F/runs/director_s0/obstacle_base_director_s0
MS0=results/sweep_obase30k_far/runs/obstacle_base_mmdirector_s0
# the report: MMDirector with probes + far misses, seeds 0 (../sweep_obase30k_far) and 1, Director seed 0 with the same probes
rm -rf /tmp/obf2 && mkdir -p /tmp/obf2 && cp -r results/sweep_obase30k_far/runs /tmp/obf2/mmdirector_s0 && cp -r $F/runs/* /tmp/obf2/
$M report dir=/tmp/obf2 out=$F/report >/dev/null
$M report dir=/tmp/obf2 out=$F/report_eval200 evaluation=eval >/dev/null || true
rm -rf /tmp/obf2
P=results/sweep_obase30k_probes/runs; B=results/sweep_obase30k/runs
pair() { $PY scripts/paired_success.py "$@" 2>&1 | grep -v "argv\[0\]"; }
{
  echo "## Director seed 0 with the probes and far misses, against MMDirector seed 0 with the same (final 50, 200)"
  pair $MS0/eval_traces/final_00030000.npz $DS0/eval_traces/final_00030000.npz
  pair $MS0/eval_traces/eval_00030000.npz $DS0/eval_traces/eval_00030000.npz
  echo "## Director seed 0: the paper's data against the probes and far misses (final 50, 200)"
  pair $B/obstacle_base_director_s0/eval_traces/final_00030000.npz $DS0/eval_traces/final_00030000.npz
  pair $B/obstacle_base_director_s0/eval_traces/eval_00030000.npz $DS0/eval_traces/eval_00030000.npz
  echo "## MMDirector seed 1: 150 probes against 150 probes + 60 far misses (final 50)"
  pair $P/obstacle_base_mmdirector_s1/eval_traces/final_00030000.npz $MS1/eval_traces/final_00030000.npz
  echo "## MMDirector seed 1 with probes + far misses against Director seed 1 with the 150 probes (final 50)"
  pair $P/obstacle_base_director_s1/eval_traces/final_00030000.npz $MS1/eval_traces/final_00030000.npz
  echo "## greedy against the manager sampled, same 200 start poses: MMDirector seed 1, Director seed 0"
  for r in $MS1 $DS0; do
    [ -f $r/eval_traces/sampled_00030000.npz ] && pair $r/eval_traces/eval_00030000.npz $r/eval_traces/sampled_00030000.npz
  done
} > $F/paired.txt
$PY scripts/failure_counts.py --held $MS0/eval_traces/*.npz $MS1/eval_traces/*.npz $DS0/eval_traces/*.npz 2>&1 \
  | grep -v "argv\[0\]" > $F/failure_counts.txt
$PY scripts/far_arm_selections.py $MS1/eval_traces/*.npz 2>&1 | grep -v "argv\[0\]" > $F/far_arm_selections.txt
