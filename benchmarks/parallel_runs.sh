#!/usr/bin/env bash
# Does a sweep on this machine go faster with one run at all cores or with one run per core?
# Times one training iteration (benchmarks/train_iteration.py, preset cpu) three ways on an
# otherwise idle machine: alone with 1 thread, alone with all cores' threads, and as one
# one-thread process per core running at the same time. Writes results/parallel_runs/.
#
#     bash benchmarks/parallel_runs.sh [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
REPEATS=${1:-5}
CORES=$(nproc)
OUT=results/parallel_runs
mkdir -p "$OUT"
bench() { "$PY" benchmarks/train_iteration.py --preset cpu --repeats "$REPEATS" "$@" > /dev/null; }

bench --threads 1 --out "$OUT/alone_1thread"
bench --threads "$CORES" --out "$OUT/alone_${CORES}threads"
pids=()
for i in $(seq 1 "$CORES"); do
  bench --threads 1 --out "$OUT/concurrent_$i" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done

"$PY" - "$OUT" "$CORES" "$REPEATS" <<'EOF'
import glob, json, os, sys
out, cores, repeats = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def load(d):
    with open(os.path.join(d, "train_iteration_cpu.json")) as f:
        return json.load(f)
rows = [("alone, 1 thread", [load(f"{out}/alone_1thread")]),
        (f"alone, {cores} threads", [load(f"{out}/alone_{cores}threads")]),
        (f"{cores} processes at once, 1 thread each",
         [load(d) for d in sorted(glob.glob(f"{out}/concurrent_*"))])]
base = rows[1][1][0]["meta"]["env_steps_per_hour_at_train_ratio"]
lines = [f"# One run per core or one run on all cores (preset `cpu`, {cores} cores)", "",
         f"`bash benchmarks/parallel_runs.sh {repeats}` on an otherwise idle machine; each process times one "
         f"training iteration (benchmarks/train_iteration.py, medians of {repeats} repeats).", "",
         "| how | processes | update [s] (per process) | env steps / hour (all processes) | vs one run on all cores |",
         "|---|---|---|---|---|"]
for name, rs in rows:
    upd = [r["median_seconds"]["update_total_s"] for r in rs]
    total = sum(r["meta"]["env_steps_per_hour_at_train_ratio"] for r in rs)
    lines.append(f"| {name} | {len(rs)} | {' / '.join(f'{u:.2f}' for u in upd)} | {total:.0f} | {total / base:.2f}x |")
text = "\n".join(lines) + "\n"
with open(os.path.join(out, "README.md"), "w") as f:
    f.write(text)
print(text)
EOF
