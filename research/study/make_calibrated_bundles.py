"""Per-subject decoder bundles for the synthetic study (scenarios/sweep_synthetic_calibrated.toml).

For each subject of the study's synthetic cohort (seed 7, never seen by models/default): record a
cue-based calibration session of its own (`brave calibrate`'s recorder, `--trials` per class of
left / right / rest, 4 s cues and 2 s pauses: 20 per class is 6 minutes), train the BRAVE decoder
on it (the same causal filters + ICA + ensemble as online) and score it on a second, separate
session of 10 cues per class. A third session of 10 cues per class (part of the calibration,
3 minutes) sets the operating point (brave_sim.decode.operating_point): streamed at 15 Hz as in
the loop, the lowest threshold whose false movements at rest stay within `--rest-false` is
written into the bundle's manifest ("online"), so the loop uses it when the scenario leaves
decoder.threshold at 0. The sessions' noise seeds (1000 / 2000 / 3000 + subject) are apart from
the sweep's episode seeds (0-999), so no episode replays its calibration.

    python -m research.study.make_calibrated_bundles --subjects 0-9 --out runs/calibrated_bundles
    (--only-threshold: keep the trained bundles, set the operating point again)
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

COHORT_SEED = 7
CLASSES = {"left": "left", "right": "right", "idle": "idle"}


def main(argv=None) -> int:
    import torch

    from brave_sim.session.calibration import record_calibration
    from brave_sim.decode.train import TrainSettings, train_bundle

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="0-9", help="FIRST-LAST of cohort 7")
    p.add_argument("--out", type=Path, default=Path("runs/calibrated_bundles"))
    p.add_argument("--trials", type=int, default=20, help="calibration cues per class")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--rest-false", type=float, default=0.05,
                   help="budget of decisions at rest that move the arm, for the operating point")
    p.add_argument("--only-threshold", action="store_true")
    args = p.parse_args(argv)
    lo, hi = (int(x) for x in args.subjects.split("-"))
    args.out.mkdir(parents=True, exist_ok=True)
    scores_file = args.out / "offline_scores.json"
    report = json.loads(scores_file.read_text()) if scores_file.exists() else {}
    quiet = lambda *a: None  # noqa: E731
    for subject in range(lo, hi + 1):
        t0 = time.perf_counter()
        name = f"s{subject}"
        if args.only_threshold:
            report[name]["operating_point"] = set_operating_point(args.out / name, subject,
                                                                  args.rest_false)
            report[name]["gate"] = set_gate_margin(args.out / name, subject)
            scores_file.write_text(json.dumps(report, indent=2, sort_keys=True))
            continue
        train = record_calibration("synthetic", args.trials, seed=1000 + subject, subject=subject,
                                   cohort_seed=COHORT_SEED, log=quiet)
        test = record_calibration("synthetic", 10, seed=2000 + subject, subject=subject,
                                  cohort_seed=COHORT_SEED, log=quiet)
        settings = TrainSettings(ensemble={"epochs": args.epochs})
        _, path = train_bundle([train], CLASSES, args.out / name, settings, test_raws=[test],
                               metadata={"data": {"kind": "calibration session (synthetic)",
                                                  "cohort_seed": COHORT_SEED, "subject": subject,
                                                  "trials_per_class": args.trials,
                                                  "session_seed": 1000 + subject,
                                                  "test_session_seed": 2000 + subject}},
                               log=quiet)
        metrics = json.loads((Path(path) / "manifest.json").read_text())["metrics"]
        report[name] = {"test_accuracy": round(metrics["test"]["accuracy"], 4),
                        "test_members": {k: round(v, 4) for k, v in metrics["test_members"].items()},
                        "trials_per_class": args.trials,
                        "seconds": round(time.perf_counter() - t0, 1)}
        report[name]["operating_point"] = set_operating_point(args.out / name, subject,
                                                              args.rest_false)
        report[name]["gate"] = set_gate_margin(args.out / name, subject)
        print(f"subject {subject}: accuracy on a separate session {report[name]['test_accuracy']:.3f} "
              f"({report[name]['seconds']} s)", flush=True)
        scores_file.write_text(json.dumps(report, indent=2, sort_keys=True))
    return 0


def set_operating_point(bundle: Path, subject: int, rest_false: float) -> dict:
    """Stream the validation session through the bundle, write the picked threshold into its
    manifest, and return the trade-off (models/default's on the same session beside it)."""
    from brave_sim.session.calibration import record_calibration
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session, tradeoff, write_operating_point

    session = record_calibration("synthetic", 10, seed=3000 + subject, subject=subject,
                                 cohort_seed=COHORT_SEED, log=lambda *a: None)
    rows = tradeoff(stream_session(OnlineDecoder.from_bundle(bundle), session))
    pick = write_operating_point(bundle, rows, rest_false, session_seed=3000 + subject)
    default_rows = tradeoff(stream_session(OnlineDecoder.from_bundle(Path("models/default")), session))
    print(f"subject {subject}: threshold {pick['threshold']} (rest moves "
          f"{pick['rest_false_movement']:.3f}, imagery followed {pick['imagery_recall']:.3f}; "
          f"within budget: {pick['within_budget']})", flush=True)
    return {"picked": pick, "tradeoff": rows, "models_default_tradeoff": default_rows}


def set_gate_margin(bundle: Path, subject: int) -> dict:
    """The voice-gated design's margin from the same third session (research/study/round6)."""
    from research.study.round6.gate_margins import synthetic_gate

    return synthetic_gate(bundle, subject)


if __name__ == "__main__":
    raise SystemExit(main())
