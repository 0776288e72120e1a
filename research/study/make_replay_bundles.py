"""Per-subject decoder bundles for the replay study (scenarios/sweep_replay.toml).

For each EEGMMIDB subject: train the BRAVE decoder (brave_sim.decode.train.train_bundle, the
same causal filters + ICA + ensemble as online) on imagery runs R04 and R08, score it on R12,
and write the bundle to OUT/<subject>. The sweep then replays R12 (held out from training),
driven by the simulated user's intent, with that subject's bundle in the loop: a calibration
session followed by use, as a person would do it.

    python -m research.study.make_replay_bundles --subjects S002,S003,S004,S005,S006 \
        --out runs/study_bundles [--epochs 15]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main(argv=None) -> int:
    import torch

    from brave_sim.decode.evaluation.datasets import read_recording
    from brave_sim.decode.train import TrainSettings, train_bundle
    from brave_sim.paths import shared_data_dir

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="S002,S003,S004,S005,S006")
    p.add_argument("--out", type=Path, default=Path("runs/study_bundles"))
    p.add_argument("--epochs", type=int, default=15)
    args = p.parse_args(argv)
    root = shared_data_dir() / "eeg" / "eegmmidb16"
    event_map = {"T1": "left", "T2": "right", "T0": "idle"}
    scores_file = args.out / "offline_scores.json"
    report = json.loads(scores_file.read_text()) if scores_file.exists() else {}
    for subject in [s.strip() for s in args.subjects.split(",") if s.strip()]:
        t0 = time.perf_counter()
        train = [read_recording(root / subject / f"{subject}R{r}.edf") for r in ("04", "08")]
        test = [read_recording(root / subject / f"{subject}R12.edf")]
        settings = TrainSettings(ensemble={"epochs": args.epochs})
        _, path = train_bundle(train, event_map, args.out / subject, settings, test_raws=test,
                               subjects=[subject, subject], test_subjects=[subject],
                               metadata={"data": {"kind": "EEGMMIDB imagery (real EEG)",
                                                  "subject": subject, "train_runs": ["R04", "R08"],
                                                  "test_runs": ["R12"]}},
                               log=lambda *a: None)
        manifest = json.loads((Path(path) / "manifest.json").read_text())
        acc = manifest["metrics"]["test"]["accuracy"]
        report[subject] = {"test_accuracy_R12": acc, "seconds": round(time.perf_counter() - t0, 1)}
        print(f"{subject}: accuracy on held-out R12 windows {acc:.3f} "
              f"({report[subject]['seconds']} s)", flush=True)
    scores_file.write_text(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
