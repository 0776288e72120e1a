"""The summary of a run: the figures summary.json holds and the short text a person reads."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from brave_sim.atomic import write_json_atomic
from brave_sim.interfaces import ACTION_OF_CLASS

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
    false movements per minute of rest (brave_sim.metrics.decisions), and the applied travel per
    source with the decoder's share (brave_sim.control.travel)."""
    from brave_sim.metrics.decisions import decision_metrics, decisions_from_events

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
    """`summary` as summary.json at `path`, written whole or not at all."""
    write_json_atomic(path, summary, indent=2, sort_keys=True)


def episode_summary(scenario, *, seed: int, backend_kind: str, backend, decoder_name: str,
                    voice_name: str, user_name: str, user_phase, eeg, decisions, voice, control, task,
                    events, sim_time: float, error: str | None, wall_s: float, setup_s: float,
                    loop_cpu_s: float | None) -> dict:
    """What summary.json holds for one episode, from the loop's parts (brave_sim.loop.episode).

    The one place an episode's summary is written: `eeg` an EEGStage, `decisions` a
    DecisionStage, `voice` a VoiceStage, `control` a ControlStage, `task` a TaskStage,
    `events` the EventLog; `backend` the arm back-end (its `stats()` becomes `arm_link`)."""
    sc, dec, controller = scenario, decisions, control.controller
    status = task.status or {}
    sim_time = round(float(sim_time), 6)
    loop_wall = wall_s - setup_s
    corrections = controller.corrections
    summary = {
        "scenario": sc.name,
        "success": bool(status.get("success", False)) and error is None,
        "reason": status.get("reason") or ("timeout" if error is None else "error"),
        "time_to_grasp_s": None if task.time_to_grasp is None else round(task.time_to_grasp, 6),
        "sim_time_s": sim_time,
        "wall_time_s": round(wall_s, 4),
        # the loop's own speed; set-up (loading a bundle, building the twin) is `setup_s`
        "realtime_factor": (round(sim_time / loop_wall, 3) if loop_wall > 0 else None),
        "setup_s": round(setup_s, 4),
        # CPU seconds of this process in the loop: what one core gives on a shared machine
        "loop_cpu_s": None if loop_cpu_s is None else round(loop_cpu_s, 4),
        "decisions": dec.decisions,
        "online_accuracy": (round(dec.correct / dec.decisions, 6) if dec.decisions else None),
        # per intent: how often the decoder said what the user imagined, and how often
        "online_accuracy_by_intent": {k: {"accuracy": round(h / n, 6), "decisions": n}
                                      for k, (h, n) in sorted(dec.by_intent.items())},
        **hitl_accuracy(controller.outcomes, control.intents, sc.control.ka, sc.control.kh),
        **closed_loop_metrics(events.events, controller, dec.decoder),
        "latency_ms": percentiles_ms(dec.latencies),
        "backend": backend_kind,
        "seed": seed,
        "decoder": decoder_name,
        "voice": voice_name,
        "user": user_name,
        "eeg_source": sc.eeg.source,
        "ka": sc.control.ka,
        "kh": sc.control.kh,
        "voice_commands": voice.commands,
        # a live input device that stopped (brave_sim.voice.live): no words heard until it came back
        "voice_faults": voice.faults,
        **({"voice_outside_vocabulary": voice.outside_heard} if voice.outside else {}),
        **nudge_summary(controller.nudge_log, sc.control.kh, sc.control.nudge_halving),
        "mode_switches": events.count("mode"),
        "rejections": sum(1 for c in corrections if not c.accepted),
        "confirmations": sum(1 for c in corrections if c.accepted),
        "stops": events.count("stop"),
        "eeg_faults": dict(eeg.fault_counts),
        "fault_decisions": dec.fault_decisions,
        "adaptations": dec.adaptations,
        "shadow_twin": backend_kind != "sim" and getattr(backend, "shadow", None) is not None,
        "lifted_height": _num(status.get("lifted_height")),
        "held_s": _num(status.get("held_s")),
        "user_phase": user_phase,
        "error": error,
    }
    design = getattr(control, "design", None)
    if design is not None and design.shapes_decisions:  # discrete: the summary as before
        summary["control_design"] = dict(design=design.name, **design.summary())
    goal = getattr(task, "goal", None)
    if goal is not None and design is not None and not design.moves_on_decisions:  # goal selection
        from brave_sim.metrics.selection import selection_summary

        share = design.travel.decoder_share  # the autonomy moved the arm: who chose where to
        summary["travel_rad"] = design.travel.as_dict()
        summary["decoder_travel_share"] = round(share, 6) if np.isfinite(share) else None
        summary["goal_selection"] = selection_summary(goal, len(design.plans), design.proposals,
                                                      summary["success"], design.open_selection_s(sim_time))
    stats = getattr(backend, "stats", None)
    if callable(stats):
        from brave_sim.record import jsonable

        try:
            summary["arm_link"] = jsonable(stats())
        except Exception as exc:  # noqa: BLE001 - figures of a broken link are not worth a crash
            summary["arm_link"] = {"error": f"{type(exc).__name__}: {exc}"}
    return summary


