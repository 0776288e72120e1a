"""Round 6's table: sweeps pooled per gain cell (several parts of one grid, e.g. subjects 0-2 and 3-4).

    python -m research.study.round6.table runs/round6/pickA_gated_l0 runs/round6/pickB_gated_l0 [--limit 30]

One line per (K_a, K_h): episodes, success within the limit [Wilson 95%], the decoder's share of
the joint travel pooled over the episodes (sum of decoder travel / sum of all travel) and the
range of the per-episode shares, "no" per episode, median time of the successes, the HITL gain
(mean of the per-episode points) and false movements per minute at rest.
"""
from __future__ import annotations

import argparse
import csv
import math
from collections import defaultdict
from pathlib import Path

from brave_sim.metrics.episode import wilson_interval


def _f(row, key):
    try:
        value = float(row[key])
    except (KeyError, TypeError, ValueError):
        return math.nan
    return value


def rows_of(folders) -> list[dict]:
    rows = []
    for folder in folders:
        with open(Path(folder) / "sweep.csv", newline="") as fh:
            rows += list(csv.DictReader(fh))
    return rows


def pooled(rows: list[dict], limit: float = 30.0) -> list[dict]:
    cells = defaultdict(list)
    for r in rows:
        cells[(float(r["ka"]), float(r["kh"]))].append(r)
    out = []
    for (ka, kh), rs in sorted(cells.items()):
        n = len(rs)
        times = [_f(r, "time_to_grasp_s") for r in rs]
        ok = [t for t in times if not math.isnan(t) and t <= limit]
        dec = sum(max(0.0, _f(r, "decoder_travel_rad")) for r in rs)
        total = dec + sum(_f(r, "voice_travel_rad") + _f(r, "pose_travel_rad") for r in rs)
        shares = [_f(r, "decoder_travel_share") for r in rs if not math.isnan(_f(r, "decoder_travel_share"))]
        gains = [_f(r, "hitl_gain_points") for r in rs if not math.isnan(_f(r, "hitl_gain_points"))]
        fm = [_f(r, "false_movements_per_min") for r in rs if not math.isnan(_f(r, "false_movements_per_min"))]
        lo, hi = wilson_interval(len(ok), n)
        out.append({"ka": ka, "kh": kh, "n": n, "success": len(ok) / n, "ci": (lo, hi),
                    "share": dec / total if total > 0 else math.nan,
                    "share_range": (min(shares), max(shares)) if shares else (math.nan, math.nan),
                    "no": sum(_f(r, "rejections") for r in rs) / n,
                    "median_s": sorted(ok)[len(ok) // 2] if ok else math.nan,
                    "hitl": sum(gains) / len(gains) if gains else math.nan,
                    "fm_per_min": sum(fm) / len(fm) if fm else math.nan})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+")
    p.add_argument("--limit", type=float, default=30.0)
    args = p.parse_args(argv)
    for c in pooled(rows_of(args.folders), args.limit):
        print(f"K_a {c['ka']:g} K_h {c['kh']:g}: n {c['n']}, success {100 * c['success']:.0f}% "
              f"[{100 * c['ci'][0]:.0f}, {100 * c['ci'][1]:.0f}], share {100 * c['share']:.1f}% "
              f"(episodes {100 * c['share_range'][0]:.0f}-{100 * c['share_range'][1]:.0f}%), "
              f"no/ep {c['no']:.1f}, median {c['median_s']:.1f} s, HITL {c['hitl']:+.1f}, "
              f"false mov/min {c['fm_per_min']:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
