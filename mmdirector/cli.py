"""The `mmdirector` command: `mmdirector COMMAND key=value ...`.

Every command takes its options as key=value pairs (nested options with dots), parsed into the
command's typed options dataclass; `mmdirector COMMAND --help` lists them with their defaults.
A command in POSITIONAL also takes one bare word first, the value of the option it names
(`mmdirector analyze selection run=...` is `mmdirector analyze what=selection run=...`).
Commands are imported lazily so that `mmdirector --help` does not import torch.
"""
from __future__ import annotations

import importlib
import os
import sys


from mmdirector.config import ConfigError, check_folder_options, describe, override, parse_args

# name -> (module, options dataclass, function, one-line help)
COMMANDS = {
    "render": ("mmdirector.sim.pictures", "RenderOptions", "render_command",
               "render every environment (overview, camera RGB and depth, reachability map) to PNG/GIF"),
    "demos": ("mmdirector.demos.collect", "DemoOptions", "demos_command",
              "collect two-stage expert demonstrations (and probe episodes) into a dataset folder"),
    "show-demos": ("mmdirector.demos.show", "ShowDemosOptions", "show_demos_command",
                   "GIF of a few demos and a top-down plot of all base paths over the reachability map"),
    "train": ("mmdirector.train.loop", "TrainOptions", "train_command",
              "pre-train on demonstrations, then RL; evaluates, writes figures, resumes when rerun"),
    "eval": ("mmdirector.train.loop", "EvalOptions", "eval_command",
             "evaluate the latest checkpoint of a training run (metrics, traces, figures)"),
    "pretrain": ("mmdirector.worldmodel.pretrain", "PretrainOptions", "pretrain_command",
                 "pre-train the world model on demonstrations and report prediction quality"),
    "sweep": ("mmdirector.experiments.sweep", "SweepOptions", "sweep_command",
              "a grid of agents x envs x seeds of train runs (local processes or Ray); skips finished, resumes"),
    "report": ("mmdirector.experiments.report", "ReportOptions", "report_command",
               "curves, arm-selection maps, Table II, failures, ablations of a sweep folder -> report/index.html"),
    "reproduce": ("mmdirector.experiments.reproduce", "ReproduceOptions", "reproduce_command",
                  "the paper's comparison as one declared grid (sweep), its canonical results -> results/paper/"),
    "analyze": (None, None, None, "analyze NAME ...: selection, paired, failures, far-arm, first-arm, "
                                  "selection-sequences, compare, approach, demo-stats, wm-quality (`mmdirector analyze` lists them)"),
}
# `mmdirector analyze NAME`: name -> (module, options dataclass, function, one-line help)
ANALYSES = {
    "selection": ("mmdirector.experiments.selection", "AnalyzeOptions", "analyze_command",
                  "the agent's arm selection at fixed base poses, scored against the oracle (run=RUN or runs=A,B out=DIR)"),
    "paired": ("mmdirector.experiments.analyses", "PairedOptions", "paired_command",
               "two evaluations on the same start poses: successes, the episodes only one solved, the sign test"),
    "failures": ("mmdirector.experiments.analyses", "FailuresOptions", "failures_command",
                 "the paper's failure breakdown of evaluation traces files (held=true: held base, stalled arm)"),
    "far-arm": ("mmdirector.experiments.analyses", "FarArmOptions", "far_arm_command",
                "the arm selections at 0.8 m or more from the goal in traces files, and which the oracle accepts"),
    "first-arm": ("mmdirector.experiments.analyses", "FirstArmOptions", "first_arm_command",
                  "success by the base-goal distance of the first arm selection (yaw=true: and by its aim)"),
    "selection-sequences": ("mmdirector.experiments.analyses", "SelectionSequencesOptions", "selection_sequences_command",
                            "each evaluation episode's selections as one line of characters, failures by shape"),
    "compare": ("mmdirector.experiments.analyses", "CompareOptions", "compare_command",
                "several training runs' success curves on one plot (out=PNG runs=A=label,B)"),
    "approach": ("mmdirector.experiments.analyses", "ApproachOptions", "approach_command",
                 "how near each run's base comes to the goal over its evaluations (the base policy's part of a failure)"),
    "demo-stats": ("mmdirector.experiments.analyses", "DemoStatsOptions", "demo_stats_command",
                   "the demonstration table of a folder of datasets (root=), or the expert's hand-over (handover=)"),
    "wm-quality": ("mmdirector.experiments.wm_quality", "WmQualityOptions", "wm_quality_command",
                   "a run's reward / collision predictions on held-out demos and probes (run=RUN demos=DIR|split)"),
}


