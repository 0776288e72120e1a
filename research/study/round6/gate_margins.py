"""Per-wearer margin of the voice-gated design (control.design = "voice_gated"), from calibration.

While the gate is open the decoder only says left or right: m = (p_r - p_l) / (p_r + p_l),
accumulated with a leak (control.evidence_leak), a step when |e| >= margin. Each margin trades
how often imagery moves the joint toward the cue (and away) against how often it steps while the
wearer rests. This streams a calibration session the bundle was not trained on through it as the
loop does (15 Hz; brave_sim.decode.operating_point.stream_session) and writes the whole trade-off
(per leak and margin: imagery decisions from 1.5 s into each cue stepping toward / away, rest
decisions from 1 s after a cue stepping) into the bundle's manifest as `gate.tradeoff`. The loop
takes, unless the scenario sets control.gate_margin, the lowest margin whose steps at rest stayed
within control.gate_rest_budget at the scenario's leak. No episode is looked at.

    synthetic (cohort 7; the operating-point session, seed 3000 + k, part of the calibration):
    python -m research.study.round6.gate_margins --bundles runs/calibrated_bundles --subjects 0-9
    replay (EEGMMIDB; R08, on which the R04 bundle's threshold was chosen; R12 is replayed):
    python -m research.study.round6.gate_margins --bundles runs/study_bundles_op --subjects S002,S003,S004,S005,S006
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

MARGINS = tuple(round(float(x), 2) for x in np.arange(0.0, 0.91, 0.05))
#: evidence_leak values the trade-off is written for (the loop accepts only these)
LEAKS = (0.0, 0.7, 0.85, 0.93)
IMAGERY_FROM_S = 1.5
REST_AFTER_CUE_S = 1.0


def accumulate(x: np.ndarray, leak: float) -> np.ndarray:
    """e_i = leak e_(i-1) + (1 - leak) x_i over a session's decisions in order."""
    out, e = np.empty_like(x), 0.0
    for i, v in enumerate(x):
        e = leak * e + (1.0 - leak) * v
        out[i] = e
    return out


def margin_tradeoff(streamed, margins=MARGINS, leaks=LEAKS) -> list[dict]:
    """Per leak and margin: imagery decisions stepping toward / away from the cue, rest
    decisions stepping at all."""
    classes = list(streamed.classes)
    p = streamed.probabilities
    left, right = p[:, classes.index("left")], p[:, classes.index("right")]
    total = left + right
    m = np.divide(right - left, total, out=np.zeros_like(total), where=total > 1e-12)
    want = np.where(streamed.cue == "right", 1, np.where(streamed.cue == "left", -1, 0))
    imagery = (want != 0) & (streamed.since_onset >= IMAGERY_FROM_S)
    rest = (want == 0) & (streamed.since_end > REST_AFTER_CUE_S)
    rows = []
    for leak in leaks:
        e = accumulate(m, leak)
        for th in margins:
            step = np.where(np.abs(e) >= th, np.sign(e), 0)
            c = float(np.mean(step[imagery] == want[imagery]))
            w = float(np.mean(step[imagery] == -want[imagery]))
            rows.append({"leak": leak, "margin": th, "toward": round(c, 4), "away": round(w, 4),
                         "rest_moves": round(float(np.mean(step[rest] != 0)), 4) if rest.any() else None,
                         "n_imagery": int(imagery.sum()), "n_rest": int(rest.sum())})
    return rows


def write_gate(bundle: Path, rows: list[dict], **about) -> dict:
    path = Path(bundle) / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["gate"] = dict(about, tradeoff=rows,
                            rule=("the loop takes the lowest margin whose rest_moves <= "
                                  "control.gate_rest_budget at control.evidence_leak"))
    path.write_text(json.dumps(manifest, indent=2))
    return {"at_budget_0.1": {leak: min((r["margin"] for r in rows if r["leak"] == leak
                                         and r["rest_moves"] <= 0.1), default=None) for leak in LEAKS}}


def synthetic_gate(bundle: Path, k: int) -> dict:
    """Subject k of cohort 7: the margin from its operating-point session (seed 3000 + k)."""
    from brave_sim.session.calibration import record_calibration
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
        from brave_sim.decode.evaluation.datasets import read_recording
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
