"""Speech-embedding features of speech_train, cached: the slow part of training `embed-sc`.

    python -m research.voice.sc_features --copy 0 --shard 0 --shards 2   # decode, VAD, clean embeddings
    python -m research.voice.sc_features --copy 1 --shard 0 --shards 2   # one augmented copy

Each clip is decoded, VAD-trimmed as at run time (the shared Silero VAD) and centred in 1.5 s;
copy 0 is clean, copy k >= 1 is augmented (train_embed.Augmenter: speed, gain, noise from the
TRAIN part of the test folder's noise files at 0-30 dB SNR, time shift). Shards let two shared
cores work at once; every piece is one npz under the cache folder, merged by `load_features`.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from brave_sim.paths import shared_data_dir
from brave_sim.voice.speech_embedding import SpeechEmbedding, fit_to_length
from brave_sim.voice.vad import SileroVAD
from brave_sim.voice.vocabulary import DEFAULT
from research.voice.sc_clips import list_train_clips, read_opus

DEFAULT_CACHE = Path.home() / ".cache" / "brave_sim" / "embed_sc"
VERSION = "v1"


def _piece(cache: Path, kind: str, copy: int, shard: int, shards: int) -> Path:
    return cache / f"{kind}_c{copy}_s{shard}of{shards}_{VERSION}.npz"


def trimmed_shard(data: Path, cache: Path, shard: int, shards: int):
    """(audio list, passed mask) of the shard's clips: VAD-trimmed, or the whole clip when the
    VAD stops it (the mask says which; stopped clips count as rejected at evaluation)."""
    path = _piece(cache, "trimmed", 0, shard, shards)
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return np.split(z["audio"], z["offsets"][1:-1]), z["passed"]
    clips = list_train_clips(data, set(DEFAULT.words))[shard::shards]
    vad = SileroVAD()
    out, passed = [], []
    for c in clips:
        x = read_opus(c.path)
        s = vad.trim(x)
        ok = s is not None and len(s) > 0
        out.append(s if ok else x)
        passed.append(ok)
    offsets = np.concatenate([[0], np.cumsum([len(a) for a in out])])
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, audio=np.concatenate(out), offsets=offsets, passed=np.array(passed))
    return out, np.array(passed)


def embed_shard(data: Path, cache: Path, copy: int, shard: int, shards: int, seed: int = 0) -> Path:
    """Write the (n, windows, 96) float16 embeddings of one copy of one shard."""
    from research.voice.train_embed import Augmenter, train_noise

    path = _piece(cache, "emb", copy, shard, shards)
    if path.exists():
        return path
    t0 = time.perf_counter()
    audio, passed = trimmed_shard(data, cache, shard, shards)
    print(f"shard {shard}: {len(audio)} clips trimmed ({time.perf_counter() - t0:.0f} s)", flush=True)
    if copy == 0:
        clips = [fit_to_length(a) for a in audio]
    else:
        aug = Augmenter(train_noise(shared_data_dir() / "speech"), np.random.default_rng(seed * 1000 + copy * 10 + shard))
        clips = [aug(a) for a in audio]
    emb = SpeechEmbedding()
    x = np.concatenate([emb.embed(np.stack(clips[i:i + 512])) for i in range(0, len(clips), 512)])
    np.savez(path, x=x.astype(np.float16), passed=passed)
    print(f"shard {shard} copy {copy}: {x.shape} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return path


def trimmed_audio(data: Path, cache: Path, n: int, shards: int = 2) -> list[np.ndarray]:
    """The VAD-trimmed speech_train utterances in list_train_clips order (sc_features' cache)."""
    order = np.concatenate([np.arange(n)[s::shards] for s in range(shards)])
    flat = [a for s in range(shards) for a in trimmed_shard(data, cache, s, shards)[0]]
    out = [None] * n
    for i, a in zip(order, flat):
        out[i] = a
    return out


def embed_each(clips) -> np.ndarray:
    """(n, windows, 96) float16, each clip (already centred) embedded ALONE, as every back-end does at
    run time: openwakeword's melspectrogram model scales by its whole input batch, so a call on 512
    clips gives each clip other numbers (round 10; the v1 caches here were made that way)."""
    emb = SpeechEmbedding()
    return np.stack([emb.embed(np.asarray(c)[None])[0] for c in clips]).astype(np.float16)


def one_clip_embeddings(audio: list[np.ndarray], cache: Path, key: str) -> np.ndarray:
    """embed_each of VAD-trimmed utterances centred in 1.5 s, cached under `key`."""
    path = cache / f"single_emb_{key}_{len(audio)}_v1.npz"
    if path.exists():
        return np.load(path, allow_pickle=False)["x"]
    x = embed_each([fit_to_length(a) for a in audio])
    np.savez(path, x=x)
    return x


def load_features(data: Path, cache: Path, copies: int, shards: int):
    """(copies, n, windows, 96) embeddings in list_train_clips order, the clips, the VAD mask."""
    clips = list_train_clips(data, set(DEFAULT.words))
    order = np.concatenate([np.arange(len(clips))[s::shards] for s in range(shards)])
    xs, passed = [], None
    for k in range(copies):
        parts = [np.load(_piece(cache, "emb", k, s, shards), allow_pickle=False) for s in range(shards)]
        x = np.concatenate([p["x"] for p in parts])
        out = np.empty_like(x)
        out[order] = x
        xs.append(out)
        if passed is None:
            passed = np.empty(len(clips), bool)
            passed[order] = np.concatenate([p["passed"] for p in parts])
    return np.stack(xs), clips, passed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech_train")
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    p.add_argument("--copy", type=int, default=0, help="0: clean; k >= 1: the k-th augmented copy")
    p.add_argument("--shard", type=int, default=0, help="which of the shards this process embeds")
    p.add_argument("--shards", type=int, default=1, help="clips split round-robin over this many processes")
    p.add_argument("--seed", type=int, default=0, help="augmentation seed (with copy and shard)")
    a = p.parse_args(argv)
    embed_shard(a.data, a.cache, a.copy, a.shard, a.shards, a.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
