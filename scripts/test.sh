#!/usr/bin/env bash
# The test suite: sets up .venv on first use, lints (ruff), then runs pytest (a few minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check . studies/tools   # lint (pyproject.toml [tool.ruff]; of studies/, only its shared tools)
exec .venv/bin/python -m pytest tests "$@"