def nudge_summary(nudge_log: list, kh: float, halving: bool) -> dict:
    """The voice steps used (what step halving changed): count, median and smallest step."""
    if not halving:
        return {}
    steps = [row[3] for row in nudge_log]
    return {"nudge_halving": True, "nudges": len(steps),
            "nudges_halved": sum(1 for s in steps if s < kh - 1e-12),
            "nudge_step_median": round(float(np.median(steps)), 6) if steps else None,
            "nudge_step_min": round(float(min(steps)), 6) if steps else None}


def hitl_accuracy(outcomes: list, intents: list, ka: float, kh: float) -> dict:
    """Accuracy of what the arm finally did, HITL corrections counted (docs/study.md).

    Per decision the user wanted the nudge direction when a nudge was applied, else its intent;
    what was executed is sign(K_a*a + K_h*H) with cancelled (rejected or vetoed) steps at a = 0.
    `accuracy_with_hitl`: executed == wanted over every decision; `executed_accuracy`: the
    decoded label == the intent over the decisions that were not cancelled. With K_a = 0 no
    decoded action is executed, so there is nothing a correction could change: None."""
    n = min(len(outcomes), len(intents))
    if n == 0 or ka == 0:
        return {"accuracy_with_hitl": None, "executed_accuracy": None, "cancelled_decisions": 0}
    with_hitl = kept = kept_right = cancelled = 0
    for (t, label, action, h, was_cancelled), intent in zip(outcomes[:n], intents[:n]):
        wanted = int(np.sign(h)) if h else ACTION_OF_CLASS.get(intent, 0)
        executed = int(np.sign(round(ka * action + kh * h, 12)))
        with_hitl += int(executed == wanted)
        cancelled += int(was_cancelled)
        if not was_cancelled:
            kept += 1
            kept_right += int(label == intent)
    return {"accuracy_with_hitl": round(with_hitl / n, 6),
            "executed_accuracy": round(kept_right / kept, 6) if kept else None,
            "cancelled_decisions": cancelled}


def _num(value):
    return None if value is None else round(float(value), 6)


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
    goal = summary.get("goal_selection")
    if goal:  # the 15 Hz decisions move nothing here: the proposals are the brain's decisions
        lines.append(f"  goal selection  {goal['brain_proposals']} proposal(s) by the brain among "
                     f"{goal['candidates']} cups, {goal['brain_right']} right, {goal['undone']} undone, "
                     f"{60 * goal['selecting_min']:.1f} s selecting; the grasp chosen by "
                     f"{goal['grasp_chosen_by'] or 'no one'}")
    elif summary.get("itr_mi_bits_per_min") is not None:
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
    if summary.get("voice_faults"):
        lines.append(f"  voice faults    {summary['voice_faults']} (the input device stopped; no words meanwhile)")
    if summary.get("error"):
        lines.append(f"  error           {summary['error']}")
    return "\n".join(lines)
