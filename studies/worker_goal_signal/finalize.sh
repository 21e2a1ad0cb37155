#!/usr/bin/env bash
# After run.sh: the run's small files and report, selection at fixed poses, policy scalars, the
# failures and the approach, beside tier 3's MMDirector under `paper` (worker task scale 1) from
# studies/paper_claim/runs_tier3, into studies/worker_goal_signal/.
set -euo pipefail
cd "$(dirname "$0")/../.."
. studies/tools/finalize_common.sh
HERE=studies/worker_goal_signal
A=${OUT:-runs/worker_goal_signal}/empty_mmdirector_paper_s0
A0=studies/paper_claim/runs_tier3/empty_mmdirector_paper_s0
rm -rf $HERE/report $HERE/runs
"$M" report dir=$(dirname $A) out=$HERE/report export=$HERE/runs >/dev/null
"$M" analyze selection runs=$A out=$HERE/selection threads=1
SPECS="$A=worker_task_scale_0 $A0=tier3_worker_task_scale_1"
$PY studies/paper_claim/policy_metrics.py --out $HERE/policy_metrics.md $SPECS >/dev/null
failures_md $HERE/failures.md studies/worker_goal_signal/finalize.sh $SPECS
approach_md $HERE $SPECS
