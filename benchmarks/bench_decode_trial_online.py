"""A whole-trial (4 s window) bundle in the online path, on recordings of subjects it never saw.

Replays each recording through the online signal path (StreamingFilter with the bundle's
filters -> OnlineDecoder: ICA matrix, 500-sample ring buffer, ensemble on onnxruntime, 15 Hz
decisions) in 5-sample chunks, and scores the decision taken when a cue's 4 s have just
filled the window (the first decision at or after cue + window/sfreq): argmax of left/right
against the cue. Also prints the single-decision compute latency (p50/p99) of every decision.

    .venv/bin/python benchmarks/bench_decode_trial_online.py --bundle /tmp/trial_bundle \\
        --files ../shared/data/eeg/eegmmidb16/S004 ... [--adaptation recentre]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def replay(decoder, raw, event_map: dict[str, str], filters: dict, chunk: int = 5) -> dict:
    """Decisions on one recording; returns per-cue (truth, decision at window fill) and latencies."""
    from brave_sim.eeg.filters import StreamingFilter, filter_options
    from brave_sim.interfaces import Chunk

    sfreq = raw.info["sfreq"]
    data = raw.get_data() * 1e6
    filt = StreamingFilter(sfreq, data.shape[0], **filter_options(filters))
    ann = raw.annotations
    first = raw.first_samp / sfreq
    cues = [(float(o - first + decoder.window / sfreq), event_map[d])
            for o, d in zip(ann.onset, ann.description) if d in event_map]
    decoder.reset()
    decisions, latencies = [], []
    for s in range(0, data.shape[1] - chunk + 1, chunk):
        t = (s + chunk) / sfreq
        decoder.push(Chunk(filt.process(data[:, s:s + chunk]), np.arange(s, s + chunk) / sfreq, {}))
        d = decoder.decide(t)
        if d is not None and d.probabilities:
            decisions.append((t, d))
            latencies.append(d.latency_s)
    times = np.array([t for t, _ in decisions])
    scored = []
    for due, label in cues:
        i = int(np.searchsorted(times, due - 1e-9))
        if i >= len(decisions):
            continue
        probs = decisions[i][1].probabilities
        scored.append((label, max(probs, key=probs.get), decisions[i][1].label))
    return {"scored": scored, "latencies": latencies, "n_decisions": len(decisions)}


def main(argv=None) -> int:
    from brave_sim.decode.evaluation.datasets import expand_paths, parse_event_map
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.eeg.recordings import load_recording

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", required=True)
    p.add_argument("--files", nargs="+", required=True, help="recordings, folders or globs")
    p.add_argument("--events", default="T1=left,T2=right")
    p.add_argument("--adaptation", default="none", choices=("none", "recentre"))
    p.add_argument("--engine", default="onnx", choices=("onnx", "python"))
    args = p.parse_args(argv)
    event_map = parse_event_map(args.events)
    decoder = OnlineDecoder.from_bundle(args.bundle, engine=args.engine,
                                        adaptation=None if args.adaptation == "none" else args.adaptation)
    filters = decoder.manifest["filters"]
    hits, hyst_hits, total, latencies, per_file = 0, 0, 0, [], {}
    for f in expand_paths(args.files):
        out = replay(decoder, load_recording(f), event_map, filters)
        latencies += out["latencies"]
        h = sum(t == a for t, a, _ in out["scored"])
        hits += h
        hyst_hits += sum(t == lab for t, _, lab in out["scored"])
        total += len(out["scored"])
        per_file[Path(f).name] = round(h / max(len(out["scored"]), 1), 3)
    ms = np.asarray(latencies) * 1e3
    print(json.dumps({"bundle": args.bundle, "window": decoder.window, "decision_rate_hz": 15.0,
                      "engine": args.engine, "adaptation": args.adaptation, "cues": total,
                      "trial_accuracy_argmax": round(hits / max(total, 1), 4),
                      "trial_agreement_after_hysteresis": round(hyst_hits / max(total, 1), 4),
                      "decisions": int(len(ms)), "latency_ms_p50": round(float(np.percentile(ms, 50)), 3),
                      "latency_ms_p99": round(float(np.percentile(ms, 99)), 3), "per_file": per_file}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
