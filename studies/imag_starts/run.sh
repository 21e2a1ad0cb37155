#!/usr/bin/env bash
# Imagination starts per update at the cpu preset: 256 (the preset's) against 128, MMDirector,
# Empty, `assisted`, 30000 steps, one torch thread each (see README.md here). PART=128 or PART=256
# runs one arm; SEEDS=0,1 picks the seeds. Resumable: rerun the same command.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
PART=${PART:?PART=128 or PART=256}
"$M" sweep agents=mmdirector envs=empty seeds=${SEEDS:-0} recipes=assisted out=runs/imag_starts_$PART parallel=1 \
  train.threads=1 train.steps=30000 train.beh.starts=$PART protocol=false
