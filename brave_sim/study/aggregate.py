"""From per-episode rows to per-gain cells, the best gains and the study summary (with CIs)."""
from __future__ import annotations

import json
import math
from collections import defaultdict

import numpy as np

from brave_sim.control.travel import decoder_share
from brave_sim.metrics.decisions import pooled_itr
from brave_sim.metrics.episode import bootstrap_interval, finite_median, finite_values, wilson_interval
from brave_sim.study.session import pooled_hitl_gain


def _mean(values) -> float:
    vals = finite_values(values)
    return float(np.mean(vals)) if vals else math.nan


def _median(values) -> float:
    return finite_median(values, math.nan)


#: The honest decision and travel figures each cell, `best` and `best_with_decoder` carry.
HONEST_KEYS = ("itr_mi_bits_per_min", "itr_mi_ci_low", "itr_mi_ci_high", "itr_mi_pooled_bits_per_min",
               "itr_mi_pooled_bits_per_decision", "itr_mi_pooled_bias_bits_per_decision",
               "itr_wolpaw_bits_per_min", "balanced_online_accuracy", "movement_recall",
               "false_movements_per_min", "decoder_travel_share", "decoder_travel_share_ci_low",
               "decoder_travel_share_ci_high", "decoder_travel_share_pooled", "honest_episodes")


def honest_stats(rows: list[dict]) -> dict:
    """Per cell: means over episodes (bootstrap CI of the mean for the MI bit rate and the
    decoder's travel share), the MI bit rate of all the cell's independent decisions pooled
    into one confusion matrix, and the pooled travel share (sum of decoder travel over all)."""
    itr = finite_values(r.get("itr_mi_bits_per_min") for r in rows)
    share = finite_values(r.get("decoder_travel_share") for r in rows)
    counted = [(_confusion(r.get("itr_confusion")), _num(r.get("itr_minutes"))) for r in rows]
    counted = [(c, m) for c, m in counted if c is not None and m is not None]
    pooled = pooled_itr([c for c, _ in counted], [m for _, m in counted])
    travel = [sum(finite_values(r.get(k) for r in rows)) for k in
              ("decoder_travel_rad", "voice_travel_rad", "pose_travel_rad")]
    itr_ci, share_ci = bootstrap_interval(itr, np.mean), bootstrap_interval(share, np.mean)
    return {
        "itr_mi_bits_per_min": _mean(itr), "itr_mi_ci_low": itr_ci[0], "itr_mi_ci_high": itr_ci[1],
        "itr_mi_pooled_bits_per_min": pooled["bits_per_min"],
        "itr_mi_pooled_bits_per_decision": pooled["bits_per_decision"],
        "itr_mi_pooled_bias_bits_per_decision": pooled["bias_bits_per_decision"],
        "itr_wolpaw_bits_per_min": _mean(r.get("itr_wolpaw_bits_per_min", r.get("itr_bits_per_min"))
                                         for r in rows),
        "balanced_online_accuracy": _mean(r.get("balanced_online_accuracy") for r in rows),
        "movement_recall": _mean(r.get("movement_recall") for r in rows),
        "false_movements_per_min": _mean(r.get("false_movements_per_min") for r in rows),
        "decoder_travel_share": _mean(share), "decoder_travel_share_ci_low": share_ci[0],
        "decoder_travel_share_ci_high": share_ci[1],
        "decoder_travel_share_pooled": decoder_share(*travel) if share else math.nan,
        # episodes these figures stand on (rows written before them have none)
        "honest_episodes": len(itr),
    }


def _num(value):
    vals = finite_values([value])
    return vals[0] if vals else None


def _confusion(value):
    """A row's confusion matrix: a list, or its JSON text as sweep.csv holds it."""
    if isinstance(value, str):
        try:
            value = json.loads(value) if value else None
        except json.JSONDecodeError:
            return None
    return value if isinstance(value, (list, tuple, np.ndarray)) and len(value) else None


def success_within(row: dict, limit_s: float | None) -> bool:
    """Grasped, and (when a limit is given) within `limit_s` seconds."""
    if not row.get("success") or row.get("error"):
        return False
    if limit_s is None:
        return True
    t = row.get("time_to_grasp_s")
    return t is not None and math.isfinite(float(t)) and float(t) <= limit_s


def outcome(row: dict, limit_s: float | None = None) -> str:
    """One word for how an episode ended: success, slow (grasped after the limit), the twin's
    failure reason, or timeout in the phase the user was working on."""
    if row.get("error"):
        return "error"
    if row.get("success"):
        return "success" if success_within(row, limit_s) else "slow"
    reason = str(row.get("reason") or "")
    if reason and reason not in ("in progress", "timeout"):
        return reason.split(":")[0]
    return f"timeout in {row.get('user_phase') or '?'}"


