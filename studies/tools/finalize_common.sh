# The steps studies/*/finalize.sh share (sourced from the repository root): the commands, the export
# of a sweep's run folders and the comparisons on evaluation traces.
M=${MMDIRECTOR:-.venv/bin/mmdirector}; PY=${PYTHON:-.venv/bin/python}

# export_runs SWEEP_DIR DEST [REPORT]: the small files of the sweep's run folders (with every tagged
# `mmdirector eval`) into DEST, replacing it; the same `mmdirector report` call's report into REPORT
# (replacing it) where given
export_runs() {
  local tmp rep; tmp=$(mktemp -d); rep=${3:-$tmp/report}
  rm -rf "$rep" && "$M" report dir="$1" out="$rep" export="$tmp/export" >/dev/null
  rm -rf "$2" && cp -r "$tmp/export" "$2" && rm -rf "$tmp"
}

# pair A.npz B.npz: two evaluations on the same start poses (studies/tools/paired_success.py)
pair() { "$PY" studies/tools/paired_success.py "$@" 2>&1 | grep -v "argv\[0\]"; }

# paired TITLE A.npz B.npz: a "## TITLE" line and pair's comparison of A and B
paired() { echo "## $1"; pair "$2" "$3"; }

# export_if FILE SWEEP_DIR DEST [REPORT]: export_runs SWEEP_DIR DEST [REPORT] where FILE exists (the training machine)
export_if() { if [ -f "$1" ]; then export_runs "$2" "$3" "${4:-}"; fi; }

# report_one FOLDER TMP NAME RUNS_DIR HAS_EVAL: reports of one folder of runs; without the 200-episode
# evaluation yet (HAS_EVAL empty), FOLDER/report of the final evaluations only
report_one() {
  if [ -n "$5" ]; then reports "$1" "$2" "$3=$4"; return; fi
  rm -rf "$2" && mkdir -p "$2" && cp -r "$4" "$2/$3"
  "$M" report dir="$2" out="$1/report" >/dev/null && rm -rf "$2"
}

# counts FOLDER TRACES...: FOLDER/failure_counts.txt (with the held base, studies/tools/failure_counts.py)
counts() { local f=$1; shift; "$PY" studies/tools/failure_counts.py --held "$@" 2>&1 | grep -v "argv\[0\]" > "$f/failure_counts.txt"; }

# commas A B ...: "A,B,..." (the comma list of a traces= option; empty arguments left out)
commas() { local IFS=,; echo "$*"; }

# far_arms FOLDER TRACES...: FOLDER/far_arm_selections.txt (`mmdirector analyze far-arm`, one JSON line a file)
far_arms() { local f=$1; shift; "$M" analyze far-arm traces="$(commas "$@")" 2>&1 | grep -v "argv\[0\]" > "$f/far_arm_selections.txt"; }

# first_arms FOLDER TRACES...: FOLDER/first_arm_distance.txt (`mmdirector analyze first-arm`)
first_arms() { local f=$1; shift; "$M" analyze first-arm traces="$(commas "$@")" 2>&1 | grep -v "argv\[0\]" > "$f/first_arm_distance.txt"; }

# near_misses FOLDER TRACES...: FOLDER/near_misses.txt (studies/tools/near_misses.py --list)
near_misses() { local f=$1; shift; "$PY" studies/tools/near_misses.py --list "$@" 2>&1 | grep -v "argv\[0\]\|pybullet build" > "$f/near_misses.txt"; }

# reports FOLDER TMP NAME=RUNS_DIR...: FOLDER/report and FOLDER/report_eval200 (`evaluation=eval`) over
# the runs of several folders of runs, each copied to TMP/NAME (the reports name TMP and NAME/run)
reports() {
  local f=$1 tmp=$2 s; shift 2
  rm -rf "$tmp" && mkdir -p "$tmp"
  for s in "$@"; do cp -r "${s#*=}" "$tmp/${s%%=*}"; done
  "$M" report dir="$tmp" out="$f/report" >/dev/null
  "$M" report dir="$tmp" out="$f/report_eval200" evaluation=eval >/dev/null
  rm -rf "$tmp"
}

