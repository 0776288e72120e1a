"""What a truncated Whisper context costs on one core (not a test): tiny.en encoder time by
context length, and the whole `WhisperScorer.score()` by context and words scored exactly.

    .venv/bin/python benchmarks/bench_voice_whisper_latency.py [--clips 40] [--frames 200 300 500 1000 3000]

The process pins itself to one CPU core. Clips: VAD-trimmed real utterances of validation speakers
(any clips would do: no accuracy is measured here). Prints p50 / p95 ms per setting, and
faster-whisper's own `transcribe()` (30 s padding) on a few clips for reference.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def percentiles(ms) -> str:
    return f"p50 {np.percentile(ms, 50):6.1f} ms  p95 {np.percentile(ms, 95):6.1f} ms"


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--clips", type=int, default=40)
    p.add_argument("--frames", type=int, nargs="+", default=[200, 300, 500, 1000, 3000])
    p.add_argument("--top-k", type=int, nargs="+", default=[0, 2, 4, 6], help="0: all words")
    a = p.parse_args()
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import ctranslate2

    from brave_sim.paths import shared_data_dir
    from brave_sim.voice._audio import read_wav
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.dataset import list_clips, load_split
    from brave_sim.voice.vad import SileroVAD
    from brave_sim.voice.vocabulary import DEFAULT
    from brave_sim.voice.recognizers.whisper_scores import WhisperScorer

    val = set(load_split(KWS_SPLIT)["speakers"]["val"])
    vad = SileroVAD()
    utts = []
    for c in list_clips(shared_data_dir() / "speech"):
        if c.speaker in val:
            s = vad.trim(read_wav(c.path))
            if s is not None and len(s):
                utts.append(s)
        if len(utts) >= a.clips:
            break
    print(f"{len(utts)} utterances, one core; load {os.getloadavg()[0]:.1f}")
    for n in a.frames:
        sc = WhisperScorer(DEFAULT.words, n_frames=n, top_k=4)
        ms = []
        for s in utts:
            mel = ctranslate2.StorageView.from_array(sc.log_mel(s)[None])
            t = time.perf_counter()
            sc._model.encode(mel, to_cpu=True)
            ms.append(1e3 * (time.perf_counter() - t))
        print(f"encode only, {n:4d} frames ({n / 100:.0f} s context): {percentiles(ms)}", flush=True)
    for n in [f for f in a.frames if f <= 1000]:
        for k in a.top_k:
            sc = WhisperScorer(DEFAULT.words, n_frames=n, top_k=k or None)
            sc.score(utts[0])
            ms = []
            for s in utts:
                t = time.perf_counter()
                sc.score(s)
                ms.append(1e3 * (time.perf_counter() - t))
            print(f"score(), {n:4d} frames, {'all' if not k else k} words exact: {percentiles(ms)}", flush=True)
    from faster_whisper import WhisperModel
    model = WhisperModel(str(sc.model_dir), device="cpu", compute_type="int8", cpu_threads=1)
    ms = []
    for s in utts[:10]:
        t = time.perf_counter()
        list(model.transcribe(s.astype(np.float32) / 32768.0, beam_size=1, language="en")[0])
        ms.append(1e3 * (time.perf_counter() - t))
    print(f"faster-whisper transcribe() (30 s padding), 10 clips: {percentiles(ms)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
