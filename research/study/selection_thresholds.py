"""Each wearer's goal-selection trade-off (control.design = "goal_select"), from calibration.

Streams the session each bundle's operating point was chosen on (never an episode, never the
training session) through brave_sim.decode.selection and writes `selection` into the bundle's
manifest: per threshold the decided share, accuracy, bits/min and false selections per minute
of rest, plus the offline per-window and per-cue bit rates of the same stream (the bit budget's
first rows). `brave calibrate` writes the same block for a wearer's own bundle.

    synthetic (cohort 7; the operating-point session, seed 3000 + k):
    python -m research.study.selection_thresholds --bundles runs/calibrated_bundles --subjects 0-9
    replay (EEGMMIDB; R08, on which the R04 bundle's threshold was chosen; R12 is replayed):
    python -m research.study.selection_thresholds --bundles runs/study_bundles_op --subjects S002,S003
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main(argv=None) -> int:
    import torch

    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session
    from brave_sim.decode.selection import pick_rule, write_selection

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundles", type=Path, required=True)
    p.add_argument("--subjects", default="0-9", help="FIRST-LAST (synthetic) or S002,S003,... (replay)")
    p.add_argument("--dead-s", type=float, default=0.5,
                   help="evidence from this long after each cue's onset (default 0.5 s)")
    args = p.parse_args(argv)
    report = {}
    if args.subjects[:1].upper() == "S":
        from brave_sim.decode.evaluation.datasets import read_recording
        from brave_sim.paths import shared_data_dir
        from research.study.make_replay_operating_points import EVENTS

        root = shared_data_dir() / "eeg" / "eegmmidb16"
        jobs = [(s.strip(), args.bundles / s.strip(), read_recording(root / s.strip() / f"{s.strip()}R08.edf"),
                 EVENTS, {"chosen_on": "R08", "dead_s": args.dead_s, "imagery_from_s": args.dead_s})
                for s in args.subjects.split(",") if s.strip()]
    else:
        from brave_sim.session.calibration import record_calibration
        from research.study.make_calibrated_bundles import COHORT_SEED

        lo, hi = (int(x) for x in args.subjects.split("-"))
        jobs = [(f"s{k}", args.bundles / f"s{k}",
                 record_calibration("synthetic", 10, seed=3000 + k, subject=k, cohort_seed=COHORT_SEED,
                                    log=lambda *a: None), None,
                 {"session_seed": 3000 + k, "dead_s": args.dead_s, "imagery_from_s": args.dead_s})
                for k in range(lo, hi + 1)]
    for name, bundle, session, events, about in jobs:
        decoder = OnlineDecoder.from_bundle(bundle)
        streamed = stream_session(decoder, session, event_map=events)
        block = write_selection(bundle, streamed, decoder.window / float(session.info["sfreq"]), **about)
        report[name] = {"offline": block["offline"], "at_budget_1_per_min": pick_rule(block["tradeoff"], 1.0)}
        print(name, json.dumps(report[name]), flush=True)
    (args.bundles / "selection_thresholds.json").write_text(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