# seed2_variant FOLDER SWEEP_DIR NAME "WHAT CHANGED" "BASELINE": the results folder of one MMDirector
# seed 2 ObstacleBase run with one thing changed against ../sweep_obase30k_far_s2 (BASELINE names that
# run's setting): runs/, reports, paired.txt against it and Director seed 2 (final 50 and, once
# evaluated, the 200 further episodes), failure_counts.txt, far_arm_selections.txt, first_arm_distance.txt
# and, once evaluated, near_misses.txt (its failed arm stages replayed, studies/tools/near_misses.py)
seed2_variant() {
  local f=$1 a=$2 name=$3 what=$4 base=$5 u ev p d
  u=$f/runs/obstacle_base_mmdirector_s2/eval_traces
  p=studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces
  d=studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces
  export_if "$a/obstacle_base_mmdirector_s2/final_eval.json" "$a" "$f/runs"
  ev=$(ls "$u"/eval_*.npz 2>/dev/null | head -1 || true)  # the 200 further episodes, once evaluated
  report_one "$f" "/tmp/$name" "$name" "$f/runs" "$ev"  # this run alone: a report pools one agent's runs as seeds
  {
    paired "MMDirector seed 2, $what, final 50 (the same start poses)" $p/final_00030000.npz $u/final_*.npz
    paired "Director seed 2 against this run, final 50" $d/final_00030000.npz $u/final_*.npz
    if [ -n "$ev" ]; then
      paired "MMDirector seed 2 ($base) against this run, 200 further episodes (the same start poses)" \
        $p/eval_00030000.npz "$ev"
      paired "Director seed 2 against this run, 200 further episodes" $d/eval_00030000.npz "$ev"
    fi
  } > "$f/paired.txt"
  counts "$f" $u/*.npz
  far_arms "$f" $u/final_*.npz $ev
  first_arms "$f" $u/final_*.npz $ev $p/final_00030000.npz $p/eval_00030000.npz
  if [ -n "$ev" ]; then near_misses "$f" "$ev" "$p/eval_00030000.npz"; fi
}

# The ObstacleBase runs at 30000 steps with probes and far misses that a changed-demo run is paired with
# (the same start poses): MMDirector seed s on the default demos (DEFAULT_TRACES[s]) and Director seed s
# (DIRECTOR_TRACES[s], seeds 0-2)
DEFAULT_TRACES=(studies/sweep_obase30k_far/runs/obstacle_base_mmdirector_s0/eval_traces
                studies/sweep_obase30k_far2/runs/obstacle_base_mmdirector_s1/eval_traces
                studies/sweep_obase30k_far_s2/runs/obstacle_base_mmdirector_s2/eval_traces)
DIRECTOR_TRACES=([0]=studies/sweep_obase30k_far2/director_s0/obstacle_base_director_s0/eval_traces
                 [1]=studies/sweep_obase30k_dir_s1/runs/obstacle_base_director_s1/eval_traces
                 [2]=studies/sweep_obase30k_far_s2_director/runs/obstacle_base_director_s2/eval_traces)

# pair_seeds TEMPLATE WHAT [--baseline BASE_TEMPLATE BASE_NAME] SEED...: to stdout, each seed's final 50
# and 200 further episodes at 30000 steps (TEMPLATE: its eval_traces folder, {s} standing for the seed; a
# seed or evaluation not there yet is left out) paired with the same seed on the default demos (or, with
# --baseline, the run of BASE_TEMPLATE, named BASE_NAME in the titles; an empty BASE_TEMPLATE keeps the
# default demos and only renames them) and with Director of that seed where
# there is one (WHAT names this run's setting in the titles); fills the arrays traces (this run's files),
# others (the baseline's files, in the same order), evals and default_evals (the 200-episode ones)
pair_seeds() {
  local template=$1 what=$2 base="" name="default demos" s e u d title; shift 2
  if [ "${1:-}" = --baseline ]; then base=$2 name=$3; shift 3; fi
  traces=() others=() evals=() default_evals=()
  for s in "$@"; do
    u=${template//\{s\}/$s}
    if [ -n "$base" ]; then d=${base//\{s\}/$s}; else d=${DEFAULT_TRACES[$s]}; fi
    [ -d "$u" ] || continue
    for e in final eval; do
      [ -f "$u/${e}_00030000.npz" ] || continue
      title=$([ $e = final ] && echo "final 50" || echo "200 further episodes")
      paired "seed $s: $name against $what, $title (the same start poses)" "$d/${e}_00030000.npz" "$u/${e}_00030000.npz"
      if [ -n "${DIRECTOR_TRACES[$s]:-}" ] && [ "$(realpath "${DIRECTOR_TRACES[$s]}")" != "$(realpath "$u")" ]; then  # not a Director run with itself
        paired "seed $s: Director against $what, $title" "${DIRECTOR_TRACES[$s]}/${e}_00030000.npz" "$u/${e}_00030000.npz"
      fi
      traces+=("$u/${e}_00030000.npz") others+=("$d/${e}_00030000.npz")
      if [ $e = eval ]; then evals+=("$u/eval_00030000.npz") default_evals+=("$d/eval_00030000.npz"); fi
    done
  done
}

# variant FOLDER SWEEP_DIR AGENT WHAT BASE_NAME SEED...: the results folder FOLDER of the ObstacleBase runs
# (30000 steps, probes and far misses, default demos) of AGENT in SWEEP_DIR with one thing changed (WHAT, in
# the titles) against MMDirector of the same seeds (BASE_NAME names its setting): runs/ (the finished ones),
# the reports, paired.txt (pair_seeds: against that MMDirector and Director of the seed), failure_counts.txt,
# far_arm_selections.txt, first_arm_distance.txt and, once evaluated on 200 episodes, near_misses.txt.
# Rerun once more of it has finished.
variant() {
  local f=$1 a=$2 agent=$3 what=$4 base=$5 r ev name; shift 5
  name=$(basename "$f")
  if ls "$a"/obstacle_base_"${agent}"_s*/final_eval.json >/dev/null 2>&1; then
    export_runs "$a" "$f/runs"
    for r in "$f"/runs/obstacle_base_*; do [ -f "$r/final_eval.json" ] || rm -rf "$r"; done  # still training
  fi
  [ -d "$f/runs" ] || { echo "$f: no finished run yet"; return 0; }
  ev=$(ls "$f"/runs/obstacle_base_"${agent}"_s*/eval_traces/eval_*.npz 2>/dev/null | head -1 || true)
  report_one "$f" "/tmp/$name" "$name" "$f/runs" "$ev"
  pair_seeds "$f/runs/obstacle_base_${agent}_s{s}/eval_traces" "$what" --baseline "" "$base" "$@" > "$f/paired.txt"
  counts "$f" "${traces[@]}" "${others[@]}"
  far_arms "$f" "${traces[@]}" "${others[@]}"
  first_arms "$f" "${traces[@]}" "${others[@]}"
  if [ ${#evals[@]} -gt 0 ]; then near_misses "$f" "${evals[@]}" "${default_evals[@]}"; fi
}

# failures_md FILE SCRIPT RUN=NAME...: FILE, the failures of each run's final 50 episodes (`mmdirector
# analyze failures held=true` on its last final_*.npz), SCRIPT naming the finalize.sh that wrote it
failures_md() {
  local file=$1 script=$2 spec; shift 2
  { echo "# Failures of the final 50 episodes"; echo
    echo "\`mmdirector analyze failures held=true traces=RUN/eval_traces/final_*.npz\` ($script)"; echo
    echo '```'
    for spec in "$@"; do
      echo "${spec#*=}: $("$M" analyze failures held=true traces=$(ls "${spec%%=*}"/eval_traces/final_*.npz | tail -1))"
    done
    echo '```'; } > "$file"
}

# approach_md FOLDER RUN=NAME...: FOLDER/approach.md and approach.png, how near each run's base comes to
# the goal over training (`mmdirector analyze approach`). STEM=approach_x names the files otherwise and
# TITLE=" (x)" ends the heading (both from the caller's environment, e.g. `STEM=... approach_md ...`).
approach_md() {
  local f=$1 specs stem=${STEM:-approach}; shift
  specs=$(commas "$@")
  { echo "# How near each base comes to the goal${TITLE:-}"; echo
    echo "\`mmdirector analyze approach runs=$specs out=$f/$stem.png\`"; echo
    echo "![closest approach over training]($stem.png)"; echo
    "$M" analyze approach runs="$specs" out="$f/$stem.png" | grep -v '^wrote '; } > "$f/$stem.md"
}
