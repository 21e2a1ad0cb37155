#!/usr/bin/env bash
# Learning parity of bf16 autocast (wm.amp=true) against fp32 (issue 52 item 1), the assisted
# recipe pinned: Empty, MMDirector, seed 0, 30000 steps, preset cpu, current code; one run each,
# side by side with one thread each. Then 200 further evaluation episodes each on the same start
# poses (the same episode count: the same seeds), the paired sign test, and the world model's
# reward prediction on 20 held-out demonstrations and 60 probes (seed 1, never trained on).
# Rerunning resumes the runs and skips what is done.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
OUT=studies/precision_parity
FP32=runs/sweep_paper_empty/empty_mmdirector_assisted_s0   # the reproduce grid's cell (fp32)
BF16=runs/sweep_bf16/empty_mmdirector_assisted_s0
# the runs (the bf16 one beside Director's bf16 run of studies/paper_claim; the fp32 one beside DreamerV2's)
"$M" sweep agents=mmdirector envs=empty seeds=0 recipes=assisted out=runs/sweep_bf16 parallel=1 \
  train.threads=1 train.wm.amp=true protocol=false &
"$M" sweep agents=mmdirector envs=empty seeds=0 recipes=assisted out=runs/sweep_paper_empty parallel=1 \
  train.threads=1 protocol=false
wait
for R in $FP32 $BF16; do
  [ -f $R/eval_latest.json ] || "$M" eval run=$R episodes=200 threads=1 figures=false
done
A=$(ls $FP32/eval_traces/eval_*.npz | tail -1); B=$(ls $BF16/eval_traces/eval_*.npz | tail -1)
"$M" analyze paired a=$A b=$B | tee $OUT/paired.txt
H=runs/heldout_empty_s1; H2=runs/heldout_empty_s2   # 20 demos + 60 probes; 100 demos + 100 probes
[ -f $H/metadata.json ] || "$M" demos env=empty episodes=20 probes=60 seed=1 out=$H workers=1
[ -f $H2/metadata.json ] || "$M" demos env=empty episodes=100 probes=100 seed=2 out=$H2 workers=1
for R in $FP32 $BF16; do
  "$M" analyze wm-quality run=$R demos=$H out=$OUT/wm_quality_$(basename $(dirname $R)).json
  "$M" analyze wm-quality run=$R demos=$H2 out=$OUT/wm_quality_100_$(basename $(dirname $R)).json
done
.venv/bin/python $OUT/table.py > $OUT/table.md
