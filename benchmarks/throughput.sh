#!/usr/bin/env bash
# Environment steps per hour of a real cpu-preset training run: acting, the environment and the
# updates at the default train_ratio (32: one update per 16 environment steps), evaluation excluded.
# Two runs one after the other on all cores: wm.amp=false (fp32) and wm.amp=true (bf16 autocast; only fp32
# on a CPU without AVX-512 BF16, where bf16 falls back to slow reference kernels).
# The rate is taken between the first and the last metrics row of the RL phase (one row per 25 updates).
# AMPS narrows the precisions (e.g. AMPS=true); ALLOCATORS="system tuned" also times each with glibc's
# default malloc (MMDIRECTOR_ALLOCATOR=system) beside the tuned one that `mmdirector` sets up
# (mmdirector/cores.py keep_freed_memory), in ABBA order over REPEATS rounds (default 1). REF=<git ref>
# also times that commit's code (checked out in a temporary worktree) beside the working tree's, ABBA too.
# STARTS="256 128" also times each number of imagination starts per update (beh.starts), ABBA too.
# OUT= names the report (default results/throughput_<cpu kind>.md).
#
#     bash benchmarks/throughput.sh DEMOS [STEPS] [THREADS]     # writes results/throughput_<cpu kind>.md (or $OUT)
set -euo pipefail
cd "$(dirname "$0")/.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}; PY=${PYTHON:-.venv/bin/python}
[ $# -ge 1 ] || { echo "usage: bash benchmarks/throughput.sh DEMOS [STEPS] [THREADS]  (DEMOS: a demo folder, from the repository root)" >&2; exit 2; }
DEMOS=$1; STEPS=${2:-4000}; THREADS=${3:-2}
TMP=$(mktemp -d); trap 'git worktree remove --force "$TMP/ref" >/dev/null 2>&1 || true; rm -rf "$TMP"' EXIT
codes=tree
if [ -n "${REF:-}" ]; then
  git worktree add -f -q "$TMP/ref" "$REF"; codes="ref tree"
fi
code_name() { if [ "$1" = ref ]; then git rev-parse --short "$REF"; else echo "tree ($(git rev-parse --short HEAD)$(git diff --quiet HEAD || echo '+'))"; fi; }
mm_of() {  # mm_of CODE: the command of the working tree's mmdirector or of REF's worktree's, in $mm
  # -P: `python -m` would otherwise put the current folder (this tree) ahead of PYTHONPATH
  if [ "$1" = ref ]; then mm=(env PYTHONPATH="$TMP/ref" "$PY" -P -m mmdirector); else mm=("$M"); fi
}
. benchmarks/_cpu.sh; kind=$cpu_kind; model=$cpu_model
out=${OUT:-results/throughput_$kind.md}
timed() {  # timed FILE CMD...: CMD, with its peak resident KB in FILE where GNU time is installed
  local file=$1; shift
  if [ -x /usr/bin/time ]; then /usr/bin/time -f %M -o "$file" "$@"; else "$@"; fi
}
reversed() { local out="" w; for w in "$@"; do out="$w${out:+ $out}"; done; echo "$out"; }  # its words, last first
rate() {  # steps per hour between the first and last metrics rows of RL (step > 0, no evaluation rows)
  "$PY" - "$1/metrics.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
rows = [r for r in rows if r.get("step", 0) > 0 and "time" in r and not any(k.startswith("eval/") for k in r)]
a, b = rows[0], rows[-1]
print(f"{(b['step'] - a['step']) / (b['time'] - a['time']) * 3600:.0f} {b['step'] - a['step']} {b['time'] - a['time']:.1f}")
PY
}
{
  echo "# Environment steps per hour, preset \`cpu\`, train_ratio 32"; echo
  envs=""; [ -n "${AMPS:-}" ] && envs+="AMPS=\"$AMPS\" "; [ -n "${ALLOCATORS:-}" ] && envs+="ALLOCATORS=\"$ALLOCATORS\" "
  [ -n "${REPEATS:-}" ] && envs+="REPEATS=$REPEATS "; [ -n "${REF:-}" ] && envs+="REF=$REF "; [ -n "${OUT:-}" ] && envs+="OUT=$OUT "
  [ -n "${STARTS:-}" ] && envs+="STARTS=\"$STARTS\" "
  echo "\`${envs}bash benchmarks/throughput.sh DEMOS $STEPS $THREADS\`: CPU $model ($kind), $THREADS threads, one run at a"
  echo "time; a \`train\` of $STEPS RL steps after 20 pre-training updates, timed between its first and last metrics"
  echo "rows in RL (acting, environment and updates; evaluation excluded)."; echo
  echo "| code | wm.amp | malloc | beh.starts | environment steps per hour | steps timed | seconds | peak resident MB |"; echo "|---|---|---|---|---|---|---|---|"
  amps=${AMPS:-false true}
  if [ "$kind" = no_avx512_bf16 ]; then  # bf16 there runs on reference kernels, several times slower: wm.amp=auto picks fp32
    amps=false
  fi
  for rep in $(seq "${REPEATS:-1}"); do
    for amp in $amps; do
      allocs=${ALLOCATORS:-tuned}; cs=$codes; starts=${STARTS:-preset}
      if [ $((rep % 2)) -eq 0 ]; then  # ABBA order
        allocs=$(reversed $allocs); cs=$(reversed $cs); starts=$(reversed $starts)
      fi
      for code in $cs; do for alloc in $allocs; do for start in $starts; do
        run="$TMP/$code-$amp-$alloc-$start-$rep"
        extra=(); [ "$start" = preset ] || extra=(beh.starts="$start")
        mm_of "$code"
        if [ "$code" = ref ]; then  # the code that runs is REF's, not this tree's
          PYTHONPATH="$TMP/ref" "$PY" -P -c "import mmdirector, sys; sys.exit(not mmdirector.__file__.startswith('$TMP/ref/'))" \
            || { echo "throughput.sh: REF's worktree is not what python imports" >&2; exit 1; }
        fi
        MMDIRECTOR_ALLOCATOR=$alloc timed "$run.rss" "${mm[@]}" train env=empty preset=cpu demos="$DEMOS" \
          run="$run" pretrain_updates=20 steps="$STEPS" threads="$THREADS" wm.amp=$amp eval_every=1000000 \
          final_eval_episodes=1 figures=false tensorboard=false "${extra[@]}" > "$run.log" 2>&1
        read -r r n s <<< "$(rate "$run")"
        echo "| $(code_name "$code") | $amp | $alloc | $start | $r | $n | $s | $( [ -s "$run.rss" ] && echo $(( $(tail -1 "$run.rss") / 1024 )) || echo – ) |"
      done; done; done
    done
  done
  if [ "$amps" = false ]; then echo "| | true | | | not measured: no oneDNN bf16 kernels on this CPU (wm.amp=auto trains in fp32 here) | | | |"; fi
} > "$TMP/out.md"
mv "$TMP/out.md" "$out"  # only a whole report replaces the committed one
cat "$out"
