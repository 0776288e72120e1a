"""brave_sim.study: the closed-loop grasp study of the HITL gains K_a, K_h (`brave sweep`).

grid (gain lists/ranges -> episode specs), episode (run + measure one episode), runner (serial
or Ray), hitl_replay (what each decision did after corrections), session (cumulative accuracy
over a session), aggregate (cells, best gains, summary), plots, sweep (all outputs). The figures themselves
(ITRs, recall, intervals) are brave_sim.metrics, shared with the reports and `brave eval`.

Names load on first use, so `brave --help` does not pay for scipy and matplotlib.
"""
from brave_sim.lazy import lazy_exports

_EXPORTS = {
    "best_cell": "aggregate", "gain_cells": "aggregate", "summarize": "aggregate",
    "EpisodeJob": "episode", "measure_episode": "episode", "read_events": "episode",
    "EpisodeSpec": "grid", "build_grid": "grid", "parse_subjects": "grid", "parse_values": "grid",
    "DecisionOutcomes": "hitl_replay", "replay_decisions": "hitl_replay",
    "run_ray": "runner", "run_serial": "runner",
    "pooled_hitl_gain": "session", "session_curves": "session",
    "WALL_CLOCK_COLUMNS": "sweep", "read_csv": "sweep", "run_sweep": "sweep", "write_outputs": "sweep",
}
__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports(__name__, _EXPORTS, globals())
