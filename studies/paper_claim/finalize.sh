#!/usr/bin/env bash
# After run.sh: selection at fixed base poses (`mmdirector analyze selection`) of every run's latest
# checkpoint, the report and the runs' small files, per sweep folder (fp32: runs/sweep_paper_empty;
# bf16 autocast: runs/sweep_bf16, runs/paper_mi, runs/paper_mi_s1, runs/tier3, runs/paper_obase), into studies/paper_claim/
# (selection_<sweep>/, report_<sweep>/, runs_<sweep>/; the report and the runs' files hold the
# unfinished runs' evaluation curves so far too), then table.md over them all.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
HERE=studies/paper_claim
SWEEPS="runs/sweep_paper_empty runs/sweep_bf16 runs/paper_mi runs/paper_mi_s1 runs/tier3 runs/paper_obase"
for SWEEP in $SWEEPS; do
  [ -d $SWEEP ] || continue
  tag=$(basename $SWEEP)
  runs=$(for r in $SWEEP/*_s*; do if [ -f $r/final_eval.json ]; then echo $r; fi; done | paste -sd, -)
  [ -n "$runs" ] || continue  # no finished run in it yet
  "$M" analyze selection runs="$runs" out=$HERE/selection_$tag threads=1
  rm -rf $HERE/report_$tag $HERE/runs_$tag
  "$M" report dir=$SWEEP out=$HERE/report_$tag export=$HERE/runs_$tag maps=true >/dev/null
  for r in ${runs//,/ }; do  # each run's own selection files beside its exported folder
    mkdir -p $HERE/runs_$tag/$(basename $r)/analysis && cp -r $r/analysis/selection $HERE/runs_$tag/$(basename $r)/analysis/
  done
done
# how near each base comes to the goal over training, per environment: every `paper` run with
# evaluation traces (labelled SWEEP:RUN), and on Empty MMDirector under `assisted` for contrast
mkdir -p $HERE/approach
for env in empty obstacle_base; do
  specs=""
  contrast=$([ $env = empty ] && echo runs/sweep_bf16/empty_mmdirector_assisted_s0 || true)
  for r in $(for SWEEP in $SWEEPS; do echo $SWEEP/${env}_*_paper_s*; done) $contrast; do
    name=$(basename $r)
    if ls $r/eval_traces/*.npz >/dev/null 2>&1; then specs="$specs${specs:+,}$r=$(basename $(dirname $r)):${name#${env}_}"; fi
  done
  [ -n "$specs" ] || continue
  md=$HERE/approach/approach$([ $env = empty ] || echo _$env).md
  png=${md%.md}.png
  { echo "# How near each base comes to the goal ($env)"; echo
    echo "\`mmdirector analyze approach runs=$specs out=$png\` (studies/paper_claim/finalize.sh)"; echo
    echo "![closest approach over training]($(basename $png))"; echo
    "$M" analyze approach runs="$specs" out=$png | grep -v '^wrote '; } > $md
done
.venv/bin/python $HERE/table.py $HERE   # table.md: Table II beside the fixed-pose scores
