#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with demos that hand over at 0.45-0.60 m (README.md has the commands)
# into runs/ and writes its reports, the paired comparisons with MMDirector (demos to 0.70 m) and Director
# seed 2, the failure counts, the first-arm distances and the near misses. Run from the repository root.
set -euo pipefail
source studies/tools/finalize_common.sh
seed2_variant studies/sweep_obase30k_far_s2_r60 runs/sweep_obase30k_far_s2_r60 r60 \
  "demos to 0.70 m against 0.60 m (here)" "demos to 0.70 m"
# the yaw at the first arm selection (quoted in README.md): this run, the default demos' run, Director
for p in studies/sweep_obase30k_far_s2_r60/runs/obstacle_base_mmdirector_s2 studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2 \
         studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2; do
  "$PY" scripts/first_arm_distance.py --yaw $p/eval_traces/eval_00030000.npz
done > studies/sweep_obase30k_far_s2_r60/first_arm_yaw.txt  # the distance bins, then the yaw line
# the demos' hand-over (quoted in README.md), where the demo folders are (the training machine)
if [ -d data/demos/obase_r60 ] && [ -d runs/sweep_obase30k_far_s2/demos/obstacle_base ]; then
  "$PY" scripts/demo_stats.py --handover runs/sweep_obase30k_far_s2/demos/obstacle_base data/demos/obase_r60 \
    > studies/sweep_obase30k_far_s2_r60/demo_handover.txt
fi
