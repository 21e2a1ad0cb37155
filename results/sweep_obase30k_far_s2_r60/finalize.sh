#!/usr/bin/env bash
# Collects the MMDirector seed 2 run with demos that hand over at 0.45-0.60 m (README.md has the commands)
# into runs/ and writes its reports, the paired comparisons with MMDirector (demos to 0.70 m) and Director
# seed 2, the failure counts, the first-arm distances and the near misses. Run from the repository root.
set -euo pipefail
source scripts/finalize_common.sh
seed2_variant results/sweep_obase30k_far_s2_r60 runs/sweep_obase30k_far_s2_r60 r60 \
  "demos to 0.70 m against 0.60 m (here)" "demos to 0.70 m"
# the yaw at the first arm selection (quoted in README.md): this run, the default demos' run, Director
"$PY" - <<'PY' > results/sweep_obase30k_far_s2_r60/first_arm_yaw.txt
import numpy as np
from mmdirector.experiments.runs import episodes
from mmdirector.sim.reachability import aim_yaw
for p in ["results/sweep_obase30k_far_s2_r60/runs/obstacle_base_mmdirector_s2/eval_traces/eval_00030000.npz",
          "results/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces/eval_00030000.npz",
          "results/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces/eval_00030000.npz"]:
    with np.load(p) as f:
        cut = episodes(dict(f))
    err, won = [], []
    for e in cut:
        arm = np.flatnonzero(e["selected"] == 1)
        if len(arm):
            q = e["base_pose"][arm[0]]
            err.append(abs(np.angle(np.exp(1j * (q[2] - aim_yaw(q[:2], np.zeros(3)))))))
            won.append(e["success"])
    err, won = np.array(err), np.array(won, bool)
    off = err > 0.15
    print(f"{p}: first arm selection with |yaw error| > 0.15 rad: {off.sum()} episodes, {won[off].sum()} successful; "
          f"<= 0.15 rad: {(~off).sum()}, {won[~off].sum()} successful")
PY
# the demos' hand-over (quoted in README.md), where the demo folders are (the training machine)
if [ -d data/demos/obase_r60 ] && [ -d runs/sweep_obase30k_far_s2/demos/obstacle_base ]; then
"$PY" - <<'PY' > results/sweep_obase30k_far_s2_r60/demo_handover.txt
import glob
import numpy as np
from mmdirector.sim import actions
from mmdirector.sim.reachability import aim_yaw
for d in ("runs/sweep_obase30k_far_s2/demos/obstacle_base", "data/demos/obase_r60"):
    dist, yaw = [], []
    for f in sorted(glob.glob(d + "/episode_*.npz")):
        with np.load(f) as z:
            i = int(np.argmax(actions.GROUP[z["action"].argmax(-1)] == actions.ARM))  # the first arm step
            p = z["priv_base_pose"][i]
        dist.append(np.hypot(*p[:2]))  # the goal stands at the origin of ObstacleBase
        yaw.append(abs(np.angle(np.exp(1j * (p[2] - aim_yaw(p[:2], np.zeros(3)))))))
    dist, yaw = np.array(dist), np.array(yaw)
    print(f"{d}: {len(dist)} demos hand over at {dist.min():.2f}-{dist.max():.2f} m (median {np.median(dist):.2f}; "
          f"{(dist > 0.6).sum()} beyond 0.6 m, {(dist > 0.7).sum()} beyond 0.7 m), |yaw error| at most {yaw.max():.3f} rad")
PY
fi
