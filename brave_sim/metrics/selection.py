"""Goal selection's figures (control.design = "goal_select"): what the brain chose, and its bits.

Each proposal the decoder's evidence made is one independent decision among the task's
candidates (its evidence was cleared before it began), so the loop's bit rate is the mutual
information of the (goal, proposed) confusion over those decisions, per minute of the time
spent selecting them (brave_sim.metrics.decisions.pooled_itr pools episodes).
"""
from __future__ import annotations

import numpy as np

from brave_sim.metrics.decisions import pooled_itr


def selection_summary(goal: int, candidates: int, proposals: list, success: bool,
                      open_selection_s: float = 0.0) -> dict:
    """One episode's figures from the design's proposals ([began, t, candidate, how, outcome]);
    `open_selection_s`: a selection still running when the episode ended (its time counts:
    selecting that decides nothing carries no bits, it is not left out)."""
    confusion = np.zeros((candidates, candidates), int)
    minutes = max(0.0, float(open_selection_s)) / 60.0
    brain = [p for p in proposals if p[3] == "brain"]
    for began, t, candidate, _how, _outcome in brain:
        confusion[goal, candidate] += 1
        minutes += max(0.0, t - began) / 60.0
    first = proposals[0] if proposals else None
    return {"candidates": candidates, "goal": goal, "proposals": len(proposals),
            "brain_proposals": len(brain), "brain_right": int(confusion[goal, goal]),
            "first_proposal_right": None if first is None else bool(first[2] == goal),
            "first_proposal_s": None if first is None else first[1],
            "undone": sum(1 for p in proposals if p[4] == "undone"),
            "confusion": confusion.tolist(), "selecting_min": round(minutes, 6),
            # who chose what was grasped: the brain, the default pick (voice alone) or nothing
            "grasp_chosen_by": (next((p[3] for p in reversed(proposals) if p[4] == "confirmed"), None)
                                if success else None)}


def pooled_selection_bits(summaries: list[dict]) -> dict:
    """The loop's MI bit rate over the brain's proposals of several episodes (one subject):
    bits per decision, its Miller-Madow bias, bits per minute of selecting, decisions, accuracy."""
    rows = [s for s in summaries if s]
    out = pooled_itr([s["confusion"] for s in rows], [s["selecting_min"] for s in rows])
    n = sum(s["brain_proposals"] for s in rows)
    out["accuracy"] = round(sum(s["brain_right"] for s in rows) / n, 6) if n else None
    out["seconds_per_decision"] = (round(60.0 * sum(s["selecting_min"] for s in rows) / n, 4) if n else None)
    out["minutes_selecting"] = round(sum(s["selecting_min"] for s in rows), 6)
    if not n and out["minutes_selecting"] > 0:  # selected all along, decided nothing: no bits
        out.update(bits_per_min=0.0, bits_per_decision=0.0)
    return out
