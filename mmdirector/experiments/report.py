"""`mmdirector report dir=SWEEP_DIR`: the paper's evaluation from a folder of train runs.

Writes into SWEEP_DIR/report/ (or out=):

  index.html                  everything below on one page (images relative, tables inline)
  report.md                   the same text and tables in markdown
  runs.csv                    every run folder found: env, agent, recipe, seed, start area, budget, evaluation, success
  success_<env>.png           success-rate curves, one line per agent, all cut to the smallest common budget
  arm_selections_<env>.png    base placements of the arm selections (successful evaluation trajectories)
  table2.md, table2.csv       Table II with the counts behind each value and the paper's numbers beside ours
  failures.md, failures.csv   the failed evaluation episodes split by cause (the traces' oracle flags)
  start_areas.md, .csv        an agent across start areas (the modified model), start_areas_<env>_<agent>.png
  ablation_<env>.png          progress vs exploration reward, hierarchical vs flat
  oracle.md, oracle.csv       precision / recall of the arm selections against the oracle, oracle_<env>.png

Runs of different recipes (train's recipe=) are different experiments: with more than one in the
folder, each recipe's sections (from the curves on) are written into recipe_<name>/, titled with the
recipe, and table2.md/.csv at the top hold every recipe's rows. Each recipe's first section lists
the choices of this implementation (BehaviorConfig's (ours) options) its runs make.

With export=DEST it also copies each run folder's small files (runs.export_runs) into DEST: the
report of DEST is the same, and DEST copied into a sweep folder on another machine makes the
sweep skip those finished runs. This is how results/ carries a sweep.

The main sections use the runs from the paper's main start area (far); Table II, the maps, the
failures and the oracle agreement use each run's final evaluation (with evaluation=eval: its
latest `mmdirector eval` where it has one), so unfinished runs appear in the curves only. A section
without its runs says so instead of failing.
"""
from __future__ import annotations

import html
import json
import os
from dataclasses import dataclass, field

import numpy as np

from mmdirector.behavior.config import EVALUATION_OPTIONS
from mmdirector.config import ConfigError
from mmdirector import paper
from mmdirector.experiments import metrics, plots
from mmdirector.experiments.runs import export_runs, load_runs
from mmdirector.experiments.tables import Table
from mmdirector.train.configuration import RECIPES, ours_choices

MAIN_AREA = "far"
AGENT_ORDER = ("mmdirector", "director", "director_relaxed", "dreamerv2", "dreamerv2_relaxed", "de", "dg", "no", "flat",
               "explore", "modified")
ABLATIONS = (("progress vs exploration reward", "explore"), ("hierarchical vs flat", "flat"))


@dataclass(frozen=True)
class ReportOptions:
    dir: str = field(default="runs/sweep", metadata={"help": "sweep folder, or any folder holding run folders"})
    out: str = field(default="", metadata={"help": "output folder; default <dir>/report"})
    near: float = field(default=paper.NEAR_GOAL_M, metadata={"help": "base-goal 2-D distance [m] of a near arm selection"})
    few: int = field(default=20, metadata={"help": "mark a share computed from fewer arm selections than this"})
    maps: bool = field(default=True, metadata={"help": "compute the oracle's reachability map of an environment whose "
                                                        "runs have none (tens of seconds each; cached in the report)"})
    evaluation: str = field(default="final", metadata={"help": "the evaluation behind the tables, maps and failures: "
                                                                "final (the training run's) or eval (each finished "
                                                                "run's latest `mmdirector eval`: more episodes, other "
                                                                "start poses; the final one where a run has none)"})
    export: str = field(default="", metadata={"help": "also copy every run's small files (options, evaluations, final "
                                                      "traces, figures; no checkpoints or episodes) into this folder: "
                                                      "a report of it is the same, and a sweep folder it is copied "
                                                      "into skips those runs"})


@dataclass
class Section:
    title: str
    text: list = field(default_factory=list)    # paragraphs
    images: list = field(default_factory=list)  # file names in the report folder
    tables: list = field(default_factory=list)  # Table


def _agent_key(agent):
    return (AGENT_ORDER.index(agent), "") if agent in AGENT_ORDER else (len(AGENT_ORDER), agent)