def _load(entry):
    module, opts, fn, _ = entry
    mod = importlib.import_module(module)
    return getattr(mod, opts), getattr(mod, fn)


def analyses_usage() -> str:
    lines = ["usage: mmdirector analyze NAME [key=value ...]", "", "analyses:"]
    width = max(map(len, ANALYSES)) + 1
    lines += [f"  {n:<{width}} {h}" for n, (_, _, _, h) in ANALYSES.items()]
    lines += ["", "`mmdirector analyze NAME --help` lists an analysis' options."]
    return "\n".join(lines)


def usage() -> str:
    lines = ["usage: mmdirector COMMAND [key=value ...]", "", "commands:"]
    lines += [f"  {n:<12} {h}" for n, (_, _, _, h) in COMMANDS.items()]
    lines += ["", "Every option is written key=value (nested: a.b=value). "
              "`mmdirector COMMAND --help` lists a command's options."]
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"mmdirector: unknown command {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    entry = COMMANDS[name]
    if name == "analyze":  # `mmdirector analyze NAME ...`
        if not rest or rest[0] in ("-h", "--help"):
            print(analyses_usage())
            return 0 if rest else 2
        if rest[0] not in ANALYSES:
            print(f"mmdirector analyze: unknown analysis {rest[0]!r}\n\n{analyses_usage()}", file=sys.stderr)
            return 2
        entry, name, rest = ANALYSES[rest[0]], f"analyze {rest[0]}", rest[1:]
    if name in ("train", "pretrain", "eval") or name.startswith("analyze"):  # (a sweep's runs are `train`s of their own)
        from mmdirector.cores import keep_freed_memory
        keep_freed_memory()  # large freed tensors stay in the heap instead of coming back as fresh pages
    if name in ("train", "pretrain", "eval") and "OMP_WAIT_POLICY" not in os.environ:
        from mmdirector.cores import other_runs
        if other_runs():  # beside other runs, idle OpenMP threads sleep instead of spinning on shared cores
            os.environ["OMP_WAIT_POLICY"] = "PASSIVE"  # read when torch loads, below
    opts_cls, fn = _load(entry)
    if any(a in ("-h", "--help") for a in rest):
        print(f"usage: mmdirector {name} [key=value ...]\n\n{entry[3]}\n\noptions:")
        print("\n".join(describe(opts_cls)))
        return 0
    try:
        opts = override(opts_cls(), parse_args(rest))
        check_folder_options(opts)
    except ConfigError as e:
        print(f"mmdirector {name}: {e}", file=sys.stderr)
        return 2
    try:
        result = fn(opts)
    except Exception as e:
        if not isinstance(e, _input_errors()):
            raise
        print(f"mmdirector {name}: {e}", file=sys.stderr)
        return 2
    return int(result or 0)


def _input_errors() -> tuple:
    """The errors that mean bad input, each naming its file, key or value (a one-line message and
    exit 2, no traceback): ConfigError, and a damaged episode file (EpisodeError) or checkpoint
    (CheckpointError) found while a command reads its input, where the command's module loaded them."""
    found = [ConfigError]
    for module, name in (("mmdirector.data.episodes", "EpisodeError"), ("mmdirector.checkpoint", "CheckpointError")):
        if module in sys.modules:
            found.append(getattr(sys.modules[module], name))
    return tuple(found)


if __name__ == "__main__":
    sys.exit(main())
