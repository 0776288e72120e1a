"""A non-test noise pool big enough to set a 1 % false-accept threshold on noise.

Why: the out-of-fold pool of rounds 5-6 held only the 21 validation noise segments, so a
threshold could not see noise false accepts at the 1 % level (round 6 then let 2 of 189 noise
segments through as `go`). Only the validation noise files (`dataset.noise_part == "val"`) are
used: the train noise files were seen by the embed head and the kws nets in training (their
scores would be optimistic) and the test noise files are never read.

Segments are made within each fusion CV fold (the classifier's folds, where each noise file sits
in one), so the pool can be grouped by fold without leaks: the fold's files are chained in a
ring and cut into 1 s windows every 0.25 s (windows across two files of the fold included),
each at gains -12 / -6 / 0 / +6 dB, plus every pair of the fold's files mixed at 0 and -6 dB.
They are correlated variants of 21 recordings, not 21 x 20 independent ones: the pool makes
the threshold see *how* noise is accepted at many levels and offsets, not more kinds of noise.

Evidence on each segment is the run-time path of `fusion-whisper` (Silero VAD trim; the shipped
embed head; the four kws fold nets of models/fusion_embed; Whisper tiny.en, 500 frames, top-1
exact), none of which learned from these files. Cached as npz under /tmp/brave_whisper.
"""
from __future__ import annotations

import hashlib
import time
from itertools import combinations
from pathlib import Path

import numpy as np

from brave_sim.voice.dataset import SILENCE, list_clips, noise_part

GAINS_DB = (-12.0, -6.0, 0.0, 6.0)
MIX_GAINS_DB = (0.0, -6.0)
HOP_S = 0.25
CACHE = Path("/tmp/brave_whisper")


def _gain(x: np.ndarray, db: float) -> np.ndarray:
    return np.clip(np.round(x.astype(np.float64) * 10 ** (db / 20)), -32768, 32767).astype(np.int16)


def val_noise_files(data: Path) -> list[Path]:
    """The validation noise files (sorted): the only noise thresholds may be set on."""
    return [c.path for c in list_clips(data) if c.folder == SILENCE and noise_part(c.path, 0) == "val"]


def make_segments(files_by_fold: dict[int, list[Path]], rate: int = 16000) -> dict:
    """1 s noise segments per fold: ring windows x gains, and pairwise mixes (see module doc).
    Returns {"audio": [int16], "fold": [int], "source": [str]} (source names the files)."""
    from brave_sim.voice._audio import read_wav

    out = {"audio": [], "fold": [], "source": []}
    hop = int(HOP_S * rate)
    for k in sorted(files_by_fold):
        files = sorted(files_by_fold[k])
        clips = [read_wav(p)[:rate] for p in files]
        clips = [np.pad(c, (0, rate - len(c))) for c in clips]
        ring = np.concatenate(clips + clips[:1])
        for start in range(0, len(clips) * rate, hop):
            window = ring[start:start + rate]
            first = files[start // rate].name
            second = files[(start // rate + 1) % len(files)].name if start % rate else ""
            for db in GAINS_DB:
                out["audio"].append(_gain(window, db))
                out["fold"].append(k)
                out["source"].append(f"{first}+{start % rate / rate:.2f}s{('|' + second) if second else ''}@{db:+.0f}dB")
        for (i, a), (j, b) in combinations(enumerate(clips), 2):
            mix = (a.astype(np.float64) + b) / np.sqrt(2)
            for db in MIX_GAINS_DB:
                out["audio"].append(_gain(mix, db))
                out["fold"].append(k)
                out["source"].append(f"{files[i].name}*{files[j].name}@{db:+.0f}dB")
    return out


def noise_evidence(segments: dict, n_frames: int = 500, top_k: int | None = 1, cache: Path = CACHE,
                   threads: int = 1, prefix: str = "noise_pool") -> dict:
    """Per segment (any audio in segments["audio"]): the VAD-trimmed speech length (0: stopped),
    embed probabilities, the kws fold nets' probabilities and Whisper's evidence, as
    fusion-whisper computes them at run time."""
    from brave_sim.voice._onnx import cpu_session
    from brave_sim.voice.recognizers.embed_head import EMBED_DIR, EmbedSpotter
    from brave_sim.voice.features import fit_to_clip, log_mel
    from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR, NETS_FILE
    from brave_sim.voice.vad import SileroVAD
    from brave_sim.voice.vocabulary import DEFAULT
    from brave_sim.voice.recognizers.whisper_scores import WhisperEvidence, WhisperScorer

    words = tuple(DEFAULT.words)
    h = hashlib.sha1()
    for a in segments["audio"]:
        h.update(a.tobytes())
    path = cache / f"{prefix}_{h.hexdigest()[:12]}_n{n_frames}_k{top_k}_v1.npz"
    if not path.exists():
        t0 = time.perf_counter()
        vad, embed = SileroVAD(), EmbedSpotter(EMBED_DIR)
        nets = cpu_session(FUSION_EMBED_DIR / NETS_FILE)
        scorer = WhisperScorer(words, n_frames, top_k, threads=threads)
        n = len(segments["audio"])
        length = np.zeros(n, int)
        emb = np.zeros((n, len(embed.classes)), np.float32)
        kws = None
        first = np.zeros((n, len(words)))
        wlp = np.full((n, len(words)), np.nan)
        transcript, avg, nsp = [""] * n, np.zeros(n), np.zeros(n)
        for i, a in enumerate(segments["audio"]):
            s = vad.trim(a)
            if s is None or len(s) == 0:
                continue
            length[i] = len(s)
            emb[i] = embed.probabilities(s)
            k = nets.run(None, {"logmel": log_mel(fit_to_clip(s)[None])})[0][0]
            kws = np.zeros((n,) + k.shape, np.float32) if kws is None else kws
            kws[i] = k
            ev = scorer.score(s)
            first[i], wlp[i], transcript[i], avg[i], nsp[i] = (ev.first_logp, ev.word_logp, ev.transcript,
                                                               ev.avg_logprob, ev.no_speech_prob)
        kws = np.zeros((n, 4, len(embed.classes)), np.float32) if kws is None else kws
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(path, length=length, emb=emb, kws=kws, first=first, wlp=wlp, transcript=np.array(transcript),
                 avg=avg, nsp=nsp)
        print(f"{prefix}: {n} segments, {int((length > 0).sum())} passed the VAD "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    z = np.load(path, allow_pickle=False)
    wev = [None if z["length"][i] == 0 else
           WhisperEvidence(words, z["first"][i], z["wlp"][i], str(z["transcript"][i]), float(z["avg"][i]),
                           float(z["nsp"][i])) for i in range(len(z["length"]))]
    return {"length": z["length"], "emb": z["emb"], "kws": z["kws"], "whisper": wev}
