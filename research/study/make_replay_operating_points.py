"""An operating point for each replay bundle, chosen without the replayed run.

The replay study's bundles (make_replay_bundles.py: trained on EEGMMIDB imagery runs R04 + R08,
R12 replayed in the loop) run at the bundle's default threshold. Here each subject gets a
decoder whose threshold was chosen on a run it was not trained on (R12 is never looked at):

- `--deploy fold` (default): a bundle trained on R04 alone, streamed over R08 (15 Hz, as in the
  loop; brave_sim.decode.operating_point); the lowest threshold whose false movements at rest
  stay within `--rest-false` goes into its manifest ("online"), and that bundle is deployed.
- `--deploy both`: the trade-offs of R04 -> R08 and R08 -> R04 pooled, the threshold written into
  a copy of the R04 + R08 bundle. Measured in round 5 and not used: single-run models are less
  confident than the two-run one, so the threshold came out too low for it (4-5 "no"s per
  episode in the loop, as without an operating point).

    python -m research.study.make_replay_operating_points --bundles runs/study_bundles \
        --out runs/study_bundles_op --rest-false 0.05
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
EVENTS = {"T1": "left", "T2": "right", "T0": "idle"}


def main(argv=None) -> int:
    import torch

    from brave_sim.decode.evaluation.datasets import read_recording
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import (pooled, stream_session, tradeoff,
                                                  write_operating_point)
    from brave_sim.decode.train import TrainSettings, train_bundle
    from brave_sim.paths import shared_data_dir

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="S002,S003,S004,S005,S006")
    p.add_argument("--bundles", type=Path, default=Path("runs/study_bundles"))
    p.add_argument("--out", type=Path, default=Path("runs/study_bundles_op"))
    p.add_argument("--rest-false", type=float, default=0.05)
    p.add_argument("--epochs", type=int, default=15, help="as make_replay_bundles.py")
    p.add_argument("--deploy", choices=("fold", "both"), default="fold")
    args = p.parse_args(argv)
    root = shared_data_dir() / "eeg" / "eegmmidb16"
    args.out.mkdir(parents=True, exist_ok=True)
    report_file = args.out / "operating_points.json"
    report = json.loads(report_file.read_text()) if report_file.exists() else {}
    for subject in [s.strip() for s in args.subjects.split(",") if s.strip()]:
        if not (args.bundles / subject / "manifest.json").is_file():
            raise SystemExit(f"no bundle {args.bundles / subject}: run make_replay_bundles.py first.")
        runs = {r: read_recording(root / subject / f"{subject}R{r}.edf") for r in ("04", "08")}
        folds_dir = args.out / "folds"
        folds = {}
        for train_run, other in (("04", "08"), ("08", "04")) if args.deploy == "both" else (("04", "08"),):
            path = folds_dir / f"{subject}_R{train_run}"
            if not (path / "manifest.json").is_file():
                train_bundle([runs[train_run]], EVENTS, path,
                             TrainSettings(ensemble={"epochs": args.epochs}), subjects=[subject],
                             metadata={"data": {"kind": "EEGMMIDB imagery (real EEG)",
                                                "subject": subject,
                                                "train_runs": [f"R{train_run}"]}},
                             log=lambda *a: None)
            folds[f"R{train_run}->R{other}"] = tradeoff(stream_session(
                OnlineDecoder.from_bundle(path), runs[other], event_map=EVENTS))
        rows = pooled(list(folds.values()))
        target = args.out / subject
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(args.bundles / subject if args.deploy == "both" else folds_dir / f"{subject}_R04",
                        target)
        pick = write_operating_point(target, rows, args.rest_false,
                                     chosen_on=("leave-one-run-out over R04 / R08"
                                                if args.deploy == "both" else
                                                "R08 (the bundle is trained on R04 only)"))
        report[subject] = {"folds": folds, "pooled": rows, "picked": pick, "deploy": args.deploy,
                           "rest_false_budget": args.rest_false}
        report_file.write_text(json.dumps(report, indent=2, sort_keys=True))
        print(f"{subject}: threshold {pick['threshold']} (pooled rest moves "
              f"{pick['rest_false_movement']}, imagery followed {pick['imagery_recall']}; "
              f"within budget: {pick['within_budget']})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
