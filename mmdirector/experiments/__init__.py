"""Experiments over many training runs: `mmdirector sweep` (a grid of train runs on this machine or
on a Ray cluster) and `mmdirector report` (the paper's curves, maps and tables from run folders).

sweep.py     the grid, the sweep folder and its status file, skip / resume / retry
runners.py   how a run's command executes: local processes or Ray tasks, each with its log
runs.py      reading run folders (config, evaluations, traces, reachability map)
metrics.py   the numbers of the report: curves on a common budget, Table II, failures, oracle
paper.py     the paper's published Table II
plots.py     the report's figures
report.py    `mmdirector report`: the files of SWEEP_DIR/report/ and index.html
"""
