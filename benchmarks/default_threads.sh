#!/usr/bin/env bash
# Two `mmdirector train` runs side by side with the default threads=0 (mmdirector/cores.py: the second
# sees the first and takes its share of the cores; beside another run OpenMP's idle threads sleep):
# how much slower is each than the same run alone? The target (issue 54): no more than 2.5x.
# A cpu-preset run of UPDATES pre-training updates and no RL, on a demo folder of the user's:
#
#     bash benchmarks/default_threads.sh DEMOS [UPDATES]     # writes results/default_threads.md
set -euo pipefail
cd "$(dirname "$0")/.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
DEMOS=$1; UPDATES=${2:-30}
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
run() { "$M" train env=empty preset=cpu demos="$DEMOS" run="$TMP/$1" pretrain_updates="$UPDATES" steps=0 \
          eval_episodes=1 final_eval_episodes=1 figures=false tensorboard=false > "$TMP/$1.log" 2>&1; }
t0=$(date +%s.%N); run alone; t1=$(date +%s.%N)
( run a; date +%s.%N > "$TMP/a.end" ) & sleep 2; ( run b; date +%s.%N > "$TMP/b.end" ) & wait
tb0=$(echo "$t1 + 2" | bc)
alone=$(echo "$t1 - $t0" | bc); a=$(echo "$(cat "$TMP/a.end") - $t1" | bc); b=$(echo "$(cat "$TMP/b.end") - $tb0" | bc)
. benchmarks/_cpu.sh; kind=$( [ "$cpu_kind" = avx512_bf16 ] && echo "AVX-512 BF16" || echo "no AVX-512 BF16")
{
  echo "# Two default runs side by side (threads=0)"; echo
  echo "\`bash benchmarks/default_threads.sh DEMOS $UPDATES\` on $(nproc) cores ($kind): a cpu-preset \`train\` of"
  echo "$UPDATES pre-training updates and no RL (start-up, demo loading and two 1-episode evaluations included)."; echo
  echo "| run | seconds | against alone |"; echo "|---|---|---|"
  echo "| alone | $alone | 1.00x |"
  echo "| first of two (started first, all cores) | $a | $(echo "scale=2; $a / $alone" | bc)x |"
  echo "| second of two (started 2 s later: its share of the cores) | $b | $(echo "scale=2; $b / $alone" | bc)x |"
  echo; grep -h "note: .*other mmdirector run" "$TMP/b.log" | head -1 | sed 's/^/The second run said: /'
} > results/default_threads.md
cat results/default_threads.md
