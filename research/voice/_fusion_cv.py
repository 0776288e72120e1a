"""Out-of-fold keyword-spotter outputs over the non-test speakers, for training the fusion.

The fusion classifier must learn how far to trust the network on a voice it never heard, so it
is trained on network outputs for speakers that network did not see: the 85 train+validation
speakers of `kws_split.json` are cut into 5 speaker-grouped folds, one net is trained per fold on
the other four (68 speakers, as many as the shipped nets saw) with the shipped recipe
(`train_kws._train_one`, same augmentation and width 48, but 20 epochs instead of 40), and it scores its fold's clips
as the recogniser will see them (Silero VAD trim, centred in one second). The fold nets,
averaged, are also the fusion back-end's network (the shipped four together saw all 85 speakers). The test
speakers are never read here.
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.voice._audio import read_wav
from brave_sim.voice.dataset import SILENCE, UNKNOWN, list_clips, load_split, noise_part, tuning_pieces
from brave_sim.voice.features import fit_to_clip, log_mel
from brave_sim.voice.vocabulary import DEFAULT

N_FOLDS = 5
#: half the shipped recipe's 40: five nets had to fit in an hour on two shared cores
FOLD_EPOCHS = 20
CLASSES = sorted(DEFAULT.words) + [UNKNOWN, SILENCE]


def speaker_folds(speakers, n_folds: int = N_FOLDS, seed: int = 0) -> dict[str, int]:
    """Each speaker's fold, from a fixed permutation (every person stays on one side)."""
    ordered = sorted(set(speakers))
    order = np.random.default_rng(seed + 1000).permutation(len(ordered))
    return {ordered[i]: k % n_folds for k, i in enumerate(order)}


def heldout_utterances(data: Path, split_path: Path, vad) -> dict:
    """Every non-test speaker's clip and every validation noise segment as the recogniser sees
    it: raw audio, the VAD-trimmed utterance (None when the VAD finds no speech), folder, speaker."""
    split = load_split(split_path)["speakers"]
    rows = {"folder": [], "speaker": [], "raw": [], "speech": [], "path": []}
    for c, piece in tuning_pieces(data, set(split["train"]) | set(split["val"])):
        speech = vad.trim(piece)
        rows["folder"].append(c.folder)
        rows["speaker"].append(c.speaker or "")
        rows["raw"].append(piece)
        rows["speech"].append(None if speech is None or len(speech) == 0 else speech)
        rows["path"].append(str(c.path))
    return rows


