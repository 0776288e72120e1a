"""A K_a x K_h sweep: run every episode (serially or on Ray), then write the CSV, plots and summary.

Outputs in the sweep folder: sweep.csv (one row per episode), summary.json, heatmap_success.png,
heatmap_time.png, heatmap_success_any_time.png (when a time limit applies), hitl_accuracy.png, curves.json (the per-episode accuracy curves plotted) and
rows.jsonl (rows as they finished).
"""
from __future__ import annotations

import csv
import json
import math
from collections import Counter
from pathlib import Path
from typing import Callable

import numpy as np

from brave_sim.atomic import write_json_atomic
from brave_sim.study import plots
from brave_sim.study.aggregate import summarize
from brave_sim.study.grid import EpisodeSpec, build_grid
from brave_sim.study.runner import run_ray, run_serial
from brave_sim.study.session import session_curves

#: Columns that depend on the machine's speed, not on the seeds (left out when comparing runs).
WALL_CLOCK_COLUMNS = ("episode_wall_s", "wall_time_s", "realtime_factor", "latency_p50_ms",
                      "latency_p99_ms")
SPEC_COLUMNS = ("index", "ka", "kh", "seed", "subject")


def _cell(value):
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value, sort_keys=True)
    return "" if value is None else value


def write_csv(rows: list[dict], path: Path) -> list[str]:
    """One row per episode, spec columns first; private keys (leading `_`) stay out."""
    columns = list(SPEC_COLUMNS)
    for row in rows:
        for key in row:
            if key not in columns and not key.startswith("_"):
                columns.append(key)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in columns})
    return columns


def read_csv(path: Path) -> list[dict]:
    """sweep.csv back as dicts of strings (compare runs, re-plot)."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _to_float(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def write_outputs(rows: list[dict], out_dir: Path, limit_s: float | None = None,
                  extra: dict | None = None, title: str = "") -> dict:
    """CSV, summary.json and the figures from finished rows; returns the summary."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out_dir / "sweep.csv")
    summary = summarize(rows, limit_s, extra)
    cells, best = summary["cells"], summary["best"]
    tag = f" ({title})" if title else ""
    limit = f" within {limit_s:g} s" if limit_s else ""
    plots.heatmap(cells, "success_rate", out_dir / "heatmap_success.png",
                  f"grasp success{limit}{tag}", "success rate", vmin=0.0, vmax=1.0, best=best)
    if limit_s:
        plots.heatmap(cells, "success_rate_any_time", out_dir / "heatmap_success_any_time.png",
                      f"grasp success before the timeout{tag}", "success rate", vmin=0.0, vmax=1.0)
    plots.heatmap(cells, "median_time_any_s", out_dir / "heatmap_time.png",
                  f"median time to grasp, every grasp before the timeout{tag}", "seconds",
                  fmt="{:.1f}", cmap="magma_r", best=best)

    # the HITL curves of the best cell, or of the best cell where the decoder moves the arm
    # when that is K_a = 0 (no decoded action executed: nothing to correct)
    shown = summary.get("best_with_decoder", best)
    curve_rows = [r for r in rows if float(r["ka"]) == shown["ka"] and float(r["kh"]) == shown["kh"]]
    sessions = session_curves(curve_rows)
    if sessions:
        n_ep = sum(s["episodes"] for s in sessions.values())
        plots.accuracy_curves(sessions, out_dir / "hitl_accuracy.png",
                              f"K_a={shown['ka']:g}, K_h={shown['kh']:g}: {len(sessions)} subject session(s), "
                              f"{n_ep} episodes{tag}")
        summary["hitl_accuracy_plot"] = "hitl_accuracy.png"
        summary["hitl_accuracy_plot_cell"] = {"ka": shown["ka"], "kh": shown["kh"]}
    with open(out_dir / "curves.json", "w") as f:
        json.dump([{k: r[k] for k in SPEC_COLUMNS} | r["_curves"] for r in rows if r.get("_curves")], f)
    write_json_atomic(out_dir / "summary.json", _json_safe(summary), indent=2, sort_keys=True)
    return summary


def _json_safe(value):
    """NaN/inf become null: summary.json stays valid JSON for every reader."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def run_sweep(job: Callable[[EpisodeSpec], dict], specs: list[EpisodeSpec], out_dir: Path,
              serial: bool = False, workers: int | None = None, ray_address: str | None = None,
              limit_s: float | None = None, extra: dict | None = None, title: str = "",
              on_result=None) -> tuple[list[dict], dict]:
    """Run `specs` with `job` and write every output; returns (rows, summary).

    Rows are also appended to OUT/rows.jsonl as episodes finish, so a stopped sweep keeps them.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log = open(out_dir / "rows.jsonl", "w")

    def keep(row):
        log.write(json.dumps(_json_safe(row)) + "\n")
        log.flush()
        if on_result:
            on_result(row)

    try:
        if serial:
            rows = run_serial(job, specs, on_result=keep)
        else:
            rows = run_ray(job, specs, workers=workers, address=ray_address, on_result=keep)
    finally:
        log.close()
    info = {"mode": "serial" if serial else ("ray " + (ray_address or f"local x{workers or 'cores'}"))}
    by_node = Counter(row["_node"] for row in rows if row.get("_node"))
    if by_node:
        info["episodes_per_node"] = dict(sorted(by_node.items()))  # Ray node id -> episodes it ran
    info.update(extra or {})
    summary = write_outputs(rows, out_dir, limit_s=limit_s, extra=info, title=title)
    return rows, summary


__all__ = ["run_sweep", "write_outputs", "write_csv", "read_csv", "build_grid", "WALL_CLOCK_COLUMNS"]
