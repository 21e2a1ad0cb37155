#!/usr/bin/env bash
# The main job: sets up .venv on first use, then renders a short episode of every environment
# (overview, camera RGB and depth, episode GIF, reachability map) into runs/render/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/mmdirector render out=runs/render "$@"
