"""Fit the temporal decoder model (brave_sim/sim/temporal_decoder.py) on replayed EEGMMIDB runs.

Per subject (S002-S006, the replay study's): the R04 bundle's decisions on R08 and R12 at 15 Hz
(research/study/stream_replay_decoders.py caches them), at the operating point the replay
study deploys (the lowest threshold with <= 5% false movements at rest, chosen on R08;
brave_sim.decode.operating_point), the cue as the intent. Fits the model pooled over the
subjects, then per subject (a hazard with too little data of its own borrows the pooled one).
Validates: each fit, driven by the same cue sequences (`--replicates` times), against the real
decoder's recall per intent, mean latency, share of cues followed and false movements per minute
of rest (the real figure must fall within the replicates' central 95%); and out of sample:
fitted on R08 alone, checked on R12. Writes
  brave_sim/sim/temporal_decoder_fit.json               (the fits the loop loads)
  docs/results/study/decoder_model_fit/fit.json          (fits, validation, accuracy knob check)
  docs/results/study/decoder_model_fit/labels.json       (the decoded labels: the test's data)

    python -m research.study.fit_decoder_model --streams runs/curve/streams
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

SUBJECTS = "S002,S003,S004,S005,S006"
STATS = ("recall_left", "recall_right", "recall_idle", "mean_latency_s", "followed_share",
         "false_movements_per_min")
CODE = {"left": "L", "right": "R", "idle": "."}


def decoded_runs(streams: Path, subject: str, budget: float) -> tuple[dict, dict]:
    """{run: (cue, decoded)} at the operating point chosen on R08, and that pick."""
    from brave_sim.decode.operating_point import Streamed, decide_all, pick_threshold, tradeoff

    runs = {}
    for run in ("R08", "R12"):
        d = np.load(streams / f"{subject}_{run}.npz")
        runs[run] = Streamed(d["probabilities"], [str(c) for c in d["classes"]],
                             d["cue"].astype(object), d["since_onset"], d["since_end"])
    pick = pick_threshold(tradeoff(runs["R08"]), budget)
    return {run: (s.cue, decide_all(s.probabilities, s.classes, pick["threshold"], pick["hysteresis"]))
            for run, s in runs.items()}, pick


def decoded_synthetic(streams: Path, k: int):
    """(cue, decoded) of calibrated synthetic subject k at its bundle's own operating point."""
    from brave_sim.decode.operating_point import decide_all

    d = np.load(streams / f"syn_s{k}.npz")
    return (d["cue"].astype(object), decide_all(d["probabilities"], [str(c) for c in d["classes"]],
                                                float(d["threshold"]), float(d["hysteresis"]))), \
        {"threshold": float(d["threshold"]), "hysteresis": float(d["hysteresis"])}


def check(fit: dict, sequences, replicates: int, seed: int) -> dict:
    """The real statistics against the model's on the same cue sequences: per statistic the
    real value, the replicates' mean and 95% interval, and whether the real one is inside."""
    from brave_sim.sim.temporal_decoder import TemporalParams, simulate, statistics

    rate = fit["decision_rate_hz"]
    cue = np.concatenate([np.asarray(i, dtype=object) for i, _ in sequences])
    real = statistics(np.concatenate([np.asarray(d, dtype=object) for _, d in sequences]), cue, rate)
    rng = np.random.default_rng(seed)
    params = TemporalParams(fit)
    sims = [statistics(np.concatenate([simulate(params, i, rng) for i, _ in sequences]), cue, rate)
            for _ in range(replicates)]
    out = {}
    for k in STATS:
        v = np.array([s[k] for s in sims], float)
        v = v[np.isfinite(v)]
        lo, hi = (np.percentile(v, [2.5, 97.5]) if v.size else (np.nan, np.nan))
        inside = bool(lo - 1e-9 <= real[k] <= hi + 1e-9) if np.isfinite(real[k]) else None
        out[k] = {"real": round(float(real[k]), 4), "model_mean": round(float(v.mean()), 4) if v.size else None,
                  "model_95": [round(float(lo), 4), round(float(hi), 4)], "inside": inside}
    return out