def _group(runs, key) -> dict:
    out = {}
    for r in runs:
        out.setdefault(key(r), []).append(r)
    return out


def by_env_agent(runs) -> dict:
    """{env: {agent: [runs]}}, agents in the paper's order."""
    out = {}
    for env, rs in sorted(_group(runs, lambda r: r.env).items()):
        agents = _group(rs, lambda r: r.agent)
        out[env] = {a: agents[a] for a in sorted(agents, key=_agent_key)}
    return out


def _done(runs):
    return [r for r in runs if r.final is not None and r.trace is not None]


def _title(agent):
    return paper.AGENT_TITLES.get(agent, agent)


# ------------------------------------------------------------------------------------ sections
def _evaluation(r) -> str:
    """The evaluation read, with the options of a `mmdirector eval` that changed the policy."""
    changed = [f"{k}={r.result[k]}" for k in EVALUATION_OPTIONS if r.evaluation == "eval" and k in r.result]
    return r.evaluation + (f" ({', '.join(changed)})" if changed else "")


# options that make runs of one agent in one environment different experiments, not seeds
COMPARED_OPTIONS = ("steps", "preset", "pretrain_updates", "demos", "probes", "episode_length", "train_ratio")


def runs_section(root, runs, near: float, left_out=(), skipped=()) -> Section:
    s = Section("Runs")
    rows = []
    for r in runs:
        st = metrics.selection_stats([r], near) if r.final and r.trace is not None else {}
        rows.append([r.name, r.env, r.agent, r.recipe, r.seed, r.start_area, r.budget, _evaluation(r) if r.final else None,
                     (len(r.trace["success"]) if r.trace is not None else "?") if r.final else
                     "corrupt final_eval.json" if r.final_corrupt else "unfinished",
                     r.result.get("success_rate") if r.final else None, st.get("arm_selections"),
                     st.get("arm_near_mean"), st.get("arm_near_share")])
    s.tables.append(Table(["run", "env", "agent", "recipe", "seed", "start area", "evaluated steps", "evaluation",
                           "episodes", "success", "arm selections", "near share", "pooled near share"], rows))
    unfinished = [r.name for r in runs if r.final is None and not r.final_corrupt]
    corrupt = [r.name for r in runs if r.final_corrupt]
    finished = len(runs) - len(unfinished) - len(corrupt)
    s.text.append(f"{len(runs) + len(skipped)} run folders below {root}; {finished} with a final evaluation."
                  + (f" Unfinished (curves only): {', '.join(unfinished)}." if unfinished else "")
                  + (f" With a corrupt final_eval.json (curves only): {', '.join(corrupt)}." if corrupt else "")
                  + (f" Skipped (not read at all): {len(skipped)}." if skipped else ""))
    for name, why in skipped:
        s.text.append(f"Skipped: {name}: {why}.")
    for r in runs:
        for problem in r.problems:
            s.text.append(f"Partly read: {r.name}: {problem}.")
    for r, kept in left_out:
        s.text.append(f"Left out: {r.name}, the same environment, agent, start area and seed as {kept.name} "
                      f"(a seed counts once: the finished run with the most evaluated steps is kept).")
    for (env, agent, recipe, area), rs in sorted(_group(runs, lambda r: (r.env, r.agent, r.recipe, r.start_area)).items()):
        differ = {k: sorted({json.dumps(r.config.get(k)) for r in rs}) for k in COMPARED_OPTIONS}
        differ = {k: v for k, v in differ.items() if len(v) > 1}
        if differ:
            s.text.append(f"Note: the {env} {agent} runs ({recipe} recipe, {area} start) pooled as seeds differ in "
                          + "; ".join(f"{k} ({', '.join(v)})" for k, v in differ.items())
                          + ": their curves and tables mix experiments.")
    if any(r.evaluation == "eval" for r in runs):
        s.text.append("Tables, maps, failures and oracle agreement read each run's latest `mmdirector eval` where "
                      "the evaluation column says eval (other start poses than the final evaluation's), the final "
                      "evaluation elsewhere; the curves are the training runs' own evaluations.")
    try:
        with open(os.path.join(root, "status.json")) as f:
            status = json.load(f)
        for name in status.get("failed", []):
            e = status["runs"].get(name, {})
            s.text.append(f"Sweep status: {name} FAILED (exit {e.get('returncode')}); log {e.get('log')}; last line: "
                          f"{(e.get('error') or ['?'])[-1]}")
        if status.get("pending"):
            s.text.append(f"Sweep status: pending {', '.join(status['pending'])}.")
    except (OSError, ValueError):
        pass
    return s


