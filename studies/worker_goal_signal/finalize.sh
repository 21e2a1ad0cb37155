#!/usr/bin/env bash
# After run.sh: the run's small files and report, selection at fixed poses, policy scalars, the
# failures and the approach, beside tier 3's MMDirector under `paper` (worker task scale 1) from
# studies/paper_claim/runs_tier3, into studies/worker_goal_signal/.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
PY=${PYTHON:-.venv/bin/python}
HERE=studies/worker_goal_signal
A=${OUT:-runs/worker_goal_signal}/empty_mmdirector_paper_s0
A0=studies/paper_claim/runs_tier3/empty_mmdirector_paper_s0
rm -rf $HERE/report $HERE/runs
"$M" report dir=$(dirname $A) out=$HERE/report export=$HERE/runs >/dev/null
"$M" analyze selection runs=$A out=$HERE/selection threads=1
$PY studies/paper_claim/policy_metrics.py --out $HERE/policy_metrics.md $A=worker_task_scale_0 $A0=tier3_worker_task_scale_1 >/dev/null
{ echo "# Failures of the final 50 episodes"; echo
  echo "\`mmdirector analyze failures held=true traces=RUN/eval_traces/final_*.npz\` (studies/worker_goal_signal/finalize.sh)"; echo
  echo '```'
  for spec in $A=worker_task_scale_0 $A0=tier3_worker_task_scale_1; do
    echo "${spec#*=}: $("$M" analyze failures held=true traces=$(ls ${spec%%=*}/eval_traces/final_*.npz | tail -1))"
  done
  echo '```'; } > $HERE/failures.md
specs=$A=worker_task_scale_0,$A0=tier3_worker_task_scale_1
{ echo "# How near each base comes to the goal"; echo
  echo "\`mmdirector analyze approach runs=$specs out=$HERE/approach.png\`"; echo
  echo "![closest approach over training](approach.png)"; echo
  "$M" analyze approach runs="$specs" out=$HERE/approach.png | grep -v '^wrote '; } > $HERE/approach.md
