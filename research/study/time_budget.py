"""Where an episode's time goes: phases, mode switches, words, waiting, servo limits, the cup.

Runs a few headless episodes of a scenario (gains and overrides from the command line) and
breaks each one down from its events.jsonl:
  - seconds per grasp phase (turn, reach, grasp, lift, hold) from the user model's events;
  - mode switches: time from saying the mode word to the controller's `mode` event;
  - voice: words said x (word duration + recognition latency), i.e. the time the voice
    channel is busy, and how many of them were nudges / "no" / mode words;
  - arm motion: the decoder-driven speed K_a x rate against the servo limit, and how much of
    the episode the smoothed arm lagged its targets (ruckig / servo velocity bound);
  - the cup: how far it was pushed across the table before the grasp (collisions).
Not a test; prints a table and writes JSON.

    nice -n 10 .venv/bin/python -m research.study.time_budget scenarios/sweep_simulated.toml \
        --ka 0.02 --kh 0.08 --seeds 0-9 --set decoder__accuracy=1.0 --out docs/results/study/time_budget/acc100.json
"""
from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np


def _parse_range(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def _flat_latency_s(sc) -> float:
    """The recognition latency the budget charges per word: the simulated voice's
    `latency_ms`; for the other kinds that model's default, as the figures were computed."""
    from brave_sim.config import SimulatedVoice

    voice = sc.voice if sc.voice.kind == "simulated" else SimulatedVoice()
    return voice.latency_ms / 1000.0


def breakdown(events: list[dict], summary: dict, word_s: float, latency_s: float,
              cup_shift_m: float | None) -> dict:
    from brave_sim.study.trajectory import phase_windows
    end = float(summary.get("sim_time_s") or 0.0)
    t_grasp = summary.get("time_to_grasp_s")
    out = {"success": bool(summary.get("success")), "reason": summary.get("reason"),
           "time_to_grasp_s": t_grasp, "end_s": end}
    windows = phase_windows(events, end)
    for phase, (t0, t1) in windows.items():
        out[f"phase_{phase}_s"] = round(t1 - t0, 3)
    done = [e["t"] for e in events if e.get("event") == "user_phase_done" and e.get("phase") == "lift"]
    if done and t_grasp is not None:
        out["phase_hold_s"] = round(float(t_grasp) - float(done[0]), 3)
    said = [e for e in events if e.get("event") == "user_says"]
    modes = {"base", "elbow", "fingers", "hand", "arm"}
    out["words"] = len(said)
    out["words_mode"] = sum(e["word"] in modes for e in said)
    out["words_nudge"] = sum(e["word"] in ("up", "down", "left", "right") for e in said)
    out["words_no"] = sum(e["word"] == "no" for e in said)
    out["words_other"] = out["words"] - out["words_mode"] - out["words_nudge"] - out["words_no"]
    out["voice_busy_s"] = round(len(said) * (word_s + latency_s), 3)
    # mode switch: from the mode word to the controller's mode event
    switch = []
    mode_events = [e for e in events if e.get("event") == "mode"]
    for e in said:
        if e["word"] in modes:
            later = [m["t"] for m in mode_events if m["t"] >= e["t"]]
            if later:
                switch.append(later[0] - e["t"])
    out["mode_switches"] = len(mode_events)
    out["mode_switch_s_total"] = round(float(sum(switch)), 3)
    # the user's idle intent while a phase still needed travel: waiting (reaction, settling)
    intents = [(e["t"], e["intent"]) for e in events if e.get("event") == "intent"]
    moving = 0.0
    for (t0, a), (t1, _) in zip(intents, intents[1:] + [(end, "idle")]):
        if a != "idle":
            moving += t1 - t0
    out["imagining_s"] = round(moving, 3)
    decisions = [e for e in events if e.get("event") == "decision"]
    out["decisions_moving"] = sum(e["label"] != "idle" for e in decisions)
    # arm lag: how often the smoothed arm is more than 0.05 rad behind its targets
    arm = [e for e in events if e.get("event") == "arm"]
    if arm:
        lag = np.array([np.max(np.abs(np.subtract(e["targets"], e["positions"]))) for e in arm])
        out["arm_lag_gt_0p05_frac"] = round(float(np.mean(lag > 0.05)), 3)
    out["cup_shift_mm"] = None if cup_shift_m is None else round(1000 * cup_shift_m, 1)
    out["rejections"] = summary.get("rejections")
    out["stops"] = summary.get("stops")
    out["goes_back"] = sum(1 for e in events if e.get("event") == "user_goes_back")
    return out


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("scenario")
    p.add_argument("--ka", type=float, required=True)
    p.add_argument("--kh", type=float, required=True)
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--subjects", default="0")
    p.add_argument("--base-seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE scenario override")
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args()

    import brave_sim.backends.mujoco_backend as mb
    from brave_sim.loop import run_episode
    from brave_sim.scenario import load_scenario
    from brave_sim.study.episode import read_events

    shifts: list = []
    original_close = mb.MujocoBackend.close

    def close(self):  # note how far the object was pushed on the table in this episode
        try:
            if getattr(self, "_budget_start", None) is not None:
                shifts.append(self._budget_shift)
        finally:
            original_close(self)

    original_advance = mb.MujocoBackend.advance

    def advance(self, dt):
        original_advance(self, dt)
        phys = self.physics
        pos = np.asarray(phys.object_position(), float)
        if not hasattr(self, "_budget_start"):
            self._budget_start = pos.copy()
            self._budget_shift = 0.0
        if phys.object_height() < 0.01:  # on the table: horizontal push = collision
            self._budget_shift = max(self._budget_shift, float(np.hypot(*(pos - self._budget_start)[:2])))

    mb.MujocoBackend.close, mb.MujocoBackend.advance = close, advance
    scenario = load_scenario(a.scenario)
    overrides = {k: _value(v) for k, v in (s.split("=", 1) for s in a.set)}
    rows = []
    for subject in _parse_range(a.subjects):
        for seed in _parse_range(a.seeds):
            with tempfile.TemporaryDirectory() as tmp:
                summary = run_episode(scenario, Path(tmp), seed=a.base_seed + seed, ka=a.ka, kh=a.kh,
                                      eeg__subject=subject, record__arm_events_hz=20.0, **overrides)
                events = read_events(Path(tmp) / "events.jsonl")
            sc = scenario.with_overrides(**overrides) if overrides else scenario
            row = breakdown(events, summary, sc.voice.word_s, _flat_latency_s(sc),
                            shifts[-1] if shifts else None)
            row.update(seed=a.base_seed + seed, subject=subject)
            rows.append(row)
            print(json.dumps(row), flush=True)
    keys = [k for k in rows[0] if isinstance(rows[0][k], (int, float)) and not isinstance(rows[0][k], bool)
            and k not in ("seed", "subject")]
    med = {}
    for k in keys:
        vals = [r[k] for r in rows if isinstance(r.get(k), (int, float)) and r.get(k) is not None
                and not (isinstance(r[k], float) and math.isnan(r[k]))]
        med[k] = round(float(np.median(vals)), 3) if vals else None
    med["success_30s"] = sum(1 for r in rows if r["success"] and r["time_to_grasp_s"] <= 30.0)
    med["success_any"] = sum(1 for r in rows if r["success"])
    med["episodes"] = len(rows)
    med["reasons"] = {x: sum(1 for r in rows if r["reason"] == x) for x in {r["reason"] for r in rows}}
    print("MEDIANS", json.dumps(med))
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps({"args": vars(a) | {"out": str(a.out)}, "median": med, "episodes": rows},
                                    indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
