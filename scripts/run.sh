#!/usr/bin/env bash
# The main job: sets up .venv on first use, then trains MMDirector on the Empty environment with
# the `cpu` preset (demonstrations are generated first when data/demos/empty is missing).
# Rerunning resumes from the last checkpoint. Extra key=value options are passed to `train`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/mmdirector train env=empty agent=mmdirector seed=0 preset=cpu "$@"
