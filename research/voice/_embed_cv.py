"""Out-of-fold `embed` head probabilities over the non-test speakers, on the fusion's folds.

To weigh the embedding's evidence against the keyword spotter's and pocketsphinx's, a fusion
classifier must see embed outputs for voices the head never heard. The 85 train+validation
speakers are cut into the SAME 5 speaker-grouped folds as the kws fold nets
(`_fusion_cv.speaker_folds`); one head per fold, with the shipped recipe (MLP 512, dropout 0.6,
40 epochs, `_unknown_` weight 8, 8 augmented copies), learns from the other four folds' real
clips (~68 speakers, as many as the shipped head saw) plus every espeak-ng and noise row, and
scores its fold's clips as the recogniser sees them (VAD-trimmed, centred in 1.5 s). The train
speakers' augmented embeddings come from train_embed's cache; the validation speakers' are
made here with the same augmenter (cached). Test speakers are never read.
"""
from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np

from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.speech_embedding import SpeechEmbedding, fit_to_length
from brave_sim.voice.vocabulary import DEFAULT

#: the shipped embed head's recipe (models/embed/embed.json "config")
RECIPE = {"kind": "mlp", "hidden": 512, "epochs": 40, "dropout": 0.6, "weight_decay": 1e-2,
          "unknown_weight": 8.0, "heads": 1, "copies": 8, "espeak_per_word": 60, "seed": 0}


def _key(rows: dict, extra: str) -> str:
    h = hashlib.sha1(("|".join(rows["path"]) + extra).encode()).hexdigest()[:12]
    return h


def clean_embeddings(rows: dict, cache: Path, threads: int = 1) -> np.ndarray:
    """(n_rows, windows, 96) embedding of each VAD-passed utterance (zeros where the VAD stopped it)."""
    path = cache / f"embed_rows_{_key(rows, 'clean|v1')}.npz"
    if path.exists():
        return np.load(path, allow_pickle=False)["x"]
    passed = [i for i, s in enumerate(rows["speech"]) if s is not None]
    emb = SpeechEmbedding(threads=threads)
    got = emb.embed(np.stack([fit_to_length(rows["speech"][i]) for i in passed]))
    out = np.zeros((len(rows["speech"]),) + got.shape[1:], np.float32)
    out[passed] = got
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=out)
    return out


def val_training_embeddings(rows: dict, val_speakers: set[str], noise, cache: Path, copies: int,
                            seed: int, threads: int = 1):
    """Augmented embeddings (copies, m, windows, 96), labels and speakers of the validation
    speakers' real clips, made exactly as train_embed makes the train speakers' (cached)."""
    from research.voice.train_embed import CLASSES, Augmenter

    idx = [i for i, (f, s) in enumerate(zip(rows["folder"], rows["speaker"])) if f != SILENCE and s in val_speakers]
    utts = [rows["raw"][i] if rows["speech"][i] is None else rows["speech"][i] for i in idx]
    vocab = set(DEFAULT.words)
    y = np.array([CLASSES.index(rows["folder"][i] if rows["folder"][i] in vocab else UNKNOWN) for i in idx])
    spk = np.array([rows["speaker"][i] for i in idx])
    path = cache / f"embed_valtrain_{_key(rows, f'{copies}|{seed}|v1')}.npz"
    if path.exists():
        return np.load(path, allow_pickle=False)["x"], y, spk
    aug = Augmenter(noise, np.random.default_rng(seed + 7))
    emb = SpeechEmbedding(threads=threads)
    x = np.stack([emb.embed(np.stack([fit_to_length(u) if k == 0 else aug(u) for u in utts])).astype(np.float16)
                  for k in range(copies)])
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x)
    return x, y, spk


def embed_out_of_fold(data: Path, rows: dict, folds: dict[str, int], cache: Path, threads: int = 1,
                      embed_cache: Path | None = None) -> np.ndarray:
    """(n_rows, classes) out-of-fold head probabilities; VAD-stopped rows are all `_silence_`;
    validation noise (no speaker, never trained on) gets the mean of the five fold heads."""
    from research.voice import train_embed as te

    path = cache / f"embed_oof_{_key(rows, repr(sorted(RECIPE.items())) + repr(sorted(folds.items())) + 'v1')}.npz"
    if path.exists():
        return np.load(path, allow_pickle=False)["p"]
    r = RECIPE
    t0 = time.perf_counter()
    embed_cache = embed_cache or te.DEFAULT_CACHE
    xt, yt = te.train_embeddings(data, r["copies"], r["espeak_per_word"], r["seed"], embed_cache, threads)
    st = te.train_speakers(data, len(yt))
    split = te.load_split(te.SPLIT_PATH)
    xv, yv, sv = val_training_embeddings(rows, set(split["speakers"]["val"]), te.train_noise(data), cache,
                                         r["copies"], r["seed"], threads)
    x = np.concatenate([xt, xv], axis=1)
    y = np.concatenate([yt, yv])
    row_fold = np.array([folds.get(s, -1) if s else -1 for s in np.concatenate([st, sv])])
    clean = clean_embeddings(rows, cache, threads)
    target = np.array([folds.get(s, -1) if f != SILENCE else -1 for f, s in zip(rows["folder"], rows["speaker"])])
    passed = np.array([s is not None for s in rows["speech"]])
    out = np.zeros((len(target), len(te.CLASSES)), np.float32)
    out[:, te.CLASSES.index(SILENCE)] = 1.0
    noise_p = []
    for k in sorted(set(folds.values())):
        keep = row_fold != k
        mean, std, members = te.fit_heads(x[:, keep], y[keep], r["kind"], r["hidden"], r["epochs"], r["heads"],
                                          r["seed"], r["dropout"], r["weight_decay"], threads, r["unknown_weight"])
        members = [te.as_stored(m) for m in members]
        mine = (target == k) & passed
        out[mine] = te.predict(mean, std, members, r["kind"], clean[mine])
        if ((target == -1) & passed).any():
            noise_p.append(te.predict(mean, std, members, r["kind"], clean[(target == -1) & passed]))
        print(f"  embed fold {k}: {int(keep.sum())} training rows, {int(mine.sum())} scored "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    if noise_p:
        out[(target == -1) & passed] = np.mean(noise_p, axis=0)
    np.savez(path, p=out)
    return out
