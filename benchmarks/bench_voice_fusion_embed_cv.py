"""How sure is the out-of-fold gain of `fusion-embed` over `embed`? (not a test; non-test speakers only)

    .venv/bin/python benchmarks/bench_voice_fusion_embed_cv.py [--resamples 200]

Rebuilds the out-of-fold pool of `fusion_embed_cv` (cached embed fold heads, kws fold nets and
pocketsphinx scores of the 68 train+validation speakers with kws fold outputs), prints the
embed+kws fusion's accuracy at 1 / 2 / 3 % false accepts for several regularisation strengths,
its top-word accuracy without rejection, and a speaker bootstrap of (fused - embed alone)
accuracy at <= 2 % false accepts, the threshold re-picked in every resample.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # research/ is not installed


def accuracy_at(words, conf, folders, idx, cmd, other, noise, target=0.02) -> float:
    w, p, f = words[idx], conf[idx], folders[idx]
    c, o, n = cmd[idx], other[idx], noise[idx]
    for th in np.arange(0.05, 0.995, 0.005):
        a = (w != "") & (p >= th)
        if a[o].mean() <= target and (not n.any() or a[n].mean() <= target):
            return float((a & (w == f))[c].mean())
    return 0.0


def main() -> int:
    import torch

    from brave_sim.paths import shared_data_dir
    from brave_sim.voice._audio import default_cache_dir
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.vad import SileroVAD
    from brave_sim.voice.vocabulary import DEFAULT
    from research.voice._embed_cv import embed_out_of_fold
    from research.voice._fusion_cv import CLASSES, fold_nets, heldout_utterances, speaker_folds
    from research.voice.fusion_embed_cv import build_tables, speaker_fold_of_clips, top_word_rule, tradeoff
    from research.voice.train_fusion import cross_validate, sphinx_evidence

    p = argparse.ArgumentParser()
    p.add_argument("--resamples", type=int, default=200)
    a = p.parse_args()
    torch.set_num_threads(1)
    data, cache = shared_data_dir() / "speech", default_cache_dir() / "fusion"
    rows = heldout_utterances(data, KWS_SPLIT, SileroVAD())
    folds = speaker_folds([s for s in rows["speaker"] if s])
    emb = embed_out_of_fold(data, rows, folds, cache, 1)
    passed = np.array([s is not None for s in rows["speech"]])
    _, kws, _ = fold_nets(data, rows, folds, cache, threads=1, only_cached=True)
    used = ~np.isnan(kws).any(1)
    rows = {k: [v[i] for i in np.flatnonzero(used)] for k, v in rows.items()}
    kws, emb, passed = kws[used], emb[used], passed[used]
    folders = rows["folder"]
    tables, clip, words = build_tables(rows, sphinx_evidence(rows, cache), kws, emb, CLASSES)
    fof = speaker_fold_of_clips(rows)
    X = tables["embed+kws"]
    y = np.array([float(words[r % len(words)] == folders[clip[r]]) for r in range(len(X))])
    f = np.asarray(folders)
    cmd = np.isin(f, list(DEFAULT.words))
    decided = {}
    for C, Cv in ((1.0, 0.1), (1.0, 1.0), (0.1, 0.1), (10.0, 1.0)):
        bw, bp = cross_validate(X, y, clip, fof, words, folders, C, Cv)
        decided[(C, Cv)] = (bw, bp)
        top = np.mean([w == t for w, t, c in zip(bw, f, cmd) if c])
        print(f"embed+kws C {C}/{Cv}: {json.dumps(tradeoff(bw, bp, folders))}; top word right {top:.1%}")
    ew, ep = top_word_rule(emb, passed, CLASSES)
    print(f"embed alone: {json.dumps(tradeoff(ew, ep, folders))}")
    as_arr = lambda ws: np.array([w or "" for w in ws])  # noqa: E731
    fw, fp = decided[(1.0, 0.1)]
    fw, ew = as_arr(fw), as_arr(ew)
    other, noise = ~cmd & (f != "_silence_"), f == "_silence_"
    spk = np.array([s or q for s, q in zip(rows["speaker"], rows["path"])])
    ids = np.unique(spk)
    members = {s: np.flatnonzero(spk == s) for s in ids}
    rng = np.random.default_rng(0)
    diff = []
    for _ in range(a.resamples):
        idx = np.concatenate([members[s] for s in rng.choice(ids, len(ids))])
        diff.append(accuracy_at(fw, np.asarray(fp), f, idx, cmd, other, noise)
                    - accuracy_at(ew, np.asarray(ep), f, idx, cmd, other, noise))
    d = np.array(diff)
    print(f"speaker bootstrap ({a.resamples}): fused - embed at <= 2 % false accepts: mean {d.mean():+.3f}, "
          f"5th pct {np.percentile(d, 5):+.3f}, 95th pct {np.percentile(d, 95):+.3f}, P(<= 0) {np.mean(d <= 0):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
