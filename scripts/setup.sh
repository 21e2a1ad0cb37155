#!/usr/bin/env bash
# Create .venv (once) and install the project into it, with torch==2.13.0 unless the venv has a
# torch already (pip's configuration on this project's CPU machines and CI resolves the pin to the
# CPU wheel; elsewhere set MMDIRECTOR_TORCH="torch==2.13.0 --index-url
# https://download.pytorch.org/whl/cpu" to avoid the CUDA build). A GPU user who already has torch
# in the venv (or sets MMDIRECTOR_TORCH="torch==X") keeps their own build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
fi
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
  if [ -n "${MMDIRECTOR_TORCH:-}" ]; then
    # unquoted on purpose: MMDIRECTOR_TORCH may carry pip options, e.g. "torch==2.13.0 --index-url URL"
    # shellcheck disable=SC2086
    .venv/bin/pip install -q $MMDIRECTOR_TORCH
  else
    .venv/bin/pip install -q torch==2.13.0
  fi
fi
stamp=.venv/.mmdirector-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  .venv/bin/pip install -q -e ".[test,ray]"
  touch "$stamp"
fi
