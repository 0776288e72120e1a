"""Restate sweeps with the honest closed-loop figures, as a markdown table (one row per cell).

For each sweep folder (the sweep.csv `brave sweep` writes): success within the limit, plain
online accuracy and Wolpaw's bit rate (what round 5 reported), then the mutual-information bit
rate (mean of the episodes [bootstrap 95% CI], and all the cell's independent decisions
pooled, with its Miller-Madow bias), balanced accuracy, movement recall, false movements per
minute at rest and the decoder's share of the joint travel (brave_sim.metrics.decisions,
brave_sim.control.travel). A sweep.csv written before those figures existed has no per-decision
data (no `itr_confusion` column) and is listed as such.

    PYTHONPATH=. .venv/bin/python research/study/honest_metrics.py runs/honest/* [--limit-s 30]
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from brave_sim.study.aggregate import gain_cells
from brave_sim.study.sweep import read_csv

NUMERIC_TEXT = ("reason", "user_phase", "decoder", "voice", "eeg_source", "error", "itr_confusion")


def typed(row: dict) -> dict:
    """A sweep.csv row (strings) with its numbers as numbers, as aggregate expects."""
    out = {}
    for k, v in row.items():
        if k in NUMERIC_TEXT or v is None:
            out[k] = v
            continue
        try:
            out[k] = float(v) if v != "" else math.nan
        except ValueError:
            out[k] = v
    out["error"] = row.get("error") or ""
    return out


def fmt(value, spec=".2f") -> str:
    try:
        f = float(value)
    except (TypeError, ValueError):
        return "n/a"
    return "n/a" if not math.isfinite(f) else format(f, spec)


def pct(share) -> str:
    text = fmt(100 * share if share is not None else None, ".1f")
    return text if text == "n/a" else text + "%"


def table(folder: Path, limit_s: float | None) -> list[str]:
    rows = [typed(r) for r in read_csv(folder / "sweep.csv")]
    if not rows or "itr_confusion" not in rows[0]:
        return [f"| {folder.name} | – | {len(rows)} episodes: no per-decision data kept "
                "(sweep.csv predates the confusion matrix; events not kept) |" + " |" * 10]
    lines = []
    for c in gain_cells(rows, limit_s):
        lines.append(
            f"| {folder.name} | K_a {c['ka']:g}, K_h {c['kh']:g} | {c['episodes']} | "
            f"{fmt(100 * c['success_rate'], '.0f')}% [{fmt(100 * c['ci_low'], '.0f')}, "
            f"{fmt(100 * c['ci_high'], '.0f')}] | {fmt(c['online_accuracy'])} | "
            f"{fmt(c['itr_wolpaw_bits_per_min'], '.1f')} | "
            f"{fmt(c['itr_mi_bits_per_min'], '.1f')} [{fmt(c['itr_mi_ci_low'], '.1f')}, "
            f"{fmt(c['itr_mi_ci_high'], '.1f')}] | {fmt(c['itr_mi_pooled_bits_per_min'], '.1f')} "
            f"({fmt(c['itr_mi_pooled_bits_per_decision'], '.3f')} bits/decision, bias "
            f"{fmt(c['itr_mi_pooled_bias_bits_per_decision'], '.4f')}) | "
            f"{fmt(c['balanced_online_accuracy'])} | {fmt(c['movement_recall'])} | "
            f"{fmt(c['false_movements_per_min'], '.1f')} | "
            f"{pct(c['decoder_travel_share'])} [{pct(c['decoder_travel_share_ci_low'])}, "
            f"{pct(c['decoder_travel_share_ci_high'])}] (pooled {pct(c['decoder_travel_share_pooled'])}) |")
    return lines


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path, help="sweep output folders (with sweep.csv)")
    p.add_argument("--limit-s", type=float, default=30.0, help="success within this many seconds")
    args = p.parse_args()
    print("| sweep | cell | episodes | success | online accuracy (plain) | Wolpaw bits/min | "
          "MI bits/min, mean [95% CI] | MI bits/min, pooled | balanced accuracy | movement recall | "
          "false movements / min at rest | decoder share of travel, mean [95% CI] |")
    print("|" + " --- |" * 12)
    for folder in args.folders:
        if not (folder / "sweep.csv").exists():
            raise SystemExit(f"{folder} has no sweep.csv.")
        for line in table(folder, args.limit_s):
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