def outcome_counts(rows: list[dict], limit_s: float | None = None) -> dict[str, int]:
    counts: dict[str, int] = defaultdict(int)
    for r in rows:
        counts[outcome(r, limit_s)] += 1
    return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


def cell_stats(rows: list[dict], limit_s: float | None = None) -> dict:
    """Success rate (Wilson CI), median time to grasp (bootstrap CI) and means of one gain pair."""
    n = len(rows)
    wins = sum(success_within(r, limit_s) for r in rows)
    low, high = wilson_interval(wins, n)
    times = [r.get("time_to_grasp_s") for r in rows if success_within(r, limit_s)]
    t_low, t_high = bootstrap_interval(times, np.median)
    gain = pooled_hitl_gain(rows)
    return {
        "ka": rows[0]["ka"], "kh": rows[0]["kh"], "episodes": n, "successes": wins,
        "success_rate": wins / n if n else math.nan, "ci_low": low, "ci_high": high,
        "median_time_s": _median(times), "time_ci_low": t_low, "time_ci_high": t_high,
        # every grasp up to the scenario's timeout, also those slower than the limit
        "grasps_any_time": sum(success_within(r, None) for r in rows),
        "success_rate_any_time": sum(success_within(r, None) for r in rows) / n if n else math.nan,
        "median_time_any_s": _median(r.get("time_to_grasp_s") for r in rows if success_within(r, None)),
        "online_accuracy": _mean(r.get("online_accuracy") for r in rows),
        # Wolpaw's (equiprobable classes, plain accuracy; kept for older readers): see HONEST_KEYS
        "itr_bits_per_min": _mean(r.get("itr_bits_per_min") for r in rows),
        **honest_stats(rows),
        "accuracy_with_hitl": gain["with_hitl"], "accuracy_without_hitl": gain["without_hitl"],
        "hitl_gain_points": gain["points"], "hitl_gain_ci_low": gain["ci"][0],
        "hitl_gain_ci_high": gain["ci"][1],
        "errors": sum(bool(r.get("error")) for r in rows),
        "outcomes": outcome_counts(rows, limit_s),
        "phase_median_s": {p: _median(r.get(f"phase_{p}_s") for r in rows)
                           for p in ("turn", "reach", "grasp", "lift")},
    }


def goal_row_summary(row: dict) -> dict:
    """A sweep row's goal-selection columns (a dict or sweep.csv's text) as the episode summary
    keys brave_sim.metrics.selection.pooled_selection_bits pools."""
    return {"confusion": _confusion(row["goal_confusion"]), "selecting_min": float(row["goal_selecting_min"]),
            "brain_proposals": int(float(row["goal_brain_proposals"])),
            "brain_right": int(float(row["goal_brain_right"]))}


def goal_stats(rows: list[dict], limit_s: float | None = None) -> dict | None:
    """Goal selection's figures of one cell (None without goal rows): the loop's MI bit rate
    over the brain's proposals pooled per subject (median over subjects, and all pooled), their
    accuracy, the first proposal's, and who chose what was grasped."""
    from brave_sim.metrics.selection import pooled_selection_bits

    goal_rows = [r for r in rows if _confusion(r.get("goal_confusion")) is not None]
    if not goal_rows:
        return None
    by_subject: dict = defaultdict(list)
    for r in goal_rows:
        by_subject[str(r.get("subject", ""))].append(goal_row_summary(r))
    per_subject = {k: pooled_selection_bits(v) for k, v in sorted(by_subject.items())}
    pooled = pooled_selection_bits([goal_row_summary(r) for r in goal_rows])
    firsts = [str(r.get("goal_first_right")) in ("True", "1", "true") for r in goal_rows
              if str(r.get("goal_first_right")) not in ("", "None", "nan")]
    wins = [r for r in goal_rows if success_within(r, limit_s)]
    return {
        "bits_per_min": _median(v["bits_per_min"] for v in per_subject.values()),
        "bits_per_min_pooled": pooled["bits_per_min"],
        "bits_per_decision_pooled": pooled["bits_per_decision"],
        "bias_bits_per_decision_pooled": pooled["bias_bits_per_decision"],
        "decisions": pooled["n_independent"], "accuracy": pooled["accuracy"],
        "seconds_per_decision": pooled["seconds_per_decision"],
        "first_proposal_accuracy": (sum(firsts) / len(firsts)) if firsts else math.nan,
        "undone_per_episode": _mean(r.get("goal_undone") for r in goal_rows),
        "grasps_chosen_by_brain": sum(1 for r in wins if r.get("goal_chosen_by") == "brain"),
        "grasps_chosen_by_default": sum(1 for r in wins if r.get("goal_chosen_by") == "default"),
        "per_subject": {k: {"bits_per_min": v["bits_per_min"], "accuracy": v["accuracy"],
                            "decisions": v["n_independent"]} for k, v in per_subject.items()},
    }


