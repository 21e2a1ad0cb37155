#!/usr/bin/env bash
# Director's entropy handling under the paper's losses (issue 51's diagnosis): MMDirector on Empty,
# seed 0, 30000 steps, recipe paper with beh.entropy_target=0.5 (Director's adaptive entropy scale)
# and beh.advantage_norm=true (Director's advnorm), one thread each, bf16 autocast (wm.amp=auto on
# a CPU with AVX-512 BF16). PART picks the grid; rerunning resumes (finished runs are skipped):
#   paper:    recipe paper alone (against runs/sweep_paper_empty's mmdirector_paper_s0: success 0)
#   paper_mi: recipe paper plus the manager's imitation (against runs/paper_mi's seed 0: success 0.30)
# Each sweep folder links runs/sweep_paper_empty's demos first (the same 100 demonstrations).
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
PART=${PART:-paper}
OUT=runs/director_entropy_$PART
case "$PART" in
  paper) EXTRA="" ;;
  paper_mi) EXTRA="train.beh.manager_imitation=1.0" ;;
  *) echo "PART must be paper or paper_mi, got '$PART'" >&2; exit 2 ;;
esac
mkdir -p $OUT/demos
[ -e $OUT/demos/empty ] || cp -al runs/sweep_paper_empty/demos/empty runs/sweep_paper_empty/demos/empty.log $OUT/demos/
"$M" sweep agents=mmdirector envs=empty seeds="${SEEDS:-0}" recipes=paper out=$OUT parallel=1 train.threads=1 \
  train.steps=30000 train.beh.entropy_target=0.5 train.beh.advantage_norm=true $EXTRA protocol=false
