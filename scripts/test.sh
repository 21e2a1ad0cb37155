#!/usr/bin/env bash
# The test suite: sets up .venv on first use, then runs pytest (a few minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m pytest tests "$@"
