"""How long each vocabulary word takes to say: the speech extent of real clips, measured by the VAD.

For the voice MODEL of the study (brave_sim.sim.voice_model.MeasuredVoiceChannel): a word
occupies the speaker from its onset to its offset, and the recogniser hears it only after the
endpointer's hangover. Real words: Speech Commands clips of the held-out speakers (the ones
`brave voice-eval` scores, kws_split.json "test"), trimmed by the project's Silero VAD (its
0.1 s padding removed again). Words with no real recordings (base, elbow, fingers, grip, ...):
the espeak-ng render of the word (held-out voice variants, the VAD likewise), scaled by the
median real/espeak ratio over the words that have both. Writes JSON; not a test.

    nice -n 10 .venv/bin/python -m research.voice.word_durations --out docs/results/voice/word_durations.json
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def speech_s(vad, samples) -> float | None:
    from brave_sim.voice._audio import SAMPLE_RATE
    segs = vad.segments(samples)
    if not segs:
        return None
    pad = vad.pad_s * SAMPLE_RATE
    start = segs[0].start + (pad if segs[0].start > 0 else 0)
    end = segs[-1].end - (pad if segs[-1].end < len(samples) else 0)
    return max(0.05, (end - start) / SAMPLE_RATE)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--espeak-per-word", type=int, default=8)
    a = p.parse_args()
    from brave_sim.voice._audio import read_wav
    from brave_sim.voice.channel import ClipPicker
    from brave_sim.voice.vad import SileroVAD
    from brave_sim.voice.vocabulary import DEFAULT

    vad = SileroVAD()
    picker = ClipPicker("speech-commands", seed=0)
    espeak = ClipPicker("espeak", seed=1)
    real, synth = {}, {}
    for word in DEFAULT.words:
        values = [speech_s(vad, read_wav(path)) for path in picker.real_clips(word)]
        values = [v for v in values if v is not None]
        if values:
            real[word] = values
        synth[word] = [v for v in (speech_s(vad, espeak.audio(word)[0]) for _ in range(a.espeak_per_word))
                       if v is not None]
    ratio = float(np.median([np.median(real[w]) / np.median(synth[w]) for w in real if synth.get(w)]))
    words = {}
    for word in DEFAULT.words:
        if word in real:
            v = np.asarray(real[word])
            words[word] = {"median_s": round(float(np.median(v)), 3), "p90_s": round(float(np.percentile(v, 90)), 3),
                           "n": int(v.size), "source": "speech-commands held-out speakers, silero VAD"}
        elif synth.get(word):
            v = np.asarray(synth[word]) * ratio
            words[word] = {"median_s": round(float(np.median(v)), 3), "p90_s": round(float(np.percentile(v, 90)), 3),
                           "n": int(v.size), "source": f"espeak-ng held-out voices x {ratio:.2f} (real/espeak ratio)"}
    result = {"words": words, "espeak_to_real_ratio": round(ratio, 3),
              "note": "speech onset to offset; the endpointer's hangover comes on top (voice latency)"}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1) + "\n")
    for w, d in words.items():
        print(f"{w:8s} {d['median_s']:.3f} s (p90 {d['p90_s']:.3f}, n={d['n']}) {d['source']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
