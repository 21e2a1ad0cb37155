#!/usr/bin/env bash
# The paper's claim under its own losses (issue 51): declared sweep grids, Empty, seed 0, preset cpu.
# Rerunning resumes (and skips finished runs). PART picks the grid:
#   tier1 (default): 30000 steps, recipes paper and assisted, MMDirector, Director and DreamerV2;
#                    AGENTS / RECIPES / PARALLEL narrow or widen it, e.g.
#                    AGENTS=mmdirector,director RECIPES=paper bash studies/paper_claim/run.sh
#   de_no:  the rebuilt ablations (no stage goal in any input): de under both recipes, no under paper;
#           30000 steps, one run at a time on one thread, wm.amp=true (runs/sweep_bf16, beside tier 1's bf16 runs)
#   tier3:  recipe paper, 100000 steps, MMDirector, Director and DreamerV2 one after the other on one
#           thread (runs/tier3; wm.amp=auto, bf16 on CPUs with AVX-512 BF16)
#   paper_mi: recipe paper plus the manager's imitation (the paper's ObstacleBase term) on Empty,
#           MMDirector and Director, 30000 steps, one at a time on one thread (runs/paper_mi, with
#           runs/sweep_paper_empty's demos: cp -al runs/sweep_paper_empty/demos runs/paper_mi/); seed 1
#           beside it in its own folder: SEEDS=1 OUT=runs/paper_mi_s1 (demos linked the same way)
#   obase:  tier 2's ObstacleBase under recipe paper, seed 0, 30000 steps, one at a time on one thread
#           (runs/paper_obase): the sweep's protocol adds director_relaxed and dreamerv2_relaxed
#           (collision -0.01), and the paper's ObstacleBase protocol gives mmdirector, director and
#           director_relaxed the manager's imitation
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
case "${PART:-tier1}" in
  tier1)
    "$M" sweep agents="${AGENTS:-mmdirector,director,dreamerv2}" envs=empty seeds="${SEEDS:-0}" \
      recipes="${RECIPES:-paper,assisted}" out=runs/sweep_paper_empty parallel="${PARALLEL:-2}" \
      train.steps=30000 protocol=false ;;
  de_no)
    "$M" sweep agents=de,no envs=empty seeds=0 recipes=paper,assisted out=runs/sweep_bf16 parallel=1 \
      train.threads=1 train.wm.amp=true protocol=false only=empty_de_assisted_s0,empty_de_paper_s0,empty_no_paper_s0 ;;
  tier3)
    "$M" sweep agents=mmdirector,director,dreamerv2 envs=empty seeds=0 recipes=paper out=runs/tier3 parallel=1 \
      train.threads=1 train.steps=100000 protocol=false ;;
  paper_mi)
    "$M" sweep agents=mmdirector,director envs=empty seeds="${SEEDS:-0}" recipes=paper out="${OUT:-runs/paper_mi}" parallel=1 \
      train.threads=1 train.steps=30000 train.beh.manager_imitation=1.0 protocol=false ;;
  obase)
    "$M" sweep agents=mmdirector,director,dreamerv2 envs=obstacle_base seeds="${SEEDS:-0}" recipes=paper \
      out="${OUT:-runs/paper_obase}" parallel=1 train.threads=1 train.steps=30000 protocol=true ;;
  *) echo "PART must be tier1, de_no, tier3, paper_mi or obase, got '$PART'" >&2; exit 2 ;;
esac