def recipe_section(recipe: str, runs) -> Section:
    """What the recipe trains with, and the choices of this implementation (BehaviorConfig's
    options marked (ours)) the runs still make, with their values."""
    s = Section(f"Recipe: {recipe}")
    s.text.append(f"recipe={recipe}: " + {
        "paper": "the paper's loss terms wherever the paper specifies them (imitation only where the paper uses it, "
                 "the selector actor -ln pi(m|s) sg(q(s, m)) - eta H, collisions over the whole imagined rollout).",
        "assisted": "(ours) the 2-core recipe: imitation of the demos' subgoal codes (manager) and of all their "
                    "actions (worker), actor learning rate 3e-4, on top of the defaults below."}.get(recipe, "unknown."))
    if recipe in RECIPES:
        s.text.append("Set by the recipe: " + ", ".join(f"{k}={v}" for k, v in RECIPES[recipe].items()) + ".")
    missing = sum(1 for r in runs if not r.behavior)
    s.text.append("Choices of this implementation (marked (ours) in BehaviorConfig) that these runs make where the paper "
                  "is silent or differs; the values are those of the runs' behavior.json"
                  + (f" ({missing} of {len(runs)} runs have none: BehaviorConfig's defaults with the recipe's "
                     "settings stand for them)" if missing else "") + ".")
    rows = {}
    for r in runs:
        for name, value, text in ours_choices(r.behavior or RECIPES.get(recipe, {})):
            rows.setdefault(name, [name, set(), text.removeprefix("(ours)").strip(" ;")])[1].add(json.dumps(value))
    rows = [[name, ", ".join(sorted(values)), text] for name, values, text in rows.values()]
    s.tables.append(Table(["option", "value in these runs", "what it does"], rows))
    return s


def curves_section(out, main) -> Section:
    s = Section("Success-rate curves")
    for env, agents in by_env_agent(main).items():
        budget, note = metrics.common_budget([r for rs in agents.values() for r in rs])
        curves = {a: c for a, rs in agents.items() if (c := metrics.mean_curve(rs, budget)) is not None}
        if not curves:
            s.text.append(f"{plots.title(env)}: no evaluations yet.")
            continue
        name = f"success_{env}.png"
        plots.success_curves(os.path.join(out, name), env, curves, budget)
        s.images.append(name)
        s.text.append(f"{plots.title(env)}: {note}.")
    return s


def reachability_map(out, env, runs, compute: bool):
    """The oracle's map from a run folder, else from the report's cache, else computed (compute)."""
    rmap = next((r.rmap for r in runs if r.rmap is not None), None)
    from mmdirector.sim.scenes import get_scene, scene_tag
    scene = runs[0].scene if runs else env  # a name, or the run's scene file
    try:  # a scene file's map is cached under its contents
        tag = scene_tag(get_scene(scene)).replace("/", "_")
    except ValueError:
        tag = env
    path = os.path.join(out, f"reachability_{tag}.npz")
    if rmap is None and os.path.exists(path):
        with np.load(path) as d:
            rmap = {k: d[k] for k in d.files}
    if rmap is None and compute:
        from mmdirector.sim.env import MMDirectorEnv
        env_ = MMDirectorEnv(scene, resolution=16, mode="eval")
        try:
            rmap = env_.reachability_map()
        finally:
            env_.close()
        np.savez_compressed(path, **rmap)
    return rmap


