"""Behavioural latency on replayed real EEG: cue onset -> the decoder's first movement decision.

    .venv/bin/python -m research.study.make_replay_bundles --subjects S002,S003,S004,S005,S006 \
        --out runs/lat_bundles                      # each subject's bundle, trained on R04 + R08
    .venv/bin/python benchmarks/bench_behavioural_latency.py --bundles runs/lat_bundles

Prints figures; not a test. For each subject, its held-out run (R12) is replayed whole and in
order (`ReplaySource` on a simulated clock: the same samples a live run would get, faster than
real time) through the bundle's StreamingFilter and OnlineDecoder at 15 Hz decisions, at the
bundle's own threshold and hysteresis. For every cue (T1 left / T2 right annotation) the latency
is the time from its onset to the first decision within the trial (its annotation's duration)
that is a movement (left or right); a cue with none is "never". Printed beside it: the first
decision in the cued direction, and as the reference the same measure from every rest (T0)
onset within its rest period: how soon the decoder moves when nothing is cued; and, since a
rest begins with the last trial's imagery still in the decoder's window, the same from one window
(the bundle's, 1.2 s) after each rest onset. Decision times are
stream times of the decision's newest sample; the computation's milliseconds
(bench_end_to_end_latency.py) come on top. Rules: docs/latency.md.
"""
from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

MOVES = ("left", "right")
CUES = {"T1": "left", "T2": "right"}


def decisions_on(bundle: Path, recording: Path, rate_hz: float = 15.0):
    """(decision times, labels) of the bundle's OnlineDecoder on the whole recording, and the
    recording's annotations."""
    from brave_sim.clock import SimClock
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.eeg.filters import StreamingFilter, filter_options
    from brave_sim.eeg.replay import ReplaySource
    from brave_sim.interfaces import Chunk

    decoder = OnlineDecoder.from_bundle(bundle, decision_rate_hz=rate_hz)
    clock = SimClock()
    source = ReplaySource(str(recording), clock, realtime=True)
    filt = StreamingFilter(source.info.sfreq, len(source.info.ch_names),
                           **filter_options(decoder.manifest["filters"]))
    times, labels = [], []
    while not source.finished:
        clock.advance(1.0 / rate_hz)
        chunk = source.read()
        if chunk.n_samples:
            decoder.push(Chunk(np.asarray(filt.process(chunk.data), np.float32), chunk.timestamps, {}))
        decision = decoder.decide(clock.now())
        if decision is not None:
            times.append(clock.now())
            labels.append(decision.label)
    return np.asarray(times), np.asarray(labels), source.annotations


def first_after(times, labels, onset: float, end: float, wanted) -> float | None:
    """Seconds from `onset` to the first decision in [onset, end) with a label in `wanted`."""
    inside = (times >= onset) & (times < end) & np.isin(labels, list(wanted))
    hits = np.flatnonzero(inside)
    return float(times[hits[0]] - onset) if hits.size else None


def summary(latencies: list[float | None]) -> str:
    got = np.asarray([x for x in latencies if x is not None])
    never = sum(x is None for x in latencies)
    if not got.size:
        return f"n {len(latencies)}, never {never}"
    q1, med, q3 = np.percentile(got, [25, 50, 75])
    return (f"median {med:.2f} s, IQR {q1:.2f}-{q3:.2f} s, never {never}/{len(latencies)} "
            f"({100 * never / len(latencies):.0f} %)")


def main() -> None:
    from brave_sim.paths import shared_data_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bundles", type=Path, default=Path("runs/lat_bundles"))
    ap.add_argument("--subjects", default="S002,S003,S004,S005,S006")
    ap.add_argument("--run", default="R12")
    args = ap.parse_args()
    root = shared_data_dir() / "eeg" / "eegmmidb16"
    pooled = {"any": [], "cued": [], "rest": [], "rest_late": []}
    print(f"behavioural latency on replayed real EEG: EEGMMIDB {args.run}, each subject's own bundle "
          f"trained on R04 + R08 ({args.bundles}), decisions at 15 Hz, the bundle's threshold")
    for subject in [s.strip() for s in args.subjects.split(",") if s.strip()]:
        bundle = args.bundles / subject
        if not (bundle / "manifest.json").exists():
            print(f"{subject}: no bundle at {bundle} (make it with the command in this file's docstring)")
            continue
        times, labels, annotations = decisions_on(bundle, root / subject / f"{subject}{args.run}.edf")
        mine = {"any": [], "cued": [], "rest": [], "rest_late": []}
        window_s = int(json.loads((bundle / "manifest.json").read_text())["window"]) / 125.0
        for onset, duration, name in zip(annotations.onset, annotations.duration, annotations.description):
            end = onset + duration
            if name in CUES:
                mine["any"].append(first_after(times, labels, onset, end, MOVES))
                mine["cued"].append(first_after(times, labels, onset, end, (CUES[name],)))
            elif name == "T0":
                mine["rest"].append(first_after(times, labels, onset, end, MOVES))
                late = first_after(times, labels, onset + window_s, end, MOVES)
                mine["rest_late"].append(None if late is None else late + window_s)
        for key in pooled:
            pooled[key] += mine[key]
        shares = {c: round(float(np.mean(labels == c)), 2) for c in ("idle", *MOVES)}
        print(f"{subject}: cue -> first movement decision {summary(mine['any'])}; in the cued direction "
              f"{summary(mine['cued'])}; rest -> first movement {summary(mine['rest'])}, from one window "
              f"after its onset {summary(mine['rest_late'])}; "
              f"decisions {len(labels)} {shares}")
    print(f"ALL: cue -> first movement decision: {summary(pooled['any'])}")
    print(f"ALL: cue -> first decision in the cued direction: {summary(pooled['cued'])}")
    print(f"ALL (reference): rest onset -> first movement decision: {summary(pooled['rest'])}")
    print(f"ALL (reference): rest onset -> first movement decision from one window after it: "
          f"{summary(pooled['rest_late'])}")


if __name__ == "__main__":
    main()
