#!/usr/bin/env bash
# Imagination starts per update at the cpu preset: 256 (the preset's) against 128, MMDirector,
# Empty, `assisted`, 30000 steps, one torch thread each (see README.md here). PART=128 or PART=256
# runs one arm; SEEDS=0,1 picks the seeds. Then each finished run gets its 200-episode evaluation.
# Resumable: rerun the same command.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
PART=${PART:?PART=128 or PART=256}
"$M" sweep agents=mmdirector envs=empty seeds=${SEEDS:-0} recipes=assisted out=runs/imag_starts_$PART parallel=1 \
  train.threads=1 train.steps=30000 train.beh.starts=$PART protocol=false
# The 200-episode evaluation of each finished run (the same start poses for both arms), once
for s in $(echo "${SEEDS:-0}" | tr , ' '); do
  R=runs/imag_starts_$PART/empty_mmdirector_assisted_s$s
  if [ -f "$R/final_eval.json" ] && ! ls "$R"/eval_traces/eval_*.npz >/dev/null 2>&1; then
    "$M" eval run="$R" episodes=200 threads=1
  fi
done
