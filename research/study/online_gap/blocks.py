"""The loop's EEG path (SyntheticEEG -> bundle filters -> OnlineDecoder) on imagery blocks of a
fixed length, without the arm or the user: recall of the imagined class by time since the block
began, argmax and Schmitt-trigger output. Shows how long imagery must last before the decoder
follows.

    nice -n 10 .venv/bin/python -m research.study.online_gap.blocks --subject 1 --block-s 4
"""
import argparse
import json

import numpy as np

from brave_sim.clock import SimClock
from brave_sim.decode.online import OnlineDecoder
from brave_sim.eeg.filters import StreamingFilter, filter_options
from brave_sim.eeg.synthetic import SyntheticEEG, make_cohort
from brave_sim.interfaces import Chunk


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bundle", default="models/default")
    ap.add_argument("--cohort-seed", type=int, default=7)
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--block-s", type=float, default=4.0)
    ap.add_argument("--rest-s", type=float, default=2.0)
    ap.add_argument("--blocks", type=int, default=24)
    ap.add_argument("--threshold", type=float, default=0.45)
    ap.add_argument("--hysteresis", type=float, default=0.05)
    args = ap.parse_args()
    dec = OnlineDecoder.from_bundle(args.bundle, threshold=args.threshold, hysteresis=args.hysteresis)
    f = dec.manifest["filters"]
    clock = SimClock()
    params = make_cohort(args.subject + 1, args.cohort_seed)[args.subject]
    src = SyntheticEEG(params, clock, seed=11, chunk=8)
    filt = StreamingFilter(125.0, 16, **filter_options(f))
    rng = np.random.default_rng(0)
    labels = rng.permutation(np.resize(["left", "right"], args.blocks))
    bins = {}
    dt = 1 / 15
    for label in labels:
        for phase, length in (("idle", args.rest_s), (str(label), args.block_s)):
            src.set_intent(phase)
            t0 = clock.now()
            while clock.now() < t0 + length - 1e-9:
                clock.advance(dt)
                ch = src.read()
                if ch.n_samples:
                    dec.push(Chunk(filt.process(ch.data), ch.timestamps, ch.faults))
                d = dec.decide(clock.now())
                if d is None or phase == "idle" or not d.probabilities:
                    continue
                b = round(np.floor((clock.now() - t0) / 0.5) * 0.5, 1)
                argmax = max(d.probabilities, key=d.probabilities.get)
                h = bins.setdefault(b, [0, 0, 0])
                h[0] += argmax == phase
                h[1] += d.label == phase
                h[2] += 1
    print(json.dumps({"subject": args.subject, "block_s": args.block_s,
                      "recall_by_time_since_onset_s": {str(k): {"argmax": round(a / n, 2), "output": round(o / n, 2)}
                                                      for k, (a, o, n) in sorted(bins.items())}}))


if __name__ == "__main__":
    main()
