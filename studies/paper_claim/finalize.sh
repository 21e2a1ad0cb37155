#!/usr/bin/env bash
# After run.sh: selection at fixed base poses (`mmdirector analyze selection`) of every run's latest
# checkpoint, the report and the runs' small files, per sweep folder (fp32: runs/sweep_paper_empty;
# bf16 autocast: runs/sweep_bf16, runs/paper_mi, runs/paper_mi_s1, runs/tier3, runs/paper_obase; SWEEPS="..." narrows them), into studies/paper_claim/
# (selection_<sweep>/, report_<sweep>/, runs_<sweep>/; the report and the runs' files hold the
# unfinished runs' evaluation curves so far too), then table.md over them all.
set -euo pipefail
cd "$(dirname "$0")/../.."
source studies/tools/finalize_common.sh  # M, approach_md
HERE=studies/paper_claim
SWEEPS_GIVEN=${SWEEPS:-}   # a narrowed SWEEPS skips the approach figures (APPROACH=true makes them anyway)
SWEEPS=${SWEEPS:-"runs/sweep_paper_empty runs/sweep_bf16 runs/paper_mi runs/paper_mi_s1 runs/tier3 runs/paper_obase"}
for SWEEP in $SWEEPS; do
  [ -d $SWEEP ] || continue
  tag=$(basename $SWEEP)
  runs=$(for r in $SWEEP/*_s*; do if [ -f $r/final_eval.json ]; then echo $r; fi; done | paste -sd, -)
  [ -n "$runs" ] || continue  # no finished run in it yet
  tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
  "$M" analyze selection runs="$runs" out=$tmp/selection threads=1   # each run's own analysis/selection
  # the runs' small files join those exported before (runs of this sweep made on an earlier machine,
  # whose folders are gone from runs/), then the selection table and the report over all of them.
  # A run's exported folder is replaced whole, never a finished one by an unfinished one; the
  # committed sweep.json / status.json stay (they list the earlier machine's runs too)
  "$M" report dir=$SWEEP out=$tmp/report export=$tmp/runs maps=false >/dev/null
  for r in ${runs//,/ }; do
    mkdir -p $tmp/runs/$(basename $r)/analysis && cp -r $r/analysis/selection $tmp/runs/$(basename $r)/analysis/
  done
  mkdir -p $HERE/runs_$tag
  for r in $tmp/runs/*_s*; do
    dest=$HERE/runs_$tag/$(basename $r)
    if [ -f $dest/final_eval.json ] && [ ! -f $r/final_eval.json ]; then continue; fi
    rm -rf $dest && cp -r $r $dest
  done
  for f in sweep.json status.json; do [ -f $HERE/runs_$tag/$f ] || [ ! -f $tmp/runs/$f ] || cp $tmp/runs/$f $HERE/runs_$tag/; done
  rm -rf $tmp
  all=$(for r in $HERE/runs_$tag/*_s*; do if [ -f $r/final_eval.json ] && [ -f $r/analysis/selection/selection.json ]; then echo $r; fi; done | paste -sd, -)
  "$M" analyze selection runs="$all" out=$HERE/selection_$tag threads=1   # reused, from their final evaluations
  rm -rf $HERE/report_$tag
  "$M" report dir=$HERE/runs_$tag out=$HERE/report_$tag maps=true >/dev/null
done
# how near each base comes to the goal over training, per environment: every `paper` run with
# evaluation traces (labelled SWEEP:RUN), and on Empty MMDirector under `assisted` for contrast.
# It needs the runs' periodic traces, which only the local run folders hold: APPROACH=false skips it
# where some of the runs behind approach/ are gone from runs/ (another machine), as does SWEEPS=...
mkdir -p $HERE/approach
for env in $([ "${APPROACH:-$([ -n "${SWEEPS_GIVEN:-}" ] && echo false || echo true)}" = true ] && echo empty obstacle_base); do
  specs=()
  contrast=$([ $env = empty ] && echo runs/sweep_bf16/empty_mmdirector_assisted_s0 || true)
  for r in $(for SWEEP in $SWEEPS; do echo $SWEEP/${env}_*_paper_s*; done) $contrast; do
    name=$(basename $r)
    if ls $r/eval_traces/*.npz >/dev/null 2>&1; then specs+=("$r=$(basename $(dirname $r)):${name#${env}_}"); fi
  done
  [ ${#specs[@]} -gt 0 ] || continue
  STEM=approach$([ $env = empty ] || echo _$env) TITLE=" ($env)" approach_md $HERE/approach "${specs[@]}"
done
"$PY" $HERE/table.py $HERE   # table.md: Table II beside the fixed-pose scores
