"""HITL accuracy gain from the loop's own counts (summary.json of each kept episode).

The loop counts, per decision, whether what the arm finally did matches what the user wanted
(`accuracy_with_hitl`: rejected actions cancelled as a whole, vetoes, nudges; see
brave_sim.report.hitl_accuracy) and whether the decoded label matched the intent
(`online_accuracy`). Pooled over decisions, per gain pair, with a bootstrap 95% CI over episodes.
Cells with K_a = 0 are left out: the arm executes no decoded action there, so "with HITL" would
count the zero gain, not a correction.

    .venv/bin/python -m research.study.online_gap.hitl_gain runs/study/synthetic/episodes
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np


def main():
    root = Path(sys.argv[1])
    cells = defaultdict(list)
    for summary_path in sorted(root.rglob("summary.json")):
        s = json.loads(summary_path.read_text())
        if not s.get("decisions") or s.get("accuracy_with_hitl") is None or not s.get("ka"):
            continue  # K_a = 0: no decoded action is executed, no gain (older logs counted one)
        cells[(s["ka"], s["kh"])].append((s["decisions"], s["online_accuracy"], s["accuracy_with_hitl"],
                                          s.get("executed_accuracy"), s["rejections"],
                                          s.get("cancelled_decisions", 0)))
    rng = np.random.default_rng(0)
    report = {}
    for cell, eps in sorted(cells.items()):
        a = np.asarray([e[:3] for e in eps], float)
        pooled = lambda x: 100 * (np.sum(x[:, 0] * x[:, 2]) - np.sum(x[:, 0] * x[:, 1])) / np.sum(x[:, 0])
        boots = [pooled(a[rng.integers(0, len(a), len(a))]) for _ in range(2000)]
        report[f"ka={cell[0]},kh={cell[1]}"] = {
            "episodes": len(eps),
            "accuracy_without_hitl": round(float(np.sum(a[:, 0] * a[:, 1]) / a[:, 0].sum()), 3),
            "accuracy_with_hitl": round(float(np.sum(a[:, 0] * a[:, 2]) / a[:, 0].sum()), 3),
            "gain_points": round(float(pooled(a)), 1),
            "gain_ci95": [round(float(np.percentile(boots, 2.5)), 1), round(float(np.percentile(boots, 97.5)), 1)],
            "rejections_per_episode": round(float(np.mean([e[4] for e in eps])), 1),
            "cancelled_decisions_share": round(float(sum(e[5] for e in eps) / a[:, 0].sum()), 3),
            "executed_accuracy": round(float(np.nanmean([np.nan if e[3] is None else e[3] for e in eps])), 3),
        }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
