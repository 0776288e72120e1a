"""The cue-recording engine: a cue-based session on any EEG source, returned as an annotated Raw.

`brave calibrate`, the session's calibrate and operating-point steps and the research scripts
record through `record_calibration`; what sees the session as it runs (the cue display, the LSL
markers, the crash-safe writer) is an observer (brave_sim.session.observers).
"""
from __future__ import annotations

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.progress import tasks_of
from brave_sim.session.observers import notify


def record_calibration(spec: str, n_trials: int, seed: int = 0, trial_s: float = 4.0,
                       rest_s: float = 2.0, subject: int = 0, classes=("left", "right", "idle"),
                       log=print, cohort_seed: int | None = None, progress=None,
                       observers=None, wall_clock: bool = False, stall_s: float = 3.0):
    """Run a cue-based session on the source `spec`; return it as an annotated MNE Raw (volts).

    An intent-driven source (synthetic) is told each cue and runs on simulated time, or on wall
    time with `wall_clock` (so a person or a browser can follow its cues); any other source (LSL,
    BrainFlow, replay) runs on wall time. `progress` (brave_sim.progress, None: silent) counts
    the cues. `observers` (brave_sim.session.observers.CalibrationObserver) see the schedule,
    every chunk and cue; None: the cues printed through `log` on wall time (TerminalCues), none
    on simulated time. A source that sends nothing for `stall_s` seconds of its clock stops it
    (BraveError, naming where observers with a `kept` path keep the recording).
    """
    import mne

    from brave_sim.clock import SimClock, WallClock
    from brave_sim.eeg import make_source
    from brave_sim.eeg.synthetic import calibration_schedule
    from brave_sim.interfaces import IntentDriven

    if n_trials < 2:
        raise BraveError("--trials must be at least 2 per class.")
    synthetic = spec.strip().lower().startswith("synthetic")
    simulated = synthetic and not wall_clock
    clock = SimClock() if simulated else WallClock()
    if observers is None:
        from brave_sim.session.markers import TerminalCues

        observers = [] if simulated else [TerminalCues(log)]
    options = {}
    if synthetic and cohort_seed is not None:
        from brave_sim.eeg.synthetic import cohort_member

        options["params"] = cohort_member(subject, cohort_seed)
    elif cohort_seed is not None:
        raise BraveError("--cohort-seed applies to the synthetic source only.")
    source = make_source(spec, clock, seed=seed, subject=subject, **options)
    try:
        sfreq = float(source.info.sfreq)
        _, trials = calibration_schedule(n_trials, classes, seed, sfreq, trial_s, rest_s)
        driven = isinstance(source, IntentDriven)
        chunks, stamps, cue_times = [], [], []
        t_start = clock.now()
        stall = _Stall(t_start, stall_s)
        notify(observers, "on_start", ch_names=list(source.info.ch_names), sfreq=sfreq,
               trials=list(trials), trial_s=trial_s, rest_s=rest_s, t_start=t_start)
        task = tasks_of(progress).task(len(trials), f"recording: cue 1/{len(trials)}")
        for onset, label in trials + [(trials[-1][0] + trial_s + rest_s, None)]:
            _run_until(clock, source, t_start + onset, chunks, stamps, simulated, observers, stall)
            if label is None:
                break
            if cue_times:
                task.advance(description=f"recording: cue {len(cue_times) + 1}/{len(trials)} ({label})")
            cue_times.append((clock.now(), label))
            notify(observers, "on_cue", clock.now(), label, trial_s)
            if driven:
                source.set_intent(label)
            _run_until(clock, source, t_start + onset + trial_s, chunks, stamps, simulated, observers,
                       stall)
            if driven:
                source.set_intent("idle")
            notify(observers, "on_rest", clock.now())
        task.advance(description="recording")
        task.close()
    except _Stalled as exc:
        at = (f"at cue {len(cue_times)} of {len(trials)}" if cue_times
              else f"before the first of {len(trials)} cues")
        kept = [str(o.kept) for o in observers or () if getattr(o, "kept", None)]
        raise BraveError(f"the source {spec} stopped sending for {exc.args[0]:.1f} s {at}"
                         + (f"; what was recorded is in {', '.join(kept)}." if kept else ".")) from None
    finally:
        try:
            notify(observers, "on_end", clock.now())
        finally:
            source.close()
    if not chunks:
        raise BraveError(f"the source {spec} delivered no samples.")
    data = np.concatenate(chunks, axis=1)
    ts = np.concatenate(stamps)
    onsets = [(ts.searchsorted(t) / sfreq, label) for t, label in cue_times]
    info = mne.create_info(list(source.info.ch_names), sfreq, "eeg")
    raw = mne.io.RawArray(np.nan_to_num(data) * 1e-6, info, verbose="error")
    raw.set_annotations(mne.Annotations([o for o, _ in onsets], [trial_s] * len(onsets),
                                        [lab for _, lab in onsets]))
    return raw


class _Stalled(Exception):
    """The source sent nothing for args[0] seconds."""


class _Stall:
    """When the last sample came, to stop a recording whose source went quiet."""

    def __init__(self, t: float, limit_s: float):
        self.last, self.limit_s = t, limit_s

    def check(self, t: float, n_samples: int) -> None:
        if n_samples:
            self.last = t
        elif t - self.last >= self.limit_s:
            raise _Stalled(t - self.last)


def _run_until(clock, source, t_end, chunks, stamps, simulated, observers=(), stall=None, tick=0.04):
    while clock.now() < t_end - 1e-9:
        clock.advance(min(tick, t_end - clock.now())) if simulated else clock.sleep_until(
            min(clock.now() + tick, t_end))
        chunk = source.read()
        if stall is not None:
            stall.check(clock.now(), chunk.n_samples)
        if chunk.n_samples:
            data = np.asarray(chunk.data, dtype=np.float64)
            ts = np.asarray(chunk.timestamps, dtype=np.float64)
            chunks.append(data)
            stamps.append(ts)
            notify(observers, "on_chunk", data, ts)
