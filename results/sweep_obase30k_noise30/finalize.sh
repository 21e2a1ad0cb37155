#!/usr/bin/env bash
# Collects the MMDirector ObstacleBase runs on demos with arm noise (README.md has the commands; seeds 1
# and 0 in one sweep folder) into runs/ (the finished ones) and writes the reports beside Director seeds 0
# and 2, the paired comparisons with the same seed on the default demos and with Director seed 0 (the
# same start poses), the failure counts, the far arm selections, the first-arm distances and, once
# evaluated on 200 episodes, the near misses with the steps left; the demos' arm actions where the demo
# folders are (the training machine). Run from the repository root; rerun once more of it has finished.
set -euo pipefail
source scripts/finalize_common.sh
F=results/sweep_obase30k_noise30
A=runs/sweep_obase30k_noise30
DIR0=results/sweep_obase30k_far2/director_s0
if [ -f $A/obstacle_base_mmdirector_s1/final_eval.json ]; then
  export_runs $A $F/runs
  for r in $F/runs/obstacle_base_*; do [ -f $r/final_eval.json ] || rm -rf $r; done  # still training
fi
reports $F /tmp/noise30 noise30=$F/runs director_s0=$DIR0 director_s2=results/sweep_obase30k_far_s2_director/runs
# the same seed on the default demos: seed 0 ../sweep_obase30k_far, seed 1 ../sweep_obase30k_far2
default=(results/sweep_obase30k_far/runs/obstacle_base_mmdirector_s0/eval_traces results/sweep_obase30k_far2/runs/obstacle_base_mmdirector_s1/eval_traces)
d0=$DIR0/obstacle_base_director_s0/eval_traces
traces=() evals=() others=()
{
  for s in 1 0; do
    u=$F/runs/obstacle_base_mmdirector_s$s/eval_traces
    [ -d $u ] || continue
    for e in final eval; do
      [ -f $u/${e}_00030000.npz ] || continue
      what=$([ $e = final ] && echo "final 50" || echo "200 further episodes")
      paired "seed $s: default demos against demos with arm noise (here), $what (the same start poses)" \
        ${default[$s]}/${e}_00030000.npz $u/${e}_00030000.npz
      if [ $s = 0 ]; then paired "seed 0: Director against MMDirector on demos with arm noise, $what" $d0/${e}_00030000.npz $u/${e}_00030000.npz; fi
      traces+=($u/${e}_00030000.npz) others+=(${default[$s]}/${e}_00030000.npz)
      if [ $e = eval ]; then evals+=($u/eval_00030000.npz ${default[$s]}/eval_00030000.npz); fi
    done
  done
} > $F/paired.txt
counts $F "${traces[@]}"
far_arms $F "${traces[@]}" "${others[@]}"
"$PY" scripts/first_arm_distance.py "${traces[@]}" "${others[@]}" 2>&1 | grep -v "argv\[0\]" > $F/first_arm_distance.txt
if [ ${#evals[@]} -gt 0 ]; then near_misses $F "${evals[@]}"; fi
if [ -d data/demos/obase_noise30 ] && [ -d data/demos/obase_default ]; then
  "$PY" scripts/demo_stats.py --handover data/demos/obase_default data/demos/obase_noise30 > $F/demo_handover.txt
fi