def maps_section(out, main, compute_maps: bool) -> Section:
    s = Section("Arm selections over the reachability map")
    s.text.append("Base placements where the arm was selected, in the successful trajectories of the final "
                  "evaluations (all seeds pooled), over the oracle's map (green: reachable with an arm path, "
                  "orange: end pose only, grey: the base collides). Selections are the selector's mask, or the "
                  "chosen action's embodiment for agents without a selector.")
    for env, agents in by_env_agent(_done(main)).items():
        maps = {a: (*metrics.arm_poses(rs), sum(len(r.trace["success"]) for r in rs)) for a, rs in agents.items()}
        rmap = reachability_map(out, env, [r for rs in agents.values() for r in rs], compute_maps)
        name = f"arm_selections_{env}.png"
        plots.arm_selection_maps(os.path.join(out, name), next(iter(agents.values()))[0].scene, maps, rmap)
        s.images.append(name)
    if not s.images:
        s.text.append("No finished run with final-evaluation traces yet.")
    return s


def table2_section(out, main, opts) -> Section:
    s = Section("Table II: selection of arm motion")
    rows, csv_rows = [], []
    for env, agents in by_env_agent(_done(main)).items():
        for agent, rs in agents.items():
            st = metrics.selection_stats(rs, opts.near)
            p_share, p_ratio = paper.share(agent, env), paper.ratio(agent, env)
            few = st["arm_selections"] < opts.few
            steps = sorted({r.result.get("env_steps") for r in rs})
            steps_text = str(steps[0]) if len(steps) == 1 else f"{steps[0]}..{steps[-1]}"
            lo, hi = st["success_ci95"]
            by_seed = [metrics.selection_stats([r], opts.near)["success_rate"] for r in rs]
            spread = (min(by_seed), max(by_seed)) if len(by_seed) > 1 else (None, None)
            rows.append([plots.title(env), _title(agent), rs[0].recipe, st["runs"], steps_text, st["trajectories"],
                         f"{st['success_rate']:.2f} ({lo:.2f}-{hi:.2f})" if st["trajectories"] else None,
                         f"{spread[0]:.2f}-{spread[1]:.2f}" if spread[0] is not None else None,
                         st["arm_selections"], f"{st['arm_near_mean']:.3f}{' *' if few else ''}"
                         if st["arm_selections"] else None, p_share,
                         f"{st['arm_near_share']:.3f}" if st["arm_selections"] else None,
                         st["first_arm_trajectories"], st["first_arm_ratio"],
                         f"{p_ratio[0]:.3f} ({p_ratio[1]})" if p_ratio else None])
            csv_rows.append([env, agent, rs[0].recipe, st["runs"], steps_text, st["trajectories"], st["success_rate"], lo, hi, *spread,
                             st["arm_selections"], st["arm_near_mean"], st["arm_near"],
                             st["arm_near_share"], p_share, few,
                             st["first_arm_ratio"], st["first_arm_trajectories"],
                             p_ratio[0] if p_ratio else None, p_ratio[1] if p_ratio else None])
    if not rows:
        s.text.append("No finished run with final-evaluation traces yet.")
        return s
    table = Table(["env", "agent", "recipe", "seeds", "env steps", "trajectories", "success rate (95 % interval)",
                   "success by seed (min-max)", "arm selections",
                   f"near share (< {opts.near} m)", "paper near share", "pooled near share", "trajectories with arm",
                   "first-arm ratio", "paper first-arm ratio (trajectories)"], rows,
                  csv_header=["env", "agent", "recipe", "runs", "env_steps", "trajectories", "success_rate", "success_ci95_lo",
                              "success_ci95_hi", "success_seed_min", "success_seed_max", "arm_selections",
                              "arm_near_mean", "arm_near",
                              "arm_near_share", "paper_arm_near_share", "few_arm_selections",
                              "first_arm_ratio", "first_arm_trajectories", "paper_first_arm_ratio",
                              "paper_first_arm_trajectories"], csv_rows=csv_rows)
    s.tables.append(table)
    s.text.append(f"Over the pooled evaluation trajectories (the evaluation of the Runs table) of all seeds. "
                  f"The 95 % interval is Wilson's over those episodes, taken as independent: it leaves out the "
                  f"spread between seeds (the seeds share their evaluation start poses), which the success by "
                  f"seed shows. "
                  f"Near share, as the paper's \"average proportion of arm selection near the goal\": in each "
                  f"trajectory that selects the arm, its arm selections with a 2-D base-goal distance below "
                  f"{opts.near} m over its arm selections, averaged over those trajectories (* fewer than "
                  f"{opts.few} arm selections: read it with its count). Pooled near share: near arm selections "
                  f"over all arm selections, so a trajectory that holds the arm far away weighs by its steps. "
                  f"First-arm ratio: the index of the first arm selection over the trajectory length, averaged "
                  f"over the same trajectories (the paper's brackets count them). The paper's numbers: its "
                  f"Table II (3 seeds).")
    table.write_csv(os.path.join(out, "table2.csv"))
    _write_md(os.path.join(out, "table2.md"), s)
    return s


