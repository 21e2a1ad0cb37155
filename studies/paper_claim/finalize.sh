#!/usr/bin/env bash
# After run.sh: selection at fixed base poses (`mmdirector analyze selection`) of every run's latest
# checkpoint, one figure and table of all of them, the sweep's report, and the runs' small files,
# into studies/paper_claim/ (selection/, report/, runs/).
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
SWEEP=runs/sweep_paper_empty; HERE=studies/paper_claim
runs=$(ls -d $SWEEP/empty_*_s* | paste -sd, -)
"$M" analyze selection runs="$runs" out=$HERE/selection threads=1
rm -rf $HERE/report $HERE/runs
"$M" report dir=$SWEEP out=$HERE/report export=$HERE/runs maps=true >/dev/null
for r in $SWEEP/empty_*_s*; do  # each run's own selection files beside its exported folder
  mkdir -p $HERE/runs/$(basename $r)/analysis && cp -r $r/analysis/selection $HERE/runs/$(basename $r)/analysis/
done
.venv/bin/python $HERE/table.py $HERE   # table.md: Table II beside the fixed-pose scores
