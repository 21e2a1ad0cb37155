#!/usr/bin/env bash
# One update before and after a change: benchmarks/precision.py (the cpu preset's whole update, fp32
# and bf16) run alternately from a worktree of REF and from this checkout, ROUNDS times each, in the
# order ABBA (odd rounds REF first, even rounds this checkout first), so that both see the same
# machine state. Writes results/ab_update_<cpu kind>.md (or OUT=) with every pair.
#
#     bash benchmarks/ab_update.sh REF [ROUNDS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { echo "usage: bash benchmarks/ab_update.sh REF [ROUNDS] [THREADS]" >&2; exit 2; }
ROOT=$PWD; REF=$1; ROUNDS=${2:-2}; THREADS=${3:-2}; PY=${PYTHON:-$ROOT/.venv/bin/python}
OLD=$(mktemp -d); TMP=$(mktemp -d)
trap 'git worktree remove --force "$OLD" >/dev/null 2>&1 || true; rm -rf "$TMP"' EXIT
git worktree add -f -q "$OLD" "$REF"
. benchmarks/_cpu.sh; kind=$cpu_kind; model=$cpu_model
row() { grep "whole update" "$1"/precision_cpu_*.md | awk -F'|' '{print $3 "|" $5 "|" $6}'; }
out=${OUT:-results/ab_update_$kind.md}
{
  echo "# The cpu preset's whole update: $(git rev-parse --short "$REF") against $(git rev-parse --short HEAD)"; echo
  echo "\`${OUT:+OUT=$OUT }bash benchmarks/ab_update.sh $REF $ROUNDS $THREADS\`: CPU $model ($kind), $THREADS threads; benchmarks/precision.py"
  echo "(3 rounds, medians) from each checkout, alternating."; echo
  echo "| round | code | GFLOP | fp32 s | bf16 s |"; echo "|---|---|---|---|---|"
  old() { (cd "$OLD/benchmarks" && PYTHONPATH="$OLD" "$PY" precision.py --preset cpu --threads "$THREADS" --rounds 3 --out "$TMP/old$i" > /dev/null)
          echo "| $i | $(git rev-parse --short "$REF") |$(row "$TMP/old$i")|"; }
  new() { (cd "$ROOT/benchmarks" && "$PY" precision.py --preset cpu --threads "$THREADS" --rounds 3 --out "$TMP/new$i" > /dev/null)
          echo "| $i | $(git rev-parse --short HEAD) |$(row "$TMP/new$i")|"; }
  for i in $(seq "$ROUNDS"); do
    if [ $((i % 2)) -eq 1 ]; then old; new; else new; old; fi
  done
} > "$TMP/out.md"
mv "$TMP/out.md" "$out"  # only a whole report replaces the committed one
cat "$out"
