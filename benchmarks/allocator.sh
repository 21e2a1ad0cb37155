#!/usr/bin/env bash
# glibc's default malloc against the tuned one that `mmdirector` sets up (mmdirector/cores.py
# keep_freed_memory: freed large blocks stay in the heap): benchmarks/precision.py (the cpu preset's
# update part by part, fp32 and bf16, 3 rounds, medians) run alternately with MMDIRECTOR_ALLOCATOR=system
# and with the tuned allocator, ROUNDS times each (ABBA order), so that both see the same machine state.
# Writes results/allocator_<cpu kind>.md with every pair.
#
#     bash benchmarks/allocator.sh [ROUNDS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD; ROUNDS=${1:-2}; THREADS=${2:-2}; PY=${PYTHON:-$ROOT/.venv/bin/python}
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
. benchmarks/_cpu.sh; kind=$cpu_kind; model=$cpu_model
out=results/allocator_$kind.md
one() {  # one ALLOCATOR ROUND: a table row per part (world model, imagination, ..., whole update)
  (cd "$ROOT/benchmarks" && MMDIRECTOR_ALLOCATOR=$1 "$PY" precision.py --preset cpu --threads "$THREADS" --rounds 3 \
     --out "$TMP/$1$2" > /dev/null)
  "$PY" - "$TMP/$1$2"/precision_cpu_*.json "$1" "$2" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
rss = d["meta"]["peak_resident_mb"]
for r in d["rows"]:
    print(f"| {sys.argv[3]} | {sys.argv[2]} | {r['part']} | {r['fp32_s']:.3f} | {r['bf16_s']:.3f} | {rss:.0f} |")
PY
}
{
  echo "# glibc's default malloc against the tuned one, preset \`cpu\`"; echo
  echo "\`bash benchmarks/allocator.sh $ROUNDS $THREADS\`: CPU $model ($kind), $THREADS threads; benchmarks/precision.py"
  echo "(3 rounds, medians) with MMDIRECTOR_ALLOCATOR=system (glibc's default) and with the tuned allocator"
  echo "(mmdirector/cores.py keep_freed_memory), alternating. Peak resident memory of the whole benchmark process"
  echo "(both precisions' agents)."; echo
  echo "| round | malloc | part | fp32 s | bf16 s | peak resident MB |"; echo "|---|---|---|---|---|---|"
  for i in $(seq "$ROUNDS"); do
    if [ $((i % 2)) -eq 1 ]; then one system "$i"; one tuned "$i"; else one tuned "$i"; one system "$i"; fi
  done
} > "$TMP/out.md"
mv "$TMP/out.md" "$out"  # only a whole report replaces the committed one
cat "$out"
