"""The summary of a run: the figures summary.json holds and the short text a person reads."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: Fields that depend on the machine, not on the seed (left out when comparing runs).
WALL_CLOCK_FIELDS = ("wall_time_s", "realtime_factor", "setup_s", "loop_cpu_s", "latency_ms", "arm_link")


def percentiles_ms(latencies_s: list[float]) -> dict:
    """p50 / p99 of a list of durations in seconds, in milliseconds (None when empty)."""
    if not latencies_s:
        return {"p50": None, "p99": None}
    values = np.asarray(latencies_s) * 1000.0
    return {"p50": round(float(np.percentile(values, 50)), 4),
            "p99": round(float(np.percentile(values, 99)), 4)}


def decision_window_s(decoder) -> float:
    """Seconds of EEG behind each decision: a bundle decoder's window, 1 s for the decoder model
    (as `brave sweep` counts independent decisions)."""
    window, sfreq = getattr(decoder, "window", None), getattr(decoder, "sfreq", None)
    if window and sfreq:
        return float(window) / float(sfreq)
    return 1.0


def closed_loop_metrics(events: list[dict], controller=None, decoder=None) -> dict:
    """The honest decision figures and who moved the arm, for a run's summary.json: the MI bit
    rate over independent decisions (Wolpaw's beside it), balanced accuracy, movement recall,
    false movements per minute of rest (brave_sim.study.decisions), and the applied travel per
    source with the decoder's share (brave_sim.control.travel)."""
    from brave_sim.study.decisions import decision_metrics, decisions_from_events

    window = decision_window_s(decoder)
    figures = decision_metrics(*decisions_from_events(events), window_s=window)
    out = {k: (None if isinstance(v, float) and not np.isfinite(v) else
               (round(v, 6) if isinstance(v, float) else v)) for k, v in figures.items()}
    out["itr_window_s"] = round(window, 6)
    ledger = getattr(controller, "travel", None)
    if ledger is not None:
        share = ledger.decoder_share
        out["travel_rad"] = ledger.as_dict()
        out["decoder_travel_share"] = round(share, 6) if np.isfinite(share) else None
    return out


def comparable(summary: dict) -> dict:
    """The summary without its wall-clock fields: equal for two runs of one seed."""
    return {k: v for k, v in summary.items() if k not in WALL_CLOCK_FIELDS}


def write_summary(path: Path, summary: dict) -> None:
    Path(path).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")


def _fmt(value, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def human_summary(summary: dict) -> str:
    """A few lines for the terminal."""
    ok = "grasped and lifted" if summary.get("success") else "not completed"
    lines = [f"{summary.get('scenario', 'run')}: {ok} "
             f"({summary.get('reason') or 'no reason given'})"]
    if summary.get("time_to_grasp_s") is not None:
        lines.append(f"  time to grasp   {summary['time_to_grasp_s']:.2f} s")
    rtf = summary.get("realtime_factor")
    lines.append(f"  simulated time  {summary['sim_time_s']:.2f} s in {summary['wall_time_s']:.2f} s "
                 f"wall (loop {rtf:.1f}x real time" if rtf is not None else
                 f"  simulated time  {summary['sim_time_s']:.2f} s in {summary['wall_time_s']:.2f} s (wall")
    lines[-1] += f", set-up {summary['setup_s']:.1f} s)" if summary.get("setup_s") is not None else ")"
    faults = summary.get("eeg_faults") or {}
    if faults:
        lines.append(f"  EEG faults      {', '.join(f'{k} x{v}' for k, v in sorted(faults.items()))} "
                     f"({summary.get('fault_decisions', 0)} decisions held idle)")
    acc = summary.get("online_accuracy")
    lines.append(f"  decisions       {summary['decisions']} by {summary['decoder']}, online accuracy "
                 + (f"{acc:.2f}" if acc is not None else "n/a"))
    if summary.get("itr_mi_bits_per_min") is not None:
        lines.append(f"  honest figures  {_fmt(summary.get('itr_mi_bits_per_min'), '.1f')} bits/min "
                     f"(mutual information, {summary.get('itr_decisions', 0)} independent decisions), "
                     f"balanced accuracy {_fmt(summary.get('balanced_online_accuracy'), '.2f')}, "
                     f"movement recall {_fmt(summary.get('movement_recall'), '.2f')}, "
                     f"{_fmt(summary.get('false_movements_per_min'), '.1f')} false movements/min at rest")
    if "decoder_travel_share" in summary:
        lines.append(f"  who moved it    decoder {_fmt(summary.get('decoder_travel_share'), '.0%')} "
                     "of the joint travel")
    lat = summary.get("latency_ms") or {}
    if lat.get("p50") is not None:
        lines.append(f"  decision latency p50 {lat['p50']:.3f} ms, p99 {lat['p99']:.3f} ms")
    lines.append(f"  voice           {summary.get('voice_commands', 0)} commands heard, "
                 f"{summary.get('rejections', 0)} rejections, {summary.get('mode_switches', 0)} mode switches")
    if summary.get("error"):
        lines.append(f"  error           {summary['error']}")
    return "\n".join(lines)
