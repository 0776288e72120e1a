"""A bundle in the real online path on the synthetic source: how often the decision matches the
simulated user's intent, and how often the output changes.

SyntheticEEG (intent-driven, simulated clock) -> StreamingFilter (the bundle's filters) ->
OnlineDecoder (ICA matrix, ring buffer, ensemble, hysteresis) -> Decision at 15 Hz.

    python -m research.decoder.online_check --bundle models/default --subject 8 --seconds 120
"""
from __future__ import annotations

import argparse
import json

import numpy as np


def online_agreement(bundle, subject: int = 0, seconds: float = 120.0, seed: int = 0,
                     block_s: float = 4.0, settle_s: float = 1.0, engine: str = "onnx",
                     **decoder_kw) -> dict:
    """Run `seconds` of intents (left/right/idle in shuffled 4 s blocks) through the loop's path.

    Agreement counts decisions at least `settle_s` after a block starts (the ERD needs time to
    develop and the window to fill); "argmax_agreement" is the same for the most probable class
    without threshold and hysteresis; "changes per minute" counts every change of output label.
    """
    from brave_sim.clock import SimClock
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.eeg.filters import StreamingFilter, filter_options
    from brave_sim.eeg.synthetic import SyntheticEEG, make_cohort
    from brave_sim.interfaces import Chunk

    decoder = OnlineDecoder.from_bundle(bundle, engine=engine, **decoder_kw)
    f = decoder.manifest["filters"]
    clock = SimClock()
    params = make_cohort(subject + 1, decoder.manifest.get("data", {}).get("seed", 0))[subject]
    source = SyntheticEEG(params, clock, seed=seed + 17, chunk=5)
    filt = StreamingFilter(source.info.sfreq, len(source.info.ch_names), **filter_options(f))
    rng = np.random.default_rng(seed)
    n_blocks = int(seconds // block_s)
    intents = rng.permutation(np.resize(["left", "right", "idle"], n_blocks))
    hits = argmax_hits = total = changes = 0
    last = None
    latencies = []
    for b, intent in enumerate(intents):
        source.set_intent(str(intent))
        block_start = b * block_s
        while clock.now() < block_start + block_s - 1e-9:
            clock.advance(1 / 125)
            chunk = source.read()
            if not chunk.n_samples:
                continue
            decoder.push(Chunk(filt.process(chunk.data), chunk.timestamps, chunk.faults))
            d = decoder.decide(clock.now())
            if d is None:
                continue
            latencies.append(d.latency_s)
            if last is not None and d.label != last:
                changes += 1
            last = d.label
            if clock.now() - block_start >= settle_s:
                total += 1
                hits += d.label == intent
                best = max(d.probabilities, key=d.probabilities.get) if d.probabilities else "idle"
                argmax_hits += ("idle" if best == "rest" else best) == intent
    return {"subject": subject, "seconds": n_blocks * block_s, "decisions": len(latencies),
            "agreement": hits / max(total, 1), "argmax_agreement": argmax_hits / max(total, 1),
            "chance": 1 / 3,
            "changes_per_minute": changes / (n_blocks * block_s / 60),
            "latency_ms_p50": float(np.percentile(latencies, 50) * 1e3),
            "latency_ms_p99": float(np.percentile(latencies, 99) * 1e3),
            "threshold": decoder.threshold, "hysteresis": decoder.hysteresis}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", default="models/default")
    p.add_argument("--subject", type=int, nargs="+", default=[8])
    p.add_argument("--seconds", type=float, default=120.0)
    p.add_argument("--threshold", type=float)
    p.add_argument("--hysteresis", type=float)
    args = p.parse_args(argv)
    kw = {k: v for k, v in (("threshold", args.threshold), ("hysteresis", args.hysteresis)) if v is not None}
    for s in args.subject:
        print(json.dumps(online_agreement(args.bundle, s, args.seconds, **kw)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
