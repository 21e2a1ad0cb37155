"""The parity table of run.sh: final-50 and 200-episode success, the paired sign test, and the
world model's reward prediction on held-out demos and probes, fp32 beside bf16.
Usage: python table.py  (from the repository root; reads the runs and this folder's files)"""
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS = {"fp32": "runs/sweep_paper_empty/empty_mmdirector_assisted_s0", "bf16": "runs/sweep_bf16/empty_mmdirector_assisted_s0"}


def load(path):
    with open(path) as f:
        return json.load(f)


def main():
    paired = json.loads(open(os.path.join(HERE, "paired.txt")).read().strip().splitlines()[-1])
    rows = ["| precision | final 50: success | 200 further: success | world-model reward P / R, demos + probes "
            "(posterior) | demos only (posterior) | open loop, demos + probes | updates | wall-clock of the run |",
            "|---|---|---|---|---|---|---|---|"]
    for name, run in RUNS.items():
        final, latest = load(os.path.join(run, "final_eval.json")), load(os.path.join(run, "eval_latest.json"))
        q = load(os.path.join(HERE, f"wm_quality_{os.path.basename(os.path.dirname(run))}.json"))
        rp, dp, ro = q["reward"]["posterior"], q["reward_demos_only"]["posterior"], q["reward"]["openloop"]
        metrics = [json.loads(line) for line in open(os.path.join(run, "metrics.jsonl"))]
        hours = (metrics[-1]["time"] - metrics[0]["time"]) / 3600
        rows.append(f"| {name} | {final['success_rate']:.2f} | {latest['success_rate']:.3f} ({latest['episodes']}) | "
                    f"{rp['precision']:.3f} / {rp['recall']:.3f} | {dp['precision']:.3f} / {dp['recall']:.3f} | "
                    f"{ro['precision']:.3f} / {ro['recall']:.3f} | {q['updates']} | {hours:.2f} h |")
    rows += ["", f"Paired over the same {paired['episodes']} start poses: fp32 {paired['success_a']:.3f}, bf16 "
             f"{paired['success_b']:.3f}; only fp32 solved {paired['a_only']}, only bf16 {paired['b_only']}; "
             f"two-sided exact sign test p = {paired['sign_test_p']}."]
    print("\n".join(rows))


if __name__ == "__main__":
    main()
