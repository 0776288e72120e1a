"""Brain-only decoder bundles for goal selection on replayed real EEG (scenarios/brain_choice_replay.toml).

Each EEGMMIDB subject is calibrated on one imagery run, as a wearer would be: the best brain-only
model of the decoding issue's look (CSP + LDA, causal filters, ICA; `--members` takes others, e.g.
lstm,cnn,rf for the BRAVE ensemble) is trained on R04 alone, with the brain-only input its rule
chose (8-30 Hz, windows from 1.5 s after the cue: the first seconds hold the eyes following the
target; docs/evaluation.md, round 2). R08 (never trained on) sets its operating point
(brave_sim.decode.operating_point) and its goal-selection trade-off (brave_sim.decode.selection,
evidence from 2.7 s after each cue: the first window wholly past 1.5 s). R12 is what the loop
replays (from 1.5 s after each cue, eeg.replay_movement_from_s). No episode is looked at before
the bundle and its rule are fixed.

    python -m research.study.make_choice_replay_bundles --subjects S002-S011 --out runs/choice_replay_bundles_F

The first look's bundles (the ensemble, from 1.0 s; docs/study.md round 8) came from
`--members lstm,cnn,rf --tmin 1.0 --out runs/choice_replay_bundles`.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

EVENTS = {"T1": "left", "T2": "right", "T0": "idle"}
BAND = (8.0, 30.0)
TMIN_S = 1.5


def subject_list(text: str) -> list[str]:
    """"S002-S011" or "S002,S005" -> subject names."""
    if "-" in text:
        lo, hi = (int(x.strip().lstrip("Ss")) for x in text.split("-"))
        return [f"S{k:03d}" for k in range(lo, hi + 1)]
    return [s.strip() for s in text.split(",") if s.strip()]


def main(argv=None) -> int:
    import torch

    from brave_sim.decode.evaluation.datasets import read_recording
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session, tradeoff, write_operating_point
    from brave_sim.decode.selection import write_selection
    from brave_sim.decode.train import TrainSettings, train_bundle
    from brave_sim.paths import shared_data_dir

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="S002-S011")
    p.add_argument("--out", type=Path, default=Path("runs/choice_replay_bundles_F"))
    p.add_argument("--epochs", type=int, default=15)
    p.add_argument("--rest-false", type=float, default=0.05)
    p.add_argument("--members", default="csp", help="the bundle's members (default csp: CSP + LDA)")
    p.add_argument("--tmin", type=float, default=TMIN_S, help="trial start after the cue (s)")
    args = p.parse_args(argv)
    root = shared_data_dir() / "eeg" / "eegmmidb16"
    args.out.mkdir(parents=True, exist_ok=True)
    report_file = args.out / "bundles.json"
    report = json.loads(report_file.read_text()) if report_file.exists() else {}
    for subject in subject_list(args.subjects):
        t0 = time.perf_counter()
        path = args.out / subject
        if not (path / "manifest.json").exists():
            train = read_recording(root / subject / f"{subject}R04.edf")
            members = tuple(m.strip() for m in args.members.split(",") if m.strip())
            settings = TrainSettings(band=BAND, tmin=args.tmin,
                                     ensemble={"members": members, "epochs": args.epochs})
            train_bundle([train], EVENTS, path, settings, subjects=[subject],
                         metadata={"data": {"kind": "EEGMMIDB imagery (real EEG), brain-only input",
                                            "subject": subject, "train_runs": ["R04"],
                                            "calibration_runs": ["R08"], "replayed_runs": ["R12"]}},
                         log=lambda *a: None)
        calibration = read_recording(root / subject / f"{subject}R08.edf")
        decoder = OnlineDecoder.from_bundle(path)
        streamed = stream_session(decoder, calibration, event_map=EVENTS)
        pick = write_operating_point(path, tradeoff(streamed), args.rest_false, chosen_on="R08")
        window_s = decoder.window / float(calibration.info["sfreq"])
        dead_s = round(args.tmin + window_s, 6)  # evidence from the first window holding nothing before tmin
        block = write_selection(path, streamed, window_s, dead_s=dead_s, imagery_from_s=dead_s,
                                chosen_on="R08")
        report[subject] = {"threshold": pick["threshold"], "offline": block["offline"],
                           "seconds": round(time.perf_counter() - t0, 1)}
        print(subject, json.dumps(report[subject]), flush=True)
        report_file.write_text(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
