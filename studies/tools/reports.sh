#!/usr/bin/env bash
# Rewrites every study report under studies/ from the run folders committed beside it (final and
# `mmdirector eval` traces are committed with the runs), e.g. after a change to `mmdirector report`.
# The commands are the ones in each studies/*/README.md; studies/sweep_empty/report.md predates
# the exported run folders and is left as it is.
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
report() { echo "report: $*" >&2; "$M" report "$@" >/dev/null; }
# /tmp/s0mod, /tmp/both, /tmp/ob_s0, /tmp/abl_all, /tmp/du_all, /tmp/oa01 and /tmp/obfc: the folders of the READMEs' commands (the reports name the folder they read)
TMP="/tmp/s0mod /tmp/both /tmp/ob_s0 /tmp/abl_all /tmp/du_all /tmp/oa01 /tmp/obfc"
rm -rf $TMP
trap 'rm -rf $TMP' EXIT

for s in sweep_empty30k sweep_empty30k_fix sweep_empty30k_mod sweep_empty30k_r78 sweep_empty30k_u2 sweep_empty30k_v2 \
         sweep_empty30k_v3 sweep_oarm30k sweep_oarm30k_v2 sweep_oarm30k_probes sweep_obase30k sweep_obase30k_probes \
         sweep_obase_u2 sweep_room20k sweep_oarm30k_s1 sweep_obase30k_far; do
  report dir=studies/$s/runs out=studies/$s/report
done
for s in sweep_oarm30k_v2 sweep_oarm30k_probes sweep_obase_u2 sweep_room20k sweep_oarm30k_s1 sweep_obase30k_far; do
  report dir=studies/$s/runs out=studies/$s/report_eval200 evaluation=eval
done
mkdir /tmp/s0mod && cp -r studies/sweep_empty30k_v2/runs/empty_* studies/sweep_empty30k_mod/runs/empty_modified_s0 /tmp/s0mod/
report dir=/tmp/s0mod out=studies/sweep_empty30k_mod/report_seed0_eval200 evaluation=eval
mkdir /tmp/both && cp -r studies/sweep_empty30k_v2/runs /tmp/both/s0 && cp -r studies/sweep_empty30k_v3/runs /tmp/both/s1
report dir=/tmp/both out=studies/sweep_empty30k_v3/report_seeds01
report dir=/tmp/both out=studies/sweep_empty30k_v3/report_seeds01_eval200 evaluation=eval
# ObstacleBase's 200-episode report: seed 0 only (MMDirector seed 1 has no 200-episode evaluation)
mkdir /tmp/ob_s0 && cp -r studies/sweep_obase30k/runs/obstacle_base_*_s0 studies/sweep_obase30k/runs/sweep.json /tmp/ob_s0/
report dir=/tmp/ob_s0 out=studies/sweep_obase30k/report_eval200 evaluation=eval
mkdir /tmp/abl_all && cp -r studies/sweep_empty30k_v2/runs/empty_* studies/sweep_empty30k_abl/runs/empty_flat_s0 studies/sweep_empty30k_abl/runs/empty_explore_s0 /tmp/abl_all/
report dir=/tmp/abl_all out=studies/sweep_empty30k_abl/report
report dir=/tmp/abl_all out=studies/sweep_empty30k_abl/report_eval200 evaluation=eval
mkdir /tmp/du_all && cp -r studies/sweep_empty30k_v2/runs/empty_* studies/sweep_empty30k_demouse/runs/empty_dg_s0 /tmp/du_all/
report dir=/tmp/du_all out=studies/sweep_empty30k_demouse/report
mkdir /tmp/oa01 && cp -r studies/sweep_oarm30k_v2/runs /tmp/oa01/s0 && cp -r studies/sweep_oarm30k_s1/runs /tmp/oa01/s1
report dir=/tmp/oa01 out=studies/sweep_oarm30k_s1/report_seeds01
report dir=/tmp/oa01 out=studies/sweep_oarm30k_s1/report_seeds01_eval200 evaluation=eval
mkdir -p /tmp/obfc/base && cp -r studies/sweep_obase30k/runs/obstacle_base_{director,director_relaxed,dreamerv2,dreamerv2_relaxed}_s0 \
  studies/sweep_obase30k/runs/sweep.json /tmp/obfc/base/ && cp -r studies/sweep_obase30k_far/runs /tmp/obfc/far
report dir=/tmp/obfc out=studies/sweep_obase30k_far/report_vs_baselines
report dir=/tmp/obfc out=studies/sweep_obase30k_far/report_vs_baselines_eval200 evaluation=eval
# studies/sweep_obase30k_far2: seeds 0 and 1 (its finalize.sh, which also writes the comparisons)
bash studies/sweep_obase30k_far2/finalize.sh
# later folders with a finalize.sh of their own (reports and comparisons from the committed runs)
for f in sweep_obase30k_far_s2 sweep_obase30k_far_s2_director sweep_empty30k_de sweep_obase30k_far_s2_mod sweep_obase30k_far_s2_dv2 sweep_obase45k_far_s2 sweep_obase30k_far_s2_u2 \
         sweep_obase30k_far_s2_r78 sweep_empty30k_no sweep_obase30k_far_s2_r60 \
         sweep_obase30k_far_r60 sweep_obase30k_noise30 sweep_obase30k_noise30_wts0 sweep_obase30k_sd90 \
         sweep_obase30k_mod_s0 sweep_obase30k_ae6 sweep_obase30k_de_s0 sweep_obase30k_dir_s1 \
         sweep_obase30k_dv2_s1 sweep_obase30k_dv2_s0 sweep_obase30k_wts10_s1 sweep_obase30k_wts10_s0 obase30k_far_seeds012 sweep_obase30k_init; do
  bash studies/$f/finalize.sh
done
