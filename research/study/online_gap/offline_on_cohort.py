"""Offline window accuracy of a bundle on calibration sessions of synthetic subjects it never saw,
through the exact training signal path (StreamingFilter -> ICA -> windows from 0.5 s after the cue)
and the loop's engine (OnlineDecoder's ONNX probabilities, argmax), per subject.

    nice -n 10 .venv/bin/python -m research.study.online_gap.offline_on_cohort --cohort-seed 7 --subjects 0-3
"""
import argparse
import json

import numpy as np

from brave_sim.decode.online import OnlineDecoder
from brave_sim.decode.train import TrainSettings, windows_of
from brave_sim.eeg.synthetic import make_cohort, synthesize_session


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bundle", default="models/default")
    ap.add_argument("--cohort-seed", type=int, default=7)
    ap.add_argument("--subjects", default="0-3")
    ap.add_argument("--trials", type=int, default=10)
    args = ap.parse_args()
    dec = OnlineDecoder.from_bundle(args.bundle)
    tr = dec.manifest["training"]
    settings = TrainSettings(band=tuple(tr["band"]), notch=tr["notch"], filter_order=tr["filter_order"],
                             window=tr["window"], step=tr["step"], tmin=dec.manifest["tmin"])
    lo, hi = (int(x) for x in args.subjects.split("-"))
    cohort = make_cohort(hi + 1, args.cohort_seed)
    out = {}
    for s in range(lo, hi + 1):
        raw = synthesize_session(cohort[s], args.trials, seed=args.cohort_seed * 1000 + s + 500)
        X, y, _, _ = windows_of([raw], {"left": "left", "right": "right", "idle": "idle"}, settings,
                                np.asarray(dec.ica_matrix))
        pred = [dec.classes[int(np.argmax(dec._probabilities(x[None])[0]))] for x in X]
        acc = float(np.mean(np.asarray(pred) == y))
        pred = np.asarray(pred)
        recall = {c: round(float(np.mean(pred[y == c] == c)), 3) for c in ("idle", "left", "right")}
        out[s] = dict(accuracy=round(acc, 3), recall=recall, imagery_quality=round(cohort[s].imagery_quality, 2),
                      erd_depth=round(cohort[s].erd_depth, 2))
        print(s, json.dumps(out[s]), flush=True)
    print("mean", round(float(np.mean([v["accuracy"] for v in out.values()])), 3))


if __name__ == "__main__":
    main()
