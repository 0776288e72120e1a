"""The calibrated synthetic decoders' decisions on a session of their own, cached for the fit.

For each subject k of the synthetic study's cohort (seed 7): its calibrated bundle
(research/study/make_calibrated_bundles.py, with its operating point in the manifest) streams
that script's separate scoring session (10 cues per class, noise seed 2000 + k; the bundle was
trained on 1000 + k and its threshold set on 3000 + k) at 15 Hz as the loop does, the cue as the
intent. Writes OUT/syn_s<k>.npz like research/study/stream_replay_decoders.py, plus the
bundle's threshold and hysteresis (research/study/fit_decoder_model.py --synthetic uses them).

    python -m research.study.stream_synthetic_decoders --subjects 0-4 \
        --bundles runs/calibrated_bundles --out runs/curve/streams
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
COHORT_SEED = 7  # as make_calibrated_bundles.py


def main(argv=None) -> int:
    import torch

    from brave_sim.session.calibration import record_calibration
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="0-4", help="FIRST-LAST of cohort 7")
    p.add_argument("--bundles", type=Path, default=Path("runs/calibrated_bundles"))
    p.add_argument("--out", type=Path, default=Path("runs/curve/streams"))
    args = p.parse_args(argv)
    lo, hi = (int(x) for x in args.subjects.split("-"))
    args.out.mkdir(parents=True, exist_ok=True)
    for k in range(lo, hi + 1):
        bundle = args.bundles / f"s{k}"
        online = json.loads((bundle / "manifest.json").read_text()).get("online") or {}
        session = record_calibration("synthetic", 10, seed=2000 + k, subject=k,
                                     cohort_seed=COHORT_SEED, log=lambda *a: None)
        s = stream_session(OnlineDecoder.from_bundle(bundle), session)
        np.savez(args.out / f"syn_s{k}.npz", probabilities=s.probabilities, classes=np.array(s.classes),
                 cue=s.cue.astype(str), since_onset=s.since_onset, since_end=s.since_end,
                 threshold=float(online.get("threshold", 0.45)), hysteresis=float(online.get("hysteresis", 0.05)))
        print(f"s{k}: streamed session {2000 + k} through {bundle} (threshold {online.get('threshold')})",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
