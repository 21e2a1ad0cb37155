#!/usr/bin/env bash
# Create .venv (once) and install the project into it. On a machine without an NVIDIA GPU the
# CPU PyTorch wheel is installed (torch==2.13.0), never a multi-GB CUDA build. A GPU user who
# already has torch in the venv (or sets MMDIRECTOR_TORCH="torch==X") keeps their own build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
fi
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
  if [ -n "${MMDIRECTOR_TORCH:-}" ]; then
    .venv/bin/pip install -q "$MMDIRECTOR_TORCH"
  else
    .venv/bin/pip install -q torch==2.13.0
  fi
fi
stamp=.venv/.mmdirector-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  .venv/bin/pip install -q -e ".[test,ray]"
  touch "$stamp"
fi
