"""One sweep episode: run the loop headless with the spec's gains, then measure it.

`EpisodeJob(scenario)(spec)` calls brave_sim.loop.run_episode with ka/kh/subject overrides in
a scratch folder, reads back its summary and events.jsonl, and returns one CSV row (plus the
two cumulative-accuracy curves under the private key `_curves`). It is a plain picklable
object, so Ray ships it to worker processes (or cluster nodes) unchanged.
"""
from __future__ import annotations

import json
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from brave_sim.study.grid import EpisodeSpec
from brave_sim.study.hitl_replay import replay_decisions
from brave_sim.control.travel import decoder_share
from brave_sim.metrics.decisions import decision_metrics
from brave_sim.metrics.episode import cumulative_accuracy
from brave_sim.study.trajectory import count_drops, path_metrics, phase_windows, trajectory_from_events

#: Rate of the joint-angle lines the sweep asks the loop for (overshoot needs more than 10 Hz).
ARM_EVENTS_HZ = 50.0

#: Summary fields copied into the row as they are.
SUMMARY_FIELDS = ("success", "reason", "time_to_grasp_s", "sim_time_s", "wall_time_s",
                  "realtime_factor", "decisions", "online_accuracy", "voice_commands",
                  "mode_switches", "rejections", "confirmations", "stops", "lifted_height",
                  "held_s", "user_phase", "decoder", "voice", "eeg_source")


def read_events(path: Path) -> list[dict]:
    """events.jsonl as dicts; a truncated last line (a killed run) is skipped."""
    events = []
    if not Path(path).exists():
        return events
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                events.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return events


def _plan(events: list[dict]) -> dict:
    """The user's grasp targets from the `start` event; a per-finger table becomes an array."""
    for e in events:
        if e.get("event") == "start" and isinstance(e.get("plan"), dict):
            return {k: np.asarray(list(v.values()) if isinstance(v, dict) else v, float)
                    for k, v in e["plan"].items()}
    return {}


def travel_fields(summary: dict) -> dict:
    """Who moved the arm, from the loop's applied-travel ledger (brave_sim.control.travel);
    nan where the summary predates it."""
    travel = summary.get("travel_rad") or {}
    parts = [travel.get(k) for k in ("decoder_rad", "voice_rad", "pose_rad")]
    if any(p is None for p in parts):
        return dict(decoder_travel_rad=math.nan, voice_travel_rad=math.nan, pose_travel_rad=math.nan,
                    decoder_cancelled_travel_rad=math.nan, decoder_travel_share=math.nan)
    return dict(decoder_travel_rad=float(parts[0]), voice_travel_rad=float(parts[1]),
                pose_travel_rad=float(parts[2]),
                decoder_cancelled_travel_rad=float(travel.get("decoder_cancelled_rad", 0.0)),
                decoder_travel_share=decoder_share(*parts))