def failures_section(out, main) -> Section:
    s = Section("Failure breakdown")
    rows, keys = [], []
    for env, agents in by_env_agent(_done(main)).items():
        for agent, rs in agents.items():
            f = metrics.failure_breakdown(rs)
            keys.append((env, agent))
            rows.append([plots.title(env), _title(agent), f["episodes"], f["failures"], *(f[k] for k in metrics.FAILURE_KINDS),
                         f["collisions"]])
    s.text.append("Failed evaluation episodes (the evaluation of the Runs table), each counted once under the "
                  "first cause that applies: " + "; ".join(f"{k}: {v}" for k, v in metrics.FAILURE_KINDS.items())
                  + ". Reachability is the ground-truth oracle at the base pose of each decision: a "
                  "collision-free arm configuration within 0.1 m of the goal exists (the IK end pose; not whether "
                  "the arm actions have a free path there, which the reachability map shows in green), so an arm "
                  "blocked on its way by an obstacle counts as arm_failed. An episode that selects the arm only "
                  "where unreachable counts as wrong_selection even if its base never reached a reachable pose.")
    p = paper.FAILURES[("mmdirector", "empty")]
    s.text.append(f"Paper (Empty, MMDirector, after 2M steps): {p['failures']} failures, {p['arm_failed']} arm failed "
                  f"after a correct selection, {p['base_failed']} base never reached a suitable position, "
                  f"{p['wrong_selection']} incorrect arm selections.")
    if not rows:
        s.text.append("No finished run with final-evaluation traces yet.")
        return s
    table = Table(["env", "agent", "episodes", "failures", *metrics.FAILURE_KINDS, "ended in collision"], rows,
                  csv_header=["env", "agent", "episodes", "failures", *metrics.FAILURE_KINDS, "collisions"],
                  csv_rows=[[env, agent, *row[2:]] for (env, agent), row in zip(keys, rows)])
    s.tables.append(table)
    table.write_csv(os.path.join(out, "failures.csv"))
    _write_md(os.path.join(out, "failures.md"), s)
    return s


def start_areas_section(out, runs) -> Section:
    s = Section("Start areas (the modified model)")
    groups = {(env, agent): rs for env, agents in by_env_agent(runs).items() for agent, rs in agents.items()
              if len({r.start_area for r in rs}) > 1}
    if "modified" not in {r.agent for r in runs}:
        s.text.append("No runs of the modified model (agent=modified) in this folder.")
    if not groups:
        s.text.append("No agent has runs in more than one start area, so there is nothing to compare; the paper's "
                      "study is `mmdirector sweep agents=modified start_areas=near,mid,far ...`.")
        _write_md(os.path.join(out, "start_areas.md"), s)
        return s
    rows = []
    for (env, agent), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], _agent_key(kv[0][1]))):
        areas = _group(rs, lambda r: r.start_area)
        budget, note = metrics.common_budget(rs)
        curves = {a: c for a in ("near", "mid", "far") if a in areas
                  and (c := metrics.mean_curve(areas[a], budget)) is not None}
        director = [r for r in _done(runs) if r.env == env and r.agent == "director" and r.start_area == MAIN_AREA]
        reference = None
        if director and agent != "director":
            reference = ("Director, far (final)", metrics.selection_stats(director, paper.NEAR_GOAL_M)["success_rate"])
        name = f"start_areas_{env}_{agent}.png"
        plots.start_areas(os.path.join(out, name), env, agent, curves, budget, reference)
        s.images.append(name)
        s.text.append(f"{plots.title(env)}, {_title(agent)}: {note}.")
        for area in sorted(areas, key=lambda a: ("near", "mid", "far").index(a) if a in ("near", "mid", "far") else 3):
            st = metrics.selection_stats(_done(areas[area]), paper.NEAR_GOAL_M)
            rows.append([env, agent, area, len(areas[area]), st["runs"], st["trajectories"], st["success_rate"]])
    table = Table(["env", "agent", "start area", "runs", "finished", "evaluated trajectories", "success rate"], rows)
    s.tables.append(table)
    table.write_csv(os.path.join(out, "start_areas.csv"))
    _write_md(os.path.join(out, "start_areas.md"), s)
    return s


