"""Round 5's pooled figures: the fresh-seed confirmations of one cell, summed over seed sets.

Reads the sweeps' rows (OUT/<name>/rows.jsonl, as run_study.sh leaves them in runs/study) and
prints per (K_a, K_h): grasps within 30 s over all episodes with a Wilson 95% CI, and the HITL
gain pooled over every decision with an episode bootstrap (brave_sim.study.session).

    .venv/bin/python -m research.study.round5.pool_confirmations \
        synthetic_calibrated_confirm{700,800,900}_fa0.05_tries1b
"""
import argparse
import json
from pathlib import Path

from brave_sim.study.aggregate import success_within
from brave_sim.metrics.episode import wilson_interval
from brave_sim.study.session import pooled_hitl_gain


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="+", help="sweep folders below --out")
    p.add_argument("--out", type=Path, default=Path("runs/study"))
    p.add_argument("--limit-s", type=float, default=30.0)
    args = p.parse_args()
    rows = [json.loads(line) for name in args.names
            for line in (args.out / name / "rows.jsonl").read_text().splitlines() if line.strip()]
    for cell in sorted({(r["ka"], r["kh"]) for r in rows}):
        cell_rows = [r for r in rows if (r["ka"], r["kh"]) == cell]
        hits = sum(success_within(r, args.limit_s) for r in cell_rows)
        lo, hi = wilson_interval(hits, len(cell_rows))
        line = (f"K_a {cell[0]:g} K_h {cell[1]:g}: {hits}/{len(cell_rows)} = "
                f"{100 * hits / len(cell_rows):.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]")
        if cell[0] > 0:
            gain = pooled_hitl_gain(cell_rows)
            line += f"; HITL gain {gain['points']:+.1f} [{gain['ci'][0]:.1f}, {gain['ci'][1]:.1f}]"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
