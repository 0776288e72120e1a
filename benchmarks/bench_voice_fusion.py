"""The fusion back-end on held-out speakers at several operating points, in one pass (not a test).

    .venv/bin/python benchmarks/bench_voice_fusion.py [--model-dir DIR] [--data DIR]

One pass over the real clips of the speakers in models/kws_split.json "test" (the fusion was
trained and its thresholds chosen on the other speakers only): for each clip the fused best word
and P(right) are kept, then accuracy and false accepts are printed at the shipped threshold and at
every threshold the cross-validation chose for another false-accept target (fusion.json
"cross_validated" -> "fusion_thresholds_at_false_accepts"). Latency: VAD + fusion, one core.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # research/ is not installed


def main() -> int:
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    p = argparse.ArgumentParser()
    p.add_argument("--model-dir", type=Path, default=None)
    p.add_argument("--data", type=Path, default=None)
    a = p.parse_args()
    from brave_sim.paths import shared_data_dir
    from brave_sim.voice._audio import read_wav, segments_of
    from brave_sim.voice.dataset import SILENCE, list_clips
    from brave_sim.voice.evaluate import seen_speakers, summarise
    from brave_sim.voice.recognizer import CommandRecognizer
    from research.voice.backends import register

    register()   # `fusion` is a research back-end
    rec = CommandRecognizer("fusion", model_dir=a.model_dir)
    seen = seen_speakers(rec)
    clips = [c for c in list_clips(a.data or shared_data_dir() / "speech") if c.speaker is None or c.speaker not in seen]
    out, lat = [], []
    for c in clips:
        audio = read_wav(c.path)
        for piece in (segments_of(audio, 1.0) if c.folder == SILENCE else [audio]):
            t0 = time.perf_counter()
            speech = rec.vad.trim(piece)
            word, prob = (None, 0.0) if speech is None or len(speech) == 0 else rec.backend.decide(speech)
            lat.append(time.perf_counter() - t0)
            out.append((c.folder, word, prob))
    ops = {"shipped": rec.backend.threshold}
    ops.update({f"CV FA {k}": v for k, v in
                rec.backend.meta["cross_validated"].get("fusion_thresholds_at_false_accepts", {}).items()})
    print("| operating point | threshold | accuracy | false accepts (other speech) | false accepts (noise) | per word |")
    print("|---|---|---|---|---|---|")
    for name, th in ops.items():
        rows = [(f, w if w is not None and q >= th else None) for f, w, q in out]
        r = summarise(rows, lat, rec.vocabulary, "fusion")
        print(f"| {name} | {th:.3f} | {r['accuracy']:.1%} | {r['false_accept_unknown']:.1%} | "
              f"{r['false_accept_silence']:.1%} | " + ", ".join(f"{w} {v:.0%}" for w, v in r["per_word"].items()) + " |")
    ms = np.asarray(lat) * 1000
    print(f"clips {r['n_clips']}; latency p50 {np.percentile(ms, 50):.1f} ms, p95 {np.percentile(ms, 95):.1f} ms; "
          f"peak RSS {r['max_rss_mb']:.0f} MB")
    print(json.dumps({"n_clips": r["n_clips"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