def ablations_section(out, main) -> Section:
    s = Section("Ablations")
    for env, agents in by_env_agent(main).items():
        groups = []
        for name, other in ABLATIONS:
            if "mmdirector" not in agents or other not in agents:
                s.text.append(f"{plots.title(env)}, {name}: needs runs of mmdirector and {other}; "
                              f"{'none of ' + other if other not in agents else 'none of mmdirector'} here.")
                continue
            pair = {"mmdirector": agents["mmdirector"], other: agents[other]}
            budget, note = metrics.common_budget([r for rs in pair.values() for r in rs])
            curves = {a: c for a, rs in pair.items() if (c := metrics.mean_curve(rs, budget)) is not None}
            if curves:
                groups.append((name, curves, budget))
                s.text.append(f"{plots.title(env)}, {name}: {note}.")
        if groups:
            fname = f"ablation_{env}.png"
            plots.panels(os.path.join(out, fname), env, groups)
            s.images.append(fname)
    return s


def oracle_section(out, main, near: float) -> Section:
    s = Section("Oracle agreement")
    rows, keys = [], []
    for env, agents in by_env_agent(_done(main)).items():
        agreement = {a: metrics.oracle_agreement(rs) for a, rs in agents.items()}
        for a, g in agreement.items():
            keys.append((env, a))
            rows.append([plots.title(env), _title(a), g["decisions"], g["arm_selections"], g["reachable"], g["both"], g["precision"],
                         g["recall"]])
        name = f"oracle_{env}.png"
        plots.oracle_bars(os.path.join(out, name), env, agreement)
        s.images.append(name)
        name = f"first_arm_{env}.png"
        plots.first_arm_histograms(os.path.join(out, name), env,
                                   {a: metrics.first_arm_distances(rs) for a, rs in agents.items()}, near)
        s.images.append(name)
    s.text.append("Each decision of the evaluations read: precision = arm selected and reachable / arm selected; "
                  "recall = arm selected and reachable / reachable (the oracle at the base pose). "
                  "first_arm_<env>.png: the base-goal distance at each episode's first arm selection, "
                  "successful and failed episodes apart (beyond 1.5 m: the last bin).")
    if not rows:
        s.text.append("No finished run with final-evaluation traces yet.")
        return s
    table = Table(["env", "agent", "decisions", "arm selections", "reachable decisions", "both", "precision", "recall"],
                  rows, csv_header=["env", "agent", "decisions", "arm_selections", "reachable_decisions", "both",
                                    "precision", "recall"],
                  csv_rows=[[env, agent, *row[2:]] for (env, agent), row in zip(keys, rows)])
    s.tables.append(table)
    table.write_csv(os.path.join(out, "oracle.csv"))
    _write_md(os.path.join(out, "oracle.md"), s)
    return s


# -------------------------------------------------------------------------------------- output
def _markdown(s: Section, level="##") -> str:
    parts = [f"{level} {s.title}\n"]
    parts += [t + "\n" for t in s.text]
    parts += [f"![{img}]({img})\n" for img in s.images]
    parts += [t.markdown() for t in s.tables]
    return "\n".join(parts)


def _write_md(path, s: Section):
    with open(path, "w") as f:
        f.write(_markdown(s, "#"))


_CSS = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 7px}"
        "th{background:#f0f0f0}img{max-width:100%;margin:0.5em 0;display:block}p{font-size:14px}")


