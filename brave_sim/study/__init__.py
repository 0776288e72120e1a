"""brave_sim.study: the closed-loop grasp study of the HITL gains K_a, K_h (`brave sweep`).

grid (gain lists/ranges -> episode specs), episode (run + measure one episode), runner (serial
or Ray), metrics (Wolpaw's ITR over independent decisions, path efficiency, overshoot, CIs),
decisions (the honest figures: mutual-information ITR, movement recall, false movements per
minute at rest, balanced accuracy), hitl_replay
(what each decision did after corrections), session (cumulative accuracy over a session),
aggregate (cells, best gains, summary), plots, sweep (all outputs).

Names load on first use, so `brave --help` does not pay for scipy and matplotlib.
"""
import importlib

_EXPORTS = {
    "best_cell": "aggregate", "gain_cells": "aggregate", "summarize": "aggregate",
    "EpisodeJob": "episode", "measure_episode": "episode", "read_events": "episode",
    "EpisodeSpec": "grid", "build_grid": "grid", "parse_subjects": "grid", "parse_values": "grid",
    "decision_metrics": "decisions", "mutual_information_itr": "decisions",
    "DecisionOutcomes": "hitl_replay", "replay_decisions": "hitl_replay",
    "bootstrap_interval": "metrics", "cumulative_accuracy": "metrics",
    "independent_decisions": "metrics", "information_transfer_rate": "metrics",
    "overshoot": "metrics", "path_efficiency": "metrics", "wilson_interval": "metrics",
    "wolpaw_bits": "metrics",
    "run_ray": "runner", "run_serial": "runner",
    "pooled_hitl_gain": "session", "session_curves": "session",
    "WALL_CLOCK_COLUMNS": "sweep", "read_csv": "sweep", "run_sweep": "sweep", "write_outputs": "sweep",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"brave_sim.study.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'brave_sim.study' has no attribute {name!r}")
