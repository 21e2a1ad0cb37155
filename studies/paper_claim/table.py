"""One table, agent x recipe x precision: each sweep folder's Table II numbers
(report_<sweep>/table2.csv) beside its fixed-pose selection scores (selection_<sweep>/selection.csv);
fp32 runs in sweep_paper_empty, bf16 autocast in sweep_bf16 and paper_mi (recipe paper with the
manager's imitation added, shown as "paper + manager imitation"), tier3 (100000 steps) and
paper_obase (ObstacleBase, whose paper protocol has the imitation already). Usage: python table.py STUDY_DIR"""
import csv
import os
import sys


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(x, digits=3):
    try:
        return f"{float(x):.{digits}f}"
    except (TypeError, ValueError):
        return "–"


# sweep folder -> (arithmetic, what its runs add to their recipe)
SWEEPS = {"sweep_paper_empty": ("fp32", ""), "sweep_bf16": ("bf16", ""), "paper_mi": ("bf16", " + manager imitation"),
          "paper_mi_s1": ("bf16", " + manager imitation"),
          "tier3": ("bf16", ""), "paper_obase": ("bf16", "")}  # ObstacleBase's paper protocol has the manager's imitation


def main(here):
    t2, sel = [], {}
    for sweep, (precision, extra) in SWEEPS.items():
        if not os.path.exists(os.path.join(here, f"report_{sweep}", "table2.csv")):
            continue
        t2 += [dict(r, precision=precision, recipe=r["recipe"] + extra, key=(sweep, r["agent"], r["recipe"], r["env"]))
               for r in rows(os.path.join(here, f"report_{sweep}", "table2.csv"))]
        scores = os.path.join(here, f"selection_{sweep}", "selection.csv")
        if os.path.exists(scores):
            sel.update({(sweep, r["agent"], r["recipe"], r["env"]): r for r in rows(scores)})
    head = ["runs", "env", "agent", "recipe", "arithmetic", "env steps", "success (episodes)", "trajectories with arm",
            "near share (per trajectory)", "near share (pooled)", "first-arm ratio",
            "fixed poses: precision / recall (path_reachable)", "critic's verdict: P / R", "imagination's verdict: P / R"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in t2:
        s = sel.get(r["key"], {})
        pr = lambda a, b: f"{num(s.get(a))} / {num(s.get(b))}" if s else "–"  # noqa: E731
        out.append("| " + " | ".join([
            f"runs_{r['key'][0]}/", r["env"], r["agent"], r["recipe"], r["precision"], r["env_steps"],
            f"{num(r['success_rate'], 2)} ({r['trajectories']})", f"{r['first_arm_trajectories']} of {r['trajectories']}",
            num(r["arm_near_mean"]), f"{num(r['arm_near_share'])} ({r['arm_selections']} arm selections)",
            num(r["first_arm_ratio"]),
            pr("precision (path_reachable)", "recall (path_reachable)"),
            pr("critic precision (path_reachable)", "critic recall (path_reachable)"),
            pr("imagination precision (path_reachable)", "imagination recall (path_reachable)")]) + " |")
    text = "\n".join(out) + "\n"
    with open(os.path.join(here, "table.md"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__)))