def measure_episode(summary: dict, events: list[dict], ka: float, kh: float,
                    itr_window_s: float = 1.0, curve_points: int = 120) -> dict:
    """Every per-episode metric of the study from the loop's summary and event log."""
    row = {k: summary.get(k) for k in SUMMARY_FIELDS}
    row["success"] = int(bool(summary.get("success")))
    t_grasp = summary.get("time_to_grasp_s")
    row["time_to_grasp_s"] = math.nan if t_grasp is None else float(t_grasp)
    latency = summary.get("latency_ms") or {}
    row["latency_p50_ms"] = latency.get("p50")
    row["latency_p99_ms"] = latency.get("p99")
    row["words_said"] = sum(1 for e in events if e.get("event") == "user_says")
    row["nudges"] = sum(1 for e in events if e.get("event") == "nudge")

    outcomes = replay_decisions(events, ka, kh)
    n = len(outcomes)
    if n:
        raw = cumulative_accuracy(outcomes.correct_without_hitl)
        hitl = cumulative_accuracy(outcomes.correct_with_hitl)
        row["accuracy_without_hitl"] = float(raw[-1])
        row["cancelled_steps"] = int(outcomes.cancelled.sum())
        if ka == 0:
            # the decoder's actions are multiplied by zero: the arm does only what the voice
            # says, so "with HITL" would count K_a = 0, not corrections (no gain is defined)
            row.update(accuracy_with_hitl=math.nan, hitl_gain_points=math.nan)
        else:
            row["accuracy_with_hitl"] = float(hitl[-1])
            row["hitl_gain_points"] = 100.0 * (float(hitl[-1]) - float(raw[-1]))
        keep = np.unique(np.linspace(0, n - 1, min(n, curve_points)).round().astype(int))
        if ka != 0:  # running counts (not ratios), so episodes chain into a session exactly
            row["_curves"] = {"t": outcomes.t[keep].round(4).tolist(),
                              "n": (keep + 1).tolist(),
                              "correct_without_hitl":
                                  np.cumsum(outcomes.correct_without_hitl)[keep].tolist(),
                              "correct_with_hitl": np.cumsum(outcomes.correct_with_hitl)[keep].tolist(),
                              "duration_s": float(summary.get("sim_time_s") or outcomes.t[-1])}
    else:
        row.update(accuracy_without_hitl=math.nan, accuracy_with_hitl=math.nan,
                   hitl_gain_points=math.nan, cancelled_steps=0)
    # the MI bit rate (headline), Wolpaw's beside it, recall, false movements, balanced accuracy
    row.update(decision_metrics(outcomes.t, outcomes.decoded, outcomes.intent, window_s=itr_window_s))
    row.update(travel_fields(summary))
    goal = summary.get("goal_selection")
    if goal:  # control.design = "goal_select": what the brain chose (brave_sim.metrics.selection)
        row.update(goal_confusion=goal["confusion"], goal_selecting_min=goal["selecting_min"],
                   goal_brain_proposals=goal["brain_proposals"], goal_brain_right=goal["brain_right"],
                   goal_first_right=goal["first_proposal_right"], goal_undone=goal["undone"],
                   goal_chosen_by=goal["grasp_chosen_by"] or "")

    end_t = float(summary.get("sim_time_s") or (outcomes.t[-1] if n else 0.0))
    traj = trajectory_from_events(events)
    if traj is not None and traj.t.size:
        row.update(path_metrics(traj, _plan(events), phase_windows(events, end_t)))
        # drops seen in the joint log, or at least the one the twin ended the episode for
        twin_drop = str(summary.get("reason") or "").startswith("dropped")
        row["object_drops"] = max(count_drops(traj), int(twin_drop))
    else:
        row["object_drops"] = math.nan
    row["phases_done"] = sum(1 for e in events if e.get("event") == "user_phase_done")
    # where the time went: seconds the user spent on each grasp phase (mode switch included)
    for phase, (t0, t1) in phase_windows(events, end_t).items():
        row[f"phase_{phase}_s"] = round(t1 - t0, 4)
    return row


class EpisodeJob:
    """Runs one spec headless and measures it; picklable (ships to Ray workers)."""

    def __init__(self, scenario, backend: str = "sim", keep_dir: str | Path | None = None,
                 itr_window_s: float = 1.0, overrides: dict | None = None,
                 subject_overrides: list[dict] | None = None):
        self.scenario = scenario
        #: scenario overrides per subject (subject i runs with entry i); None: the scenario's
        self.subject_overrides = None if subject_overrides is None else [dict(d) for d in subject_overrides]
        self.backend = backend
        self.keep_dir = None if keep_dir is None else str(keep_dir)
        self.itr_window_s = float(itr_window_s)
        self.overrides = dict(overrides or {})

    def overrides_for(self, spec: EpisodeSpec) -> dict:
        # events must be on (the metrics come from them), with joint angles at 50 Hz
        extra = self.subject_overrides[spec.subject] if self.subject_overrides else {}
        return dict(self.overrides, ka=spec.ka, kh=spec.kh, subject=spec.subject,
                    record__events=True, record__arm_events_hz=ARM_EVENTS_HZ, **extra)

    def __call__(self, spec: EpisodeSpec) -> dict:
        from brave_sim.loop import run_episode

        scratch = None
        if self.keep_dir is not None:
            out = Path(self.keep_dir) / spec.key
        else:
            scratch = tempfile.mkdtemp(prefix="brave-sweep-")
            out = Path(scratch)
        try:
            summary = run_episode(self.scenario, out, seed=spec.seed, backend=self.backend,
                                  **self.overrides_for(spec))
            events = read_events(out / "events.jsonl")
            return measure_episode(summary, events, spec.ka, spec.kh, itr_window_s=self.itr_window_s)
        finally:
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)
