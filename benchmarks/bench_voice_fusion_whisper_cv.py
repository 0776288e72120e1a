"""How sure is the out-of-fold gain of adding Whisper to fusion-embed? (not a test; non-test speakers only)

    .venv/bin/python benchmarks/bench_voice_fusion_whisper_cv.py [--n-frames 300] [--top-k 4] [--resamples 200]

Rebuilds fusion_whisper_cv's out-of-fold pool (68 train+validation speakers; cached embed fold
heads, kws fold nets, pocketsphinx and Whisper evidence), cross-validates fusion-embed's recipe
(embed+kws) and the same with Whisper's evidence (embed+kws+whisper), and prints a speaker
bootstrap of their accuracy difference at <= 2 % false accepts, the threshold re-picked in every
resample (as round 5 did for fusion-embed over embed).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # research/ is not installed
from bench_voice_fusion_embed_cv import accuracy_at  # noqa: E402


def main() -> int:
    import torch

    from brave_sim.voice.vocabulary import DEFAULT
    from research.voice._fusion_cv import CLASSES
    from research.voice.fusion_embed_cv import speaker_fold_of_clips
    from research.voice.fusion_whisper_cv import pool, restrict_top_k, whisper_evidence, whisper_tables
    from research.voice.train_fusion import cross_validate

    p = argparse.ArgumentParser()
    p.add_argument("--n-frames", type=int, default=300)
    p.add_argument("--top-k", type=int, default=4)
    p.add_argument("--from-top-k", type=int, default=None, help="derive top-k from a wider cached run (0: all)")
    p.add_argument("--resamples", type=int, default=200)
    a = p.parse_args()
    torch.set_num_threads(1)
    rows, emb, kws, sphinx, _ = pool(1)
    folders = rows["folder"]
    if a.from_top_k is not None:
        wev = [restrict_top_k(e, a.top_k) for e in whisper_evidence(rows, a.n_frames, a.from_top_k or None)]
    else:
        wev = whisper_evidence(rows, a.n_frames, a.top_k or None)
    tables, clip, words = whisper_tables(rows, sphinx, kws, emb, wev, CLASSES)
    fof = speaker_fold_of_clips(rows)
    decided = {}
    for name in ("embed+kws", "embed+kws+whisper"):
        X = tables[name]
        y = np.array([float(words[r % len(words)] == folders[clip[r]]) for r in range(len(X))])
        bw, bp = cross_validate(X, y, clip, fof, words, folders, 1.0, 0.1)
        decided[name] = (np.array([w or "" for w in bw]), np.asarray(bp))
    f = np.asarray(folders)
    cmd = np.isin(f, list(DEFAULT.words))
    other, noise = ~cmd & (f != "_silence_"), f == "_silence_"
    full = np.arange(len(f))
    for name, (w, q) in decided.items():
        print(f"{name}: {accuracy_at(w, q, f, full, cmd, other, noise):.1%} at <= 2 % false accepts")
    spk = np.array([s or q for s, q in zip(rows["speaker"], rows["path"])])
    ids = np.unique(spk)
    members = {s: np.flatnonzero(spk == s) for s in ids}
    rng = np.random.default_rng(0)
    diff = []
    for _ in range(a.resamples):
        idx = np.concatenate([members[s] for s in rng.choice(ids, len(ids))])
        diff.append(accuracy_at(*decided["embed+kws+whisper"], f, idx, cmd, other, noise)
                    - accuracy_at(*decided["embed+kws"], f, idx, cmd, other, noise))
    d = np.array(diff)
    print(f"speaker bootstrap ({a.resamples}): (embed+kws+whisper) - (embed+kws) at <= 2 % false accepts: "
          f"mean {d.mean():+.3f}, 5th pct {np.percentile(d, 5):+.3f}, 95th pct {np.percentile(d, 95):+.3f}, "
          f"P(<= 0) {np.mean(d <= 0):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