def _training_features(data: Path, rows: dict, folds: dict[str, int], cache: Path, copies: int = 10,
                       n_espeak: int = 60, seed: int = 0):
    """Augmented training features of all non-test speech plus espeak renders, with each row's
    fold (-1: espeak or noise, in every fold's training set). Cached on disk."""
    key = f"{data.resolve()}|{seed}|{n_espeak}|{copies}|folds{N_FOLDS}|v1"
    path = cache / f"fusion_train_features_{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return z["x"], z["y"], z["fold"]
    from research.voice.train_kws import (ESPEAK_OTHER_WORDS, _Augmenter, espeak_voices, featurize,
                                          render_espeak)
    rng = np.random.default_rng(seed)
    vocab = set(DEFAULT.words)
    utts, labels, ufold = [], [], []
    for folder, spk, raw, speech in zip(rows["folder"], rows["speaker"], rows["raw"], rows["speech"]):
        if folder == SILENCE:
            continue
        utts.append(raw if speech is None else speech)
        labels.append(folder if folder in vocab else UNKNOWN)
        ufold.append(folds[spk])
    voices = espeak_voices(seed)
    from brave_sim.voice.vad import SileroVAD
    vad = SileroVAD()
    for words, n in ((sorted(vocab), n_espeak), (ESPEAK_OTHER_WORDS, max(2, n_espeak // 8))):
        for word, x in render_espeak(words, voices["train"], n, rng):
            t = vad.trim(x)
            utts.append(x if t is None else t)
            labels.append(word if word in vocab else UNKNOWN)
            ufold.append(-1)
    noise = [read_wav(c.path) for c in list_clips(data)
             if c.folder == SILENCE and noise_part(c.path, 0) == "train"]
    x, y = featurize(utts, labels, CLASSES, _Augmenter(noise, rng), copies, noise, rng)
    n_sil = len(y) // copies - len(utts)
    fold = np.tile(np.concatenate([np.asarray(ufold), -np.ones(n_sil, int)]), copies)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x, y=y, fold=fold)
    return x, y, fold


def clean_features(rows: dict) -> np.ndarray:
    """Log-mel of each VAD-passed utterance centred in one second (zeros where the VAD stopped it)."""
    out = np.zeros((len(rows["speech"]),) + log_mel(np.zeros((1, 16000), np.int16)).shape[1:], np.float32)
    for i, s in enumerate(rows["speech"]):
        if s is not None:
            out[i] = log_mel(fit_to_clip(s)[None])[0]
    return out


def fold_nets(data: Path, rows: dict, folds: dict[str, int], cache: Path, epochs: int = FOLD_EPOCHS,
              width: int = 48, copies: int = 10, threads: int = 2, only_cached: bool = False):
    """The fold nets (trained or loaded from the cache) and out-of-fold probabilities.

    `only_cached`: use the folds whose nets are already trained and leave the other folds' clips
    out (NaN rows), when there is no time to train the rest."""
    import torch
    from safetensors.torch import load_file, save_file

    from research.voice._kws_net import KeywordNet

    torch.set_num_threads(threads)
    clean = clean_features(rows)
    row_fold = np.array([folds.get(s, -1) if f != SILENCE else -1 for f, s in zip(rows["folder"], rows["speaker"])])
    oof = np.full((len(clean), len(CLASSES)), np.nan, np.float32)
    nets, feats = [], None
    for k in range(N_FOLDS):
        path = cache / f"fusion_fold{k}_e{epochs}_w{width}.safetensors"
        net = KeywordNet(len(CLASSES), width)
        if only_cached and not path.exists():
            continue
        if path.exists():
            net.load_state_dict(load_file(str(path)))
        else:
            if feats is None:
                t0 = time.perf_counter()
                feats = _training_features(data, rows, folds, cache, copies)
                print(f"training features {feats[0].shape} in {time.perf_counter() - t0:.0f} s", flush=True)
            x, y, fold = feats
            keep = fold != k
            mine = row_fold == k
            from research.voice.train_kws import _train_one
            yva = np.array([CLASSES.index(f if f in CLASSES else UNKNOWN) for f in np.asarray(rows["folder"])[mine]])
            net = _train_one(x[keep], y[keep], clean[mine], yva, len(CLASSES), copies, epochs, 10 + k, width)
            save_file({n: v.contiguous() for n, v in net.state_dict().items()}, str(path))
        net.eval()
        nets.append(net)
        mine = row_fold == k
        with torch.no_grad():
            oof[mine] = torch.softmax(net(torch.from_numpy(clean[mine])), 1).numpy()
    # validation noise has no speaker: every fold net is "out of fold" for it; use their mean
    noise = row_fold == -1
    with torch.no_grad():
        oof[noise] = np.mean([torch.softmax(n(torch.from_numpy(clean[noise])), 1).numpy() for n in nets], 0)
    return nets, oof, clean


def main(argv=None) -> int:
    import argparse

    from brave_sim.paths import shared_data_dir
    from brave_sim.voice._audio import default_cache_dir
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.vad import SileroVAD

    p = argparse.ArgumentParser(description="train the five fold nets (cached)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--epochs", type=int, default=FOLD_EPOCHS)
    a = p.parse_args(argv)
    data, cache = shared_data_dir() / "speech", default_cache_dir() / "fusion"
    t0 = time.perf_counter()
    rows = heldout_utterances(data, KWS_SPLIT, SileroVAD())
    folds = speaker_folds([s for s in rows["speaker"] if s])
    print(f"{len(rows['folder'])} clips in {time.perf_counter() - t0:.0f} s", flush=True)
    fold_nets(data, rows, folds, cache, epochs=a.epochs, threads=a.threads)
    print(json.dumps({"done_s": round(time.perf_counter() - t0)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
