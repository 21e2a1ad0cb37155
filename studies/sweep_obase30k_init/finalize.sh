#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase runs at the default worker task scale (x1) with per-seed initial
# weights (seeds 0 and 1; README.md has the commands) into s0/ and s1/, each with its runs/, reports,
# the paired comparisons with MMDirector of that seed at x1 with the weights all seeds shared and with
# Director (studies/tools/finalize_common.sh's variant), and with the x10 run of that seed, which has per-seed
# weights too (paired_x10.txt). Run from the repository root; rerun once more of it has finished.
set -euo pipefail
source studies/tools/finalize_common.sh
f=studies/sweep_obase30k_init
for s in 0 1; do
  a=runs/sweep_obase30k_init_s$s/obstacle_base_mmdirector_s$s x10=studies/sweep_obase30k_wts10_s$s/runs/obstacle_base_mmdirector_s$s
  [ -f $a/eval.jsonl ] || a=$f/s$s/runs/obstacle_base_mmdirector_s$s  # not on this machine: the committed copy
  [ -f $a/eval.jsonl ] || { echo "$f/s$s: no evaluation yet"; continue; }
  # its periodic evaluations against the two runs of this seed it is the control for, on one plot and
  # pooled from 7500 steps on (before, all three are at or near 0); while it is not finished (the machine's
  # time ran out) these are all there is of it, in partial/
  last=$(tail -1 $a/eval.jsonl | "$PY" -c "import json, sys; print(json.load(sys.stdin)['env_steps'])")
  o=$f/s$s lab="here"
  [ -f $a/final_eval.json ] || o=$f/s$s/partial lab="here, to $last steps"
  mkdir -p $o
  [ -f $a/final_eval.json ] || cp $a/config.json $a/eval.jsonl $a/metrics.jsonl $o/
  "$PY" scripts/compare_runs.py --pool=7500-$last $o/success_curves.png \
    $a="x1, per-seed initial weights ($lab)" \
    "$(dirname ${DEFAULT_TRACES[$s]})"="x1, shared initial weights" \
    $x10="x10, per-seed initial weights" \
    2>&1 | grep -v "argv\[0\]" > $o/periodic.txt
  [ -f $a/final_eval.json ] || continue
  rm -rf $f/s$s/partial
  variant $f/s$s runs/sweep_obase30k_init_s$s mmdirector "x1, per-seed initial weights (here)" \
    "MMDirector (x1, shared initial weights)" $s
  u=$f/s$s/runs/obstacle_base_mmdirector_s$s/eval_traces x=$x10/eval_traces
  [ -d "$u" ] || continue
  {
    for e in final eval; do
      if [ -f "$u/${e}_00030000.npz" ] && [ -f "$x/${e}_00030000.npz" ]; then
        paired "seed $s: x1 (here) against x10, both per-seed initial weights, $e (the same start poses)" \
          "$u/${e}_00030000.npz" "$x/${e}_00030000.npz"
      fi
    done
  } > $f/s$s/paired_x10.txt
done
