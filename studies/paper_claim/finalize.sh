#!/usr/bin/env bash
# After run.sh: selection at fixed base poses (`mmdirector analyze selection`) of every run's latest
# checkpoint, the report and the runs' small files, per sweep folder (fp32: runs/sweep_paper_empty;
# bf16 autocast: runs/sweep_bf16, runs/paper_mi, runs/paper_mi_s1, runs/tier3), into studies/paper_claim/
# (selection_<sweep>/, report_<sweep>/, runs_<sweep>/; the report and the runs' files hold the
# unfinished runs' evaluation curves so far too), then table.md over them all.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
HERE=studies/paper_claim
for SWEEP in runs/sweep_paper_empty runs/sweep_bf16 runs/paper_mi runs/paper_mi_s1 runs/tier3; do
  [ -d $SWEEP ] || continue
  tag=$(basename $SWEEP)
  runs=$(for r in $SWEEP/empty_*_s*; do if [ -f $r/final_eval.json ]; then echo $r; fi; done | paste -sd, -)
  [ -n "$runs" ] || continue  # no finished run in it yet
  "$M" analyze selection runs="$runs" out=$HERE/selection_$tag threads=1
  rm -rf $HERE/report_$tag $HERE/runs_$tag
  "$M" report dir=$SWEEP out=$HERE/report_$tag export=$HERE/runs_$tag maps=true >/dev/null
  for r in ${runs//,/ }; do  # each run's own selection files beside its exported folder
    mkdir -p $HERE/runs_$tag/$(basename $r)/analysis && cp -r $r/analysis/selection $HERE/runs_$tag/$(basename $r)/analysis/
  done
done
# how near each base comes to the goal over training (`paper` runs, and MMDirector under `assisted` for contrast)
mkdir -p $HERE/approach
specs=""
for spec in runs/tier3/empty_mmdirector_paper_s0=mmdirector_paper_100k runs/sweep_paper_empty/empty_mmdirector_paper_s0=mmdirector_paper \
            runs/sweep_paper_empty/empty_director_paper_s0=director_paper runs/sweep_bf16/empty_dreamerv2_paper_s0=dreamerv2_paper \
            runs/sweep_bf16/empty_de_paper_s0=de_paper runs/sweep_bf16/empty_no_paper_s0=no_paper \
            runs/sweep_bf16/empty_mmdirector_assisted_s0=mmdirector_assisted_bf16 \
            runs/paper_mi/empty_mmdirector_paper_s0=mmdirector_paper_mi runs/paper_mi/empty_director_paper_s0=director_paper_mi \
            runs/paper_mi_s1/empty_mmdirector_paper_s1=mmdirector_paper_mi_s1 runs/paper_mi_s1/empty_director_paper_s1=director_paper_mi_s1; do
  if ls ${spec%%=*}/eval_traces/*.npz >/dev/null 2>&1; then specs="$specs${specs:+,}$spec"; fi
done
{ echo "# How near each base comes to the goal"; echo
  echo "\`mmdirector analyze approach runs=$specs out=$HERE/approach/approach.png\` (studies/paper_claim/finalize.sh)"; echo
  echo "![closest approach over training](approach.png)"; echo
  "$M" analyze approach runs="$specs" out=$HERE/approach/approach.png | grep -v '^wrote '; } > $HERE/approach/approach.md
.venv/bin/python $HERE/table.py $HERE   # table.md: Table II beside the fixed-pose scores
