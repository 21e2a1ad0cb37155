#!/usr/bin/env bash
# The main job: sets up .venv on first use, then trains MMDirector on the Empty environment with
# the `cpu` preset (demonstrations are generated first when data/demos/empty is missing).
# Rerunning resumes from the last checkpoint. Extra key=value options are passed to `train`; one of
# env, agent, seed or preset given there replaces this script's (`bash scripts/run.sh seed=1`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
args=()
for default in env=empty agent=mmdirector seed=0 preset=cpu; do
  given=false
  for a in "$@"; do [[ "$a" == "${default%%=*}="* ]] && given=true; done
  $given || args+=("$default")
done
exec .venv/bin/mmdirector train "${args[@]}" "$@"
