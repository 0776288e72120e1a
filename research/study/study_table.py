"""One line per gain pair of finished studies, the columns of docs/study.md's results table.

Reads docs/results/study/<name>/{summary.json, decoder_share.json, hitl_gain_loop.json, sweep.csv}
(what run_study.sh leaves there), so the table is copied from the files, not typed in:

    .venv/bin/python -m research.study.study_table synthetic_embed voice_alone_embed
"""
import csv
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[2] / "docs" / "results" / "study"  # what run_study.sh collects


def _pct(x):
    return f"{100 * x:.0f}%"


def rows(name: str):
    folder = HERE / name
    summary = json.loads((folder / "summary.json").read_text())
    share = json.loads((folder / "decoder_share.json").read_text())
    loop = json.loads((folder / "hitl_gain_loop.json").read_text())
    per_cell = {}
    with open(folder / "sweep.csv", newline="") as f:
        for r in csv.DictReader(f):
            per_cell.setdefault((float(r["ka"]), float(r["kh"])), []).append(r)
    for c in sorted(summary["cells"], key=lambda c: (c["ka"], c["kh"])):
        key = f"ka={float(c['ka'])},kh={float(c['kh'])}"
        eps = per_cell.get((float(c["ka"]), float(c["kh"])), [])
        words = np.median([float(r["words_said"]) for r in eps]) if eps else float("nan")
        nudges = np.median([float(r["nudges"]) for r in eps]) if eps else float("nan")
        rej = np.mean([float(r["rejections"]) for r in eps]) if eps else float("nan")
        knocked = c["outcomes"].get("knocked over", 0)
        g = loop.get(key, {})
        yield (f"{name:22s} ka {c['ka']:<5} kh {c['kh']:<5} n {c['episodes']:3d}  "
               f"<=30 s {_pct(c['success_rate'])} [{100 * c['ci_low']:.0f}, {100 * c['ci_high']:.0f}] "
               f"({c['successes']}/{c['episodes']})  <=60 s {_pct(c['success_rate_any_time'])}  "
               f"median {c['median_time_s'] if c['median_time_s'] is not None else float('nan'):.1f} s  "
               f"decoder share {_pct(share.get(key, {}).get('decoder_share', float('nan')))}  "
               f"HITL loop {g.get('gain_points', float('nan')):+.1f} {g.get('gain_ci95', '')}  "
               f"rej/ep {rej:.1f}  words {words:.0f}  nudges {nudges:.0f}  knocked {knocked}  "
               f"online acc {c['online_accuracy']:.2f}")


if __name__ == "__main__":
    for name in sys.argv[1:]:
        for line in rows(name):
            print(line)
