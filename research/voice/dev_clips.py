"""The test folder's NON-test speakers as extra training rows for `embed-sc-dev` (issue 16, round 9).

    python -m research.voice.dev_clips [--aug 3]      # decode, VAD, embed (cached)

Why: speech_train holds no real speech that sounds like a command but is none (no on/off), so
embed-sc took `off` for `up` (round 8). The test folder `../shared/data/speech` was split by
speaker long ago (models/kws_split.json: 68 train, 17 val, 29 test speakers); its train and val
speakers' on/off and other non-vocabulary clips are such speech. Only those speakers are read
here, never one of the 29 test speakers; the reserved enrolment words are skipped, as in
sc_clips. Their command words are read too, so the head sees command words and other speech
from the same recordings (WAV, where speech_train is Opus) and cannot learn "WAV = no command".

Rows are sc_clips.TrainClip: kws_split "train" speakers -> split "training", "val" -> "validation".
Augmented copies of the training speakers' clips (train_embed.Augmenter) come as rows with split
"training_aug": fitted on (with their speaker's fold) but never scored.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from brave_sim.paths import shared_data_dir
from brave_sim.voice._audio import read_wav
from brave_sim.voice.dataset import SILENCE, UNKNOWN, list_clips, load_split
from research.voice.sc_clips import RESERVED, TrainClip
from research.voice.sc_features import DEFAULT_CACHE

VERSION = "v1"
AUG_SPLIT = "training_aug"


def list_dev_clips(root: Path, split: dict, words) -> list[TrainClip]:
    """The clips of the split's train and val speakers (sorted): command words labelled as such,
    every other word (on, off, `_unknown_` words) labelled `_unknown_`; no test speaker, no noise,
    no reserved word."""
    part = {s: "training" for s in split["speakers"]["train"]}
    part.update({s: "validation" for s in split["speakers"]["val"]})
    test = set(split["speakers"]["test"])
    out = []
    for c in list_clips(root):
        if c.folder == SILENCE or c.speaker is None or c.speaker in test or c.speaker not in part:
            continue
        if not c.word or c.word in RESERVED:
            continue
        label = c.folder if c.folder in words else UNKNOWN
        out.append(TrainClip(c.path, label, c.word, c.speaker, part[c.speaker]))
    return out


def dev_features(root: Path, split_path: Path, cache: Path, n_aug: int, seed: int = 0, one_clip: bool = False):
    """(1, n, windows, 96) float16 embeddings, the TrainClips (clean rows of every clip, then
    n_aug augmented rows of each training-speaker clip, split AUG_SPLIT) and the VAD mask. Cached.
    one_clip (round 10): every row embedded alone, as at run time (sc_features.embed_each)."""
    from brave_sim.voice.speech_embedding import SpeechEmbedding, fit_to_length
    from brave_sim.voice.vad import SileroVAD
    from brave_sim.voice.vocabulary import DEFAULT
    from research.voice.train_embed import Augmenter, train_noise

    split = load_split(split_path)
    clips = list_dev_clips(root, split, set(DEFAULT.words))
    aug_of = [c for c in clips if c.split == "training"]
    rows = clips + [TrainClip(c.path, c.label, c.word, c.speaker, AUG_SPLIT) for _ in range(n_aug) for c in aug_of]
    path = cache / f"dev_a{n_aug}_s{seed}_{len(clips)}_{VERSION}{'_one' if one_clip else ''}.npz"
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return z["x"], rows, z["passed"]
    vad = SileroVAD()
    audio, passed = {}, {}
    for c in clips:
        x = read_wav(c.path)
        s = vad.trim(x)
        passed[c.path] = s is not None and len(s) > 0
        audio[c.path] = s if passed[c.path] else x
    aug = Augmenter(train_noise(root), np.random.default_rng(seed + 77))
    inputs = [fit_to_length(audio[c.path]) for c in clips] + [aug(audio[c.path]) for c in rows[len(clips):]]
    if one_clip:
        from research.voice.sc_features import embed_each
        x = embed_each(inputs)[None]
    else:
        emb = SpeechEmbedding()
        x = np.concatenate([emb.embed(np.stack(inputs[i:i + 512])) for i in range(0, len(inputs), 512)])
        x = x.astype(np.float16)[None]
    ok = np.array([passed[c.path] for c in rows])
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x, passed=ok)
    return x, rows, ok


def main(argv=None) -> int:
    from research.voice.train_embed import SPLIT_PATH

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech")
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    p.add_argument("--aug", type=int, default=3, help="augmented copies of each training-speaker clip")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    x, rows, ok = dev_features(a.data, SPLIT_PATH, a.cache, a.aug, a.seed)
    parts = {s: sum(r.split == s for r in rows) for s in ("training", "validation", AUG_SPLIT)}
    other = sum(r.label == UNKNOWN and r.split != AUG_SPLIT for r in rows)
    print(f"dev rows {x.shape}, {parts}, other speech {other}, VAD passed {ok.mean():.1%} "
          f"({time.perf_counter() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