def gain_cells(rows: list[dict], limit_s: float | None = None) -> list[dict]:
    """One stats dict per (K_a, K_h), sorted by K_a then K_h."""
    groups: dict[tuple[float, float], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(float(r["ka"]), float(r["kh"]))].append(r)
    cells = [cell_stats(groups[k], limit_s) for k in sorted(groups)]
    for cell, key in zip(cells, sorted(groups)):
        goal = goal_stats(groups[key], limit_s)
        if goal is not None:
            cell["goal_selection"] = goal
        if key[0] == 0 and any("goal_chosen_by" in r for r in groups[key]):
            cell["goal_select_voice_alone"] = True  # goal selection at K_a = 0: the brain chose nothing
    return cells


def best_cell(cells: list[dict]) -> dict:
    """Highest success rate; ties go to the shorter median time, then the higher lower CI bound."""
    if not cells:
        raise ValueError("no cells")

    def rank(c):
        t = c["median_time_s"]
        return (c["success_rate"], -(t if math.isfinite(t) else math.inf), c["ci_low"])

    return max(cells, key=rank)


def summarize(rows: list[dict], limit_s: float | None = None, extra: dict | None = None) -> dict:
    """The sweep's summary.json: best gains with CIs, episode count, HITL accuracy gain."""
    cells = gain_cells(rows, limit_s)
    best = best_cell(cells)
    overall = pooled_hitl_gain(rows)
    summary = {
        "best": {k: best[k] for k in ("ka", "kh", "success_rate", "ci_low", "ci_high", "median_time_s",
                                      "time_ci_low", "time_ci_high", "episodes", "online_accuracy",
                                      "itr_bits_per_min") + HONEST_KEYS},
        "episodes": len(rows),
        "errors": sum(bool(r.get("error")) for r in rows),
        "success_limit_s": limit_s,
        "outcomes": outcome_counts(rows, limit_s),
        "best_outcomes": best["outcomes"],
        "best_phase_median_s": best["phase_median_s"],
        # points of cumulative accuracy gained with HITL corrections over the session(s) at the
        # best gains (all their decisions pooled; CI: bootstrap over episodes)
        "hitl_accuracy_gain": best["hitl_gain_points"],
        "hitl_accuracy_gain_ci": [best["hitl_gain_ci_low"], best["hitl_gain_ci_high"]],
        "accuracy_with_hitl": best["accuracy_with_hitl"],
        "accuracy_without_hitl": best["accuracy_without_hitl"],
        "hitl_accuracy_gain_all_gains": overall["points"],
        "hitl_accuracy_gain_all_gains_ci": overall["ci"],
        "cells": cells,
    }
    if best.get("goal_select_voice_alone"):
        summary["best"]["goal_select_voice_alone"] = True
    elif best.get("goal_selection"):  # its decisions move nothing: the goal figures are the cell's
        summary["best"]["goal_selection"] = best["goal_selection"]
    decoder_cells = [c for c in cells if c["ka"] > 0]
    if decoder_cells:
        # K_a = 0 moves nothing by the decoder, so it has no HITL gain: the best cell where the
        # decoder does move the arm, with its gain, beside it (the best itself when its K_a > 0,
        # so a one-cell sweep such as scenarios/brain_synthetic.toml's has it too)
        top = best if best["ka"] > 0 else best_cell(decoder_cells)
        summary["best_with_decoder"] = {k: top[k] for k in (
            "ka", "kh", "success_rate", "ci_low", "ci_high", "median_time_s", "episodes",
            "hitl_gain_points", "hitl_gain_ci_low", "hitl_gain_ci_high", "online_accuracy",
            "itr_bits_per_min") + HONEST_KEYS}
        bwd = summary["best_with_decoder"]
        goal = top.get("goal_selection")
        # the loop's bit rate: goal selection's over its proposals (median over subjects), else
        # the MI over the cell's independent decisions pooled
        bwd["bits_per_min"] = goal["bits_per_min"] if goal else top["itr_mi_pooled_bits_per_min"]
        if goal:
            bwd["goal_selection"] = goal
        alone = [c for c in cells if c["ka"] == 0 and c["kh"] == top["kh"]]
        if alone:  # voice alone on the same seeds, beside every figure with the decoder
            summary["voice_alone"] = {k: alone[0][k] for k in (
                "ka", "kh", "success_rate", "ci_low", "ci_high", "median_time_s", "episodes")}
    if extra:
        summary.update(extra)
    return summary
