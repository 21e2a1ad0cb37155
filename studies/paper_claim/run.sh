#!/usr/bin/env bash
# The paper's claim under its own losses: one declared sweep grid (issue 51, tier 1), Empty, seed 0,
# 30000 steps, preset cpu, recipes paper and assisted, MMDirector, Director and DreamerV2.
# Rerunning resumes (and skips finished runs). AGENTS / RECIPES / PARALLEL narrow or widen it, e.g.
#   AGENTS=mmdirector,director RECIPES=paper bash studies/paper_claim/run.sh   # what this sitting ran
set -euo pipefail
cd "$(dirname "$0")/../.."
M=${MMDIRECTOR:-.venv/bin/mmdirector}
"$M" sweep agents="${AGENTS:-mmdirector,director,dreamerv2}" envs=empty seeds="${SEEDS:-0}" \
  recipes="${RECIPES:-paper,assisted}" out=runs/sweep_paper_empty parallel="${PARALLEL:-2}" \
  train.steps=30000 protocol=false
