#!/usr/bin/env bash
# After run.sh (both parts): the runs' small files, selection at fixed poses, policy scalars,
# failures, the arm actions and the approach, each against the same runs without Director's
# entropy handling (runs/sweep_paper_empty, runs/paper_mi), into studies/director_entropy/.
set -euo pipefail
cd "$(dirname "$0")/../.."
. studies/tools/finalize_common.sh
HERE=studies/director_entropy
A=runs/director_entropy_paper/empty_mmdirector_paper_s0
B=runs/director_entropy_paper_mi/empty_mmdirector_paper_s0
A0=runs/sweep_paper_empty/empty_mmdirector_paper_s0
B0=runs/paper_mi/empty_mmdirector_paper_s0
SPECS="$A=paper_director_entropy $A0=paper $B=paper_mi_director_entropy $B0=paper_mi"
for part in paper paper_mi; do
  rm -rf $HERE/report_$part $HERE/runs_$part
  "$M" report dir=runs/director_entropy_$part out=$HERE/report_$part export=$HERE/runs_$part >/dev/null
done
"$M" analyze selection runs=$A,$B out=$HERE/selection threads=1
$PY studies/paper_claim/policy_metrics.py --out $HERE/policy_metrics.md $SPECS >/dev/null
failures_md $HERE/failures.md studies/director_entropy/finalize.sh $SPECS
{ echo "# The arm actions of the final 50 episodes"; echo
  echo "\`python studies/director_entropy/arm_actions.py --demos runs/sweep_paper_empty/demos/empty $SPECS\`"; echo
  $PY $HERE/arm_actions.py --demos runs/sweep_paper_empty/demos/empty $SPECS; } > $HERE/arm_actions.md
approach_md $HERE $SPECS