def write_html(path, root, sections):
    body = [f"<h1>MMDirector report: {html.escape(os.path.abspath(root))}</h1><ul>"]
    body += [f'<li><a href="#s{i}">{html.escape(s.title)}</a></li>' for i, s in enumerate(sections)]
    body.append("</ul>")
    for i, s in enumerate(sections):
        body.append(f'<h2 id="s{i}">{html.escape(s.title)}</h2>')
        body += [f"<p>{html.escape(t)}</p>" for t in s.text]
        body += [f'<img src="{html.escape(img)}" alt="{html.escape(img)}">' for img in s.images]
        body += [t.html() for t in s.tables]
    with open(path, "w") as f:
        f.write(f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>MMDirector report</title>"
                f"<style>{_CSS}</style></head><body>{''.join(body)}</body></html>\n")


def write_report(opts: ReportOptions) -> list:
    """Write every file of the report; returns the sections."""
    root = opts.dir
    if not os.path.isdir(root):
        raise ConfigError(f"option 'dir': no folder {root}")
    out = opts.out or os.path.join(root, "report")
    os.makedirs(out, exist_ok=True)
    skipped = []
    runs = load_runs(root, opts.evaluation, skipped)
    for name, why in skipped:
        print(f"report: skipped {name}: {why}")
    for r in runs:
        for problem in r.problems:
            print(f"report: partly read {r.name}: {problem}")
    if not runs:
        raise ConfigError(f"option 'dir': no readable run folders (with config.json) below {root}"
                          + (f"; skipped {len(skipped)} (above)" if skipped else ""))
    runs, left_out = metrics.distinct_seeds(runs)
    for r, kept in left_out:
        print(f"report: left out {r.name}: the same environment, agent, start area and seed as {kept.name}")
    sections = [runs_section(root, runs, opts.near, left_out, skipped)]
    recipes = sorted({r.recipe for r in runs}, key=lambda x: (list(RECIPES).index(x) if x in RECIPES else len(RECIPES), x))
    table2_rows, table2 = [], None
    for recipe in recipes:
        # one set of sections per recipe (a paper run and an assisted run are different experiments);
        # with several, each set's files go to <out>/recipe_<name>/ and its titles name the recipe
        these = [r for r in runs if r.recipe == recipe]
        sub = out if len(recipes) == 1 else os.path.join(out, f"recipe_{recipe}")
        os.makedirs(sub, exist_ok=True)
        main = [r for r in these if r.start_area == MAIN_AREA]
        part = [recipe_section(recipe, these), curves_section(sub, main), maps_section(sub, main, opts.maps),
                table2_section(sub, main, opts), failures_section(sub, main), start_areas_section(sub, these),
                ablations_section(sub, main), oracle_section(sub, main, opts.near)]
        if part[3].tables:
            table2 = part[3].tables[0]
            table2_rows.append(table2)
        if len(recipes) > 1:
            for s in part:
                s.title = f"{s.title} (recipe {recipe})"
                s.images = [f"recipe_{recipe}/{img}" for img in s.images]
        sections += part
    if len(recipes) > 1 and table2_rows:  # agent x recipe x environment in one table
        both = Table(table2.header, [row for t in table2_rows for row in t.rows], table2.csv_header,
                     [row for t in table2_rows for row in t.csv_rows])
        both.write_csv(os.path.join(out, "table2.csv"))
        _write_md(os.path.join(out, "table2.md"), Section("Table II: selection of arm motion, every recipe", tables=[both]))
    sections[0].tables[0].write_csv(os.path.join(out, "runs.csv"))
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(f"# MMDirector report: {os.path.abspath(root)}\n\n" + "\n".join(_markdown(s) for s in sections))
    write_html(os.path.join(out, "index.html"), root, sections)
    return sections


def report_command(opts: ReportOptions) -> int:
    if opts.export and os.path.abspath(opts.export) == os.path.abspath(opts.dir):
        raise ConfigError(f"option 'export': {opts.export!r} is the sweep folder itself")
    write_report(opts)
    out = opts.out or os.path.join(opts.dir, "report")
    print(f"report: {os.path.join(out, 'index.html')} ({len(os.listdir(out))} files)")
    if opts.export:
        copied = export_runs(opts.dir, opts.export)
        print(f"report: exported {len(copied)} files of the run folders to {opts.export}")
    return 0
