#!/usr/bin/env bash
# After run.sh (PART=128 and PART=256, SEEDS=0,1): both arms' small files and report
# (runs_128/, runs_256/, report_128/, report_256/; on the machine that trained them), then their paired 200-episode evaluations per
# seed (paired.md, from the exported copies), into studies/imag_starts/.
set -euo pipefail
cd "$(dirname "$0")/../.."
. studies/tools/finalize_common.sh
HERE=studies/imag_starts
for part in 128 256; do
  export_if runs/imag_starts_$part/sweep.json runs/imag_starts_$part $HERE/runs_$part $HERE/report_$part
done
{ echo "# 128 against 256 imagination starts: the same 200 start poses per seed"; echo
  echo "\`python studies/tools/paired_success.py A B\` (studies/imag_starts/finalize.sh): a = 256 starts, b = 128."; echo
  for s in 0 1; do
    e=empty_mmdirector_assisted_s$s/eval_traces/eval_00030020.npz
    paired "seed $s" $HERE/runs_256/$e $HERE/runs_128/$e; echo
  done; } > $HERE/paired.md
