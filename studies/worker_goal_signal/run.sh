#!/usr/bin/env bash
# MMDirector under the paper's losses on Empty with Director's worker (its goal reward alone:
# beh.worker_task_scale=0), seed 0, 30000 steps, one torch thread (see README.md here).
# Resumable: rerun the same command. Then: bash studies/worker_goal_signal/finalize.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
"$M" sweep agents=mmdirector envs=empty seeds=${SEEDS:-0} recipes=paper out=${OUT:-runs/worker_goal_signal} parallel=1 \
  train.threads=1 train.steps=30000 train.beh.worker_task_scale=0 protocol=false