def main(argv=None) -> int:
    from brave_sim.sim.temporal_decoder import knob_curve, quality_for_accuracy, reference_accuracy
    from research.study.temporal_fit import fit

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--streams", type=Path, default=Path("runs/curve/streams"))
    p.add_argument("--subjects", default=SUBJECTS)
    p.add_argument("--rest-false", type=float, default=0.05, help="the operating point's budget")
    p.add_argument("--replicates", type=int, default=200)
    p.add_argument("--synthetic", default="0-4",
                   help="FIRST-LAST calibrated synthetic subjects streamed (stream_synthetic_decoders.py); '' for none")
    p.add_argument("--out", type=Path, default=Path("docs/results/study/decoder_model_fit"))
    p.add_argument("--model-file", type=Path, default=Path("brave_sim/sim/temporal_decoder_fit.json"))
    args = p.parse_args(argv)
    subjects = [s.strip() for s in args.subjects.split(",") if s.strip()]
    rate, window_s = 15.0, 1.2  # the loop's decision rate; 150 samples at 125 Hz
    data = {s: decoded_runs(args.streams, s, args.rest_false) for s in subjects}
    about = dict(source="EEGMMIDB replay: R04 bundle (research/study/stream_replay_decoders.py) "
                        "on R08 + R12, threshold at the 5% rest-false point chosen on R08")
    seqs = {s: list(runs.values()) for s, (runs, _) in data.items()}
    pooled = fit([q for s in subjects for q in seqs[s]], rate, window_s,
                 subjects=subjects, **about)
    fits = {"pooled": pooled}
    for s in subjects:
        fits[s] = fit(seqs[s], rate, window_s, prior=pooled, subjects=[s],
                      operating_point={k: data[s][1][k] for k in ("threshold", "hysteresis")}, **about)
    syn = {}
    if args.synthetic:
        lo, hi = (int(x) for x in args.synthetic.split("-"))
        syn = {f"syn_s{k}": decoded_synthetic(args.streams, k) for k in range(lo, hi + 1)}
        about_syn = dict(source="synthetic cohort 7: calibrated bundle (make_calibrated_bundles.py) on "
                                "its separate scoring session (seed 2000 + k), at its own operating point",
                         reference_protocol_from="pooled")
        fits["synthetic_pooled"] = fit([q for q, _ in syn.values()], rate, window_s,
                                       subjects=sorted(syn), **about_syn)
        for name, (q, op) in syn.items():
            fits[name] = fit([q], rate, window_s, prior=fits["synthetic_pooled"], subjects=[name],
                             operating_point=op, **about_syn)
        for name in ["synthetic_pooled"] + sorted(syn):  # one protocol: accuracies comparable
            fits[name]["reference_protocol"] = dict(pooled["reference_protocol"])
        for name, (q, _) in syn.items():
            seqs[name] = [q]
        seqs["synthetic_pooled"] = [q for q, _ in syn.values()]
    report = {"fits": fits, "validation_in_sample": {}, "validation_R08_to_R12": {},
              "replicates": args.replicates, "knob": {}}
    for k, (name, f) in enumerate(fits.items()):
        report["validation_in_sample"][name] = check(
            f, [q for s in (subjects if name == "pooled" else [name]) for q in seqs[s]], args.replicates, k)
    for name in fits:
        report["validation_R08_to_R12"].setdefault(name, {})
    pooled08 = fit([data[s][0]["R08"] for s in subjects], rate, window_s, subjects=subjects)
    report["validation_R08_to_R12"]["pooled"] = check(pooled08, [data[s][0]["R12"] for s in subjects],
                                                      args.replicates, 100)
    for k, s in enumerate(subjects):
        f = fit([data[s][0]["R08"]], rate, window_s, prior=pooled08, subjects=[s])
        report["validation_R08_to_R12"][s] = check(f, [data[s][0]["R12"]], args.replicates, 101 + k)
    for name, f in fits.items():  # the knob: accuracy by quality, on a 4-hour reference protocol
        f["knob_curve"] = knob_curve(f)
        report["knob"][name] = {"as_fitted": f["knob_curve"][0][1]}
    for target in (0.55, 0.65, 0.75, 0.85, 0.95):  # the knob, checked on a fresh protocol seed
        q = quality_for_accuracy(pooled, target)
        report["knob"].setdefault("pooled_targets", []).append(
            {"target": target, "quality": round(q, 4),
             "fresh_seed_accuracy": round(reference_accuracy(pooled, q, seed=777), 4),
             "fresh_seed_independent": round(reference_accuracy(pooled, q, seed=778, independent=True), 4)})
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fit.json").write_text(json.dumps(report, indent=1))
    labels = {s: {run: {"cue": "".join(CODE[c] for c in cue), "decoded": "".join(CODE[c] for c in dec)}
                  for run, (cue, dec) in runs.items()} for s, (runs, _) in data.items()}
    (args.out / "labels.json").write_text(json.dumps({"rate_hz": rate, "window_s": window_s,
                                                      "code": CODE, "subjects": labels}))
    args.model_file.write_text(json.dumps({"about": about["source"], "fits": fits}, indent=1))
    for name, v in report["validation_in_sample"].items():
        bad = [k for k, c in v.items() if c["inside"] is False]
        print(f"{name}: in-sample {'all inside' if not bad else 'outside: ' + ', '.join(bad)}; "
              f"R08->R12 outside: {[k for k, c in report['validation_R08_to_R12'][name].items() if c['inside'] is False]}; "
              f"as fitted acc {report['knob'][name]['as_fitted']}", flush=True)
    print("knob:", report["knob"]["pooled_targets"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
