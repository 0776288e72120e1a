"""The real decoder's decisions on replayed EEGMMIDB runs, cached for fitting its model.

For each subject: a bundle trained on imagery run R04 alone (the replay study's fold bundle,
research/study/make_replay_operating_points.py: same settings, same path, reused when there),
R08 and R12 streamed through it at 15 Hz exactly as the loop does
(brave_sim.decode.operating_point.stream_session), the cue as the intent. Writes
OUT/<subject>_R08.npz / _R12.npz (probabilities, classes, cue, seconds into each cue) so the
fit (research/study/fit_decoder_model.py) never re-runs the networks.

    python -m research.study.stream_replay_decoders --subjects S002,S003,S004,S005,S006 \
        --bundles runs/study_bundles_op/folds --out runs/curve/streams
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
EVENTS = {"T1": "left", "T2": "right", "T0": "idle"}


def main(argv=None) -> int:
    import torch

    from brave_sim.decode.evaluation.datasets import read_recording
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session
    from brave_sim.decode.train import TrainSettings, train_bundle
    from brave_sim.paths import shared_data_dir

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="S002,S003,S004,S005,S006")
    p.add_argument("--bundles", type=Path, default=Path("runs/study_bundles_op/folds"))
    p.add_argument("--out", type=Path, default=Path("runs/curve/streams"))
    p.add_argument("--epochs", type=int, default=15, help="as make_replay_bundles.py")
    args = p.parse_args(argv)
    root = shared_data_dir() / "eeg" / "eegmmidb16"
    args.out.mkdir(parents=True, exist_ok=True)
    for subject in [s.strip() for s in args.subjects.split(",") if s.strip()]:
        t0 = time.perf_counter()
        path = args.bundles / f"{subject}_R04"
        if not (path / "manifest.json").is_file():
            train_bundle([read_recording(root / subject / f"{subject}R04.edf")], EVENTS, path,
                         TrainSettings(ensemble={"epochs": args.epochs}), subjects=[subject],
                         metadata={"data": {"kind": "EEGMMIDB imagery (real EEG)",
                                            "subject": subject, "train_runs": ["R04"]}},
                         log=lambda *a: None)
        decoder = OnlineDecoder.from_bundle(path)
        for run in ("08", "12"):
            s = stream_session(decoder, read_recording(root / subject / f"{subject}R{run}.edf"),
                               event_map=EVENTS)
            np.savez(args.out / f"{subject}_R{run}.npz", probabilities=s.probabilities,
                     classes=np.array(s.classes), cue=s.cue.astype(str),
                     since_onset=s.since_onset, since_end=s.since_end,
                     window=decoder.window, sfreq=float(decoder.manifest.get("sfreq", 160.0))
                     if isinstance(getattr(decoder, "manifest", None), dict) else 160.0)
        print(f"{subject}: streamed R08, R12 through {path} ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
