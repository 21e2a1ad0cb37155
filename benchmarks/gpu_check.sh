#!/usr/bin/env bash
# The learner on a CUDA GPU (issue 52, item 6), in at most 4 minutes: for the `device` tool's GPU
# machine, which has Python 3.12, a CUDA torch and numpy, but no PyBullet, gymnasium, tqdm or pytest.
#
#   bash benchmarks/gpu_check.sh --wheels     # here, once: the wheels it carries, into wheels/ (ignored)
#   bash benchmarks/gpu_check.sh              # there (run with carry=["wheels"]); writes $OUT or results/gpu_check/
#
# What travels: the repository's tracked files (read through PYTHONPATH, nothing installed) and
# wheels/ with pytest and its pure-Python dependencies (pytest, pluggy, iniconfig, packaging, pygments;
# about 2 MB). It runs:
#   1. tests/test_learner_device.py on cpu and cuda (update, acting, imagined selection, replay
#      batches; the file imports no simulator), with PyBullet and gymnasium made unimportable;
#   2. benchmarks/precision.py --device cuda for the cpu and paper presets: fp32 against bf16
#      autocast, part by part, with FlopCounterMode (synthetic batches of each preset's shape).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ "${1:-}" = "--wheels" ]; then
  "$PY" -m pip download --only-binary=:all: --python-version 3.12 --no-deps -d wheels \
    pytest pluggy iniconfig packaging pygments
  ls -l wheels
  exit 0
fi
OUT=${OUT:-results/gpu_check}
mkdir -p "$OUT"
export PYTHONPATH="$PWD:$PWD/wheels_site${PYTHONPATH:+:$PYTHONPATH}"
if ! "$PY" -c "import pytest" 2>/dev/null; then
  "$PY" -m pip install --no-index --find-links wheels --target wheels_site pytest >/dev/null
fi
{
  echo "date: $(date -u +%FT%TZ)"
  "$PY" -c "import torch, sys; print('python', sys.version.split()[0], '| torch', torch.__version__, '| cuda', torch.version.cuda, '|', torch.cuda.get_device_name(0) if torch.cuda.is_available() else 'no GPU')"
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || true
} | tee "$OUT/env.txt"
"$PY" -c "import torch; assert torch.cuda.is_available(), 'no CUDA device'"
timeout 120 "$PY" -c "
import sys
for m in ('pybullet', 'gymnasium'):
    sys.modules[m] = None  # the learner must not need them
import pytest
sys.exit(pytest.main(['-q', '-p', 'no:cacheprovider', '-o', 'addopts=', 'tests/test_learner_device.py']))
" 2>&1 | tee "$OUT/tests.txt"
for preset in cpu paper; do
  timeout 60 "$PY" benchmarks/precision.py --preset "$preset" --device cuda --rounds 5 --out "$OUT" | tail -12
done
echo "gpu_check: done -> $OUT"
