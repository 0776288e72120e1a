"""Per-wearer margin of the voice-gated design (control.design = "voice_gated"), from calibration.

While the gate is open the decoder only says left or right: m = (p_r - p_l) / (p_r + p_l), a
step when |m| >= margin. Each margin trades how often imagery moves the joint against how often
it moves it the wrong way. Over the imagery decisions of a calibration session the bundle was
not trained on (from 1.5 s into each cue, as the operating point counts them), a step toward the
cue is +1 and one away -1: the joint drifts by (c - w) per decision and spreads by about
sqrt(c + w), so the margin kept is the one with the largest drift-to-spread ratio
(c - w) / sqrt(c + w) (ties: the larger margin). No episode is looked at. Written into the
bundle's manifest as `gate` (the loop reads it when control.gate_margin is unset).

    synthetic (cohort 7; the operating-point session, seed 3000 + k, part of the calibration):
    python -m research.study.round6.gate_margins --bundles runs/calibrated_bundles --subjects 0-9
    replay (EEGMMIDB; R08, on which the R04 bundle's threshold was chosen; R12 is replayed):
    python -m research.study.round6.gate_margins --bundles runs/study_bundles_op --subjects S002,S003,S004,S005,S006
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

MARGINS = tuple(round(x, 2) for x in np.arange(0.0, 0.91, 0.05))
IMAGERY_FROM_S = 1.5
REST_AFTER_CUE_S = 1.0


def margin_tradeoff(streamed, margins=MARGINS) -> list[dict]:
    """Per margin: imagery decisions stepping toward / away from the cue, rest decisions moving."""
    classes = list(streamed.classes)
    p = streamed.probabilities
    left, right = p[:, classes.index("left")], p[:, classes.index("right")]
    total = left + right
    m = np.divide(right - left, total, out=np.zeros_like(total), where=total > 1e-12)
    want = np.where(streamed.cue == "right", 1, np.where(streamed.cue == "left", -1, 0))
    imagery = (want != 0) & (streamed.since_onset >= IMAGERY_FROM_S)
    rest = (want == 0) & (streamed.since_end > REST_AFTER_CUE_S)
    rows = []
    for th in margins:
        step = np.where(np.abs(m) >= th, np.sign(m), 0)
        c = float(np.mean(step[imagery] == want[imagery]))
        w = float(np.mean(step[imagery] == -want[imagery]))
        rows.append({"margin": th, "toward": round(c, 4), "away": round(w, 4),
                     "snr": round((c - w) / math.sqrt(c + w), 4) if c + w > 0 else 0.0,
                     "rest_moves": round(float(np.mean(step[rest] != 0)), 4) if rest.any() else None,
                     "n_imagery": int(imagery.sum()), "n_rest": int(rest.sum())})
    return rows


def pick_margin(rows: list[dict]) -> dict:
    best = max(r["snr"] for r in rows)
    return max((r for r in rows if r["snr"] >= best - 1e-12), key=lambda r: r["margin"])


def write_gate(bundle: Path, rows: list[dict], **about) -> dict:
    pick = pick_margin(rows)
    path = bundle / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["gate"] = dict(about, margin=pick["margin"], picked=pick, tradeoff=rows,
                            rule="max (toward - away) / sqrt(toward + away) over imagery decisions")
    path.write_text(json.dumps(manifest, indent=2))
    return pick


def synthetic_gate(bundle: Path, k: int) -> dict:
    """Subject k of cohort 7: the margin from its operating-point session (seed 3000 + k)."""
    from brave_sim.decode.cli import record_calibration
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session
    from research.study.make_calibrated_bundles import COHORT_SEED

    session = record_calibration("synthetic", 10, seed=3000 + k, subject=k, cohort_seed=COHORT_SEED,
                                 log=lambda *a: None)
    rows = margin_tradeoff(stream_session(OnlineDecoder.from_bundle(bundle), session))
    return write_gate(Path(bundle), rows, session_seed=3000 + k)


def main(argv=None) -> int:
    import torch

    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundles", type=Path, required=True)
    p.add_argument("--subjects", default="0-9", help="FIRST-LAST (synthetic) or S002,S003,... (replay)")
    args = p.parse_args(argv)
    report = {}
    if args.subjects[:1].upper() == "S":
        from brave_sim.decode.datasets import read_recording
        from brave_sim.paths import shared_data_dir
        from research.study.make_replay_operating_points import EVENTS

        root = shared_data_dir() / "eeg" / "eegmmidb16"
        for subject in [s.strip() for s in args.subjects.split(",") if s.strip()]:
            session = read_recording(root / subject / f"{subject}R08.edf")
            rows = margin_tradeoff(stream_session(OnlineDecoder.from_bundle(args.bundles / subject),
                                                  session, event_map=EVENTS))
            report[subject] = write_gate(args.bundles / subject, rows, chosen_on="R08")
            print(subject, report[subject], flush=True)
    else:
        lo, hi = (int(x) for x in args.subjects.split("-"))
        for k in range(lo, hi + 1):
            report[f"s{k}"] = synthetic_gate(args.bundles / f"s{k}", k)
            print(f"s{k}", report[f"s{k}"], flush=True)
    (args.bundles / "gate_margins.json").write_text(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
