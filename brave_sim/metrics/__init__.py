"""The figures the loop, the study, the reports and `brave eval` all compute, kept below them all.

    decisions  the honest closed-loop decision figures: mutual-information ITR, movement recall,
               false movements per minute at rest, balanced accuracy
    episode    Wolpaw's ITR over independent decisions, path efficiency, overshoot, accuracy
               curves, Wilson and bootstrap intervals, the median of what is finite

Names are imported on first use (PEP 562), so a light importer does not pay for scipy.
"""
from __future__ import annotations

from brave_sim.lazy import lazy_exports

_EXPORTS = {
    "balanced_accuracy": "decisions", "confusion_matrix": "decisions",
    "decision_metrics": "decisions", "decisions_from_events": "decisions",
    "false_movements_per_min": "decisions", "movement_recall": "decisions",
    "mutual_information_bits": "decisions", "mutual_information_itr": "decisions",
    "pooled_itr": "decisions",
    "bootstrap_interval": "episode", "finite_median": "episode", "finite_values": "episode", "cumulative_accuracy": "episode",
    "independent_decisions": "episode", "information_transfer_rate": "episode",
    "overshoot": "episode", "path_efficiency": "episode", "resample_curve": "episode",
    "wilson_interval": "episode", "wolpaw_bits": "episode", "trial_vote": "decisions",
}

__all__ = sorted(_EXPORTS)


__getattr__ = lazy_exports(__name__, _EXPORTS, globals())
