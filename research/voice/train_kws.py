"""Train the keyword spotter on the development clips, split by speaker, and export it.

    python -m research.voice.train_kws [--data DIR] [--out research/voice/models] [--epochs N]

Real Speech Commands clips give the ten words they hold (and, from _unknown_, on and off,
examples of speech that is not a command); espeak-ng renders every vocabulary word, with many
accents and voice variants, for the words no real recording holds (elbow, fingers, grip, ...).
Speakers are split 60/15/25 (train / tune the rejection threshold / never seen) and espeak
voice variants likewise; the split is written beside the model so `voice-eval` measures only
held-out speakers. Weights are saved as safetensors and the network as ONNX for inference.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.hashing import file_sha256
from brave_sim.paths import shared_data_dir
from brave_sim.voice._audio import default_cache_dir, espeak, read_wav
from research.voice.backends import RESEARCH_MODELS_DIR as MODELS_DIR  # where the kws model files live
from brave_sim.voice.dataset import SILENCE, UNKNOWN, list_clips, noise_part, split_speakers
from brave_sim.voice.features import CLIP_SAMPLES, fit_to_clip, log_mel
from brave_sim.voice.vad import SileroVAD
from brave_sim.voice.vocabulary import DEFAULT

ESPEAK_ACCENTS = ("en-us", "en-gb", "en-gb-scotland", "en-gb-x-rp", "en-gb-x-gbclan",
                  "en-gb-x-gbcwmd", "en-029", "en-us-nyc")
ESPEAK_VARIANTS = ("", "m1", "m2", "m3", "m4", "m5", "m6", "m7", "f1", "f2", "f3", "f4", "f5",
                   "klatt", "klatt2", "klatt3", "Andy", "Annie", "Gene", "Mike", "adam", "ed",
                   "iven", "john", "linda", "max", "paul", "steph", "travis", "robert")
#: Words espeak says as examples of speech that is not a command (none rhyme too closely).
ESPEAK_OTHER_WORDS = ("hello", "table", "water", "banana", "seven", "window", "yellow", "music",
                      "cat", "dog", "house", "tree", "happy", "zero", "one", "two", "three",
                      "four", "five", "six", "eight", "nine", "bed", "bird", "follow", "forward",
                      "backward", "learn", "visual", "wow", "sheila", "marvin", "on", "off",
                      "coffee", "paper", "green", "phone", "light", "maybe", "thanks", "later")


def espeak_voices(seed: int = 0) -> dict[str, list[str]]:
    """Voice variants split 75 / 25 so the synthetic test words come from unheard voices."""
    variants = list(ESPEAK_VARIANTS)
    order = np.random.default_rng(seed).permutation(len(variants))
    cut = int(round(0.75 * len(variants)))
    return {"train": sorted(variants[i] for i in order[:cut]),
            "test": sorted(variants[i] for i in order[cut:])}


def voice_name(accent: str, variant: str) -> str:
    return f"{accent}+{variant}" if variant else accent


def render_espeak(words, variants, n_per_word: int, rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    """n_per_word espeak renderings of each word, random accent, variant, speed and pitch."""
    out = []
    for word in words:
        for _ in range(n_per_word):
            accent = ESPEAK_ACCENTS[rng.integers(len(ESPEAK_ACCENTS))]
            variant = variants[rng.integers(len(variants))]
            speed = int(rng.integers(110, 210))
            pitch = int(rng.integers(20, 80))
            out.append((word, espeak(word, voice_name(accent, variant), speed, pitch)))
    return out


class _Augmenter:
    """Random shift, gain, speed and background noise, so few speakers go further."""

    def __init__(self, noise: list[np.ndarray], rng: np.random.Generator):
        self.noise = noise
        self.rng = rng

    def __call__(self, x: np.ndarray) -> np.ndarray:
        rng = self.rng
        y = x.astype(np.float32)
        if rng.random() < 0.5:  # speed / pitch change by resampling
            from scipy.signal import resample
            y = resample(y, max(160, int(len(y) * rng.uniform(0.88, 1.12))))
        y = y * 10 ** (rng.uniform(-10, 6) / 20)
        clip = fit_to_clip(np.clip(y, -32768, 32767).astype(np.int16),
                           shift=int(rng.integers(-1600, 1601))).astype(np.float32)
        if self.noise and rng.random() < 0.8:
            n = self.noise[rng.integers(len(self.noise))]
            start = int(rng.integers(0, max(1, len(n) - CLIP_SAMPLES)))
            seg = n[start:start + CLIP_SAMPLES].astype(np.float32)
            seg = np.pad(seg, (0, CLIP_SAMPLES - len(seg)))
            p_sig = np.mean(clip ** 2) + 1e-3
            p_noise = np.mean(seg ** 2) + 1e-3
            snr = rng.uniform(3, 30)
            clip = clip + seg * np.sqrt(p_sig / p_noise / 10 ** (snr / 10))
        return np.clip(clip, -32768, 32767).astype(np.int16)


def _utterance(vad: SileroVAD, x: np.ndarray) -> np.ndarray:
    trimmed = vad.trim(x)
    return x if trimmed is None else trimmed


def build_sets(data: Path, seed: int, n_espeak: int) -> tuple[dict, dict]:
    """Utterances (VAD-trimmed, as the recogniser will see them) per part, and the split."""
    rng = np.random.default_rng(seed)
    clips = list_clips(data)
    speakers = split_speakers([c.speaker for c in clips if c.speaker], (0.6, 0.15, 0.25), seed)
    part_of = {s: p for p, ss in speakers.items() for s in ss}
    voices = espeak_voices(seed)
    vocab = set(DEFAULT.words)
    vad = SileroVAD()
    sets = {p: {"x": [], "y": []} for p in ("train", "val")}
    noise = {"train": [], "val": []}
    for c in clips:
        part = noise_part(c.path, seed) if c.folder == SILENCE else part_of.get(c.speaker, "test")
        if part not in sets:
            continue
        x = read_wav(c.path)
        if c.folder == SILENCE:
            noise[part].append(x)
            continue
        label = c.folder if c.folder in vocab else UNKNOWN
        sets[part]["x"].append(_utterance(vad, x))
        sets[part]["y"].append(label)
    for word, x in render_espeak(sorted(vocab), voices["train"], n_espeak, rng):
        sets["train"]["x"].append(_utterance(vad, x))
        sets["train"]["y"].append(word)
    for word, x in render_espeak(ESPEAK_OTHER_WORDS, voices["train"], max(2, n_espeak // 8), rng):
        sets["train"]["x"].append(_utterance(vad, x))
        sets["train"]["y"].append(UNKNOWN)
    split = {"seed": seed, "speakers": speakers, "espeak_variants": voices,
             "espeak_accents": list(ESPEAK_ACCENTS),
             "note": "speakers in 'test' and espeak variants in 'test' were never trained or tuned on"}
    return sets, {"split": split, "noise": noise}


def featurize(utterances, labels, classes, augment, copies: int, noise, rng, vtlp: bool = False):
    xs, ys = [], []
    n_sil = max(1, len(utterances) // max(1, len(classes) - 1))
    for _ in range(copies):
        clips = [augment(u) if augment else fit_to_clip(u) for u in utterances]
        ys.extend(classes.index(lbl) for lbl in labels)
        for _ in range(n_sil):  # noise alone, at random level, is the silence class
            n = noise[rng.integers(len(noise))]
            start = int(rng.integers(0, max(1, len(n) - CLIP_SAMPLES)))
            seg = (n[start:start + CLIP_SAMPLES].astype(np.float32) * rng.uniform(0.05, 2.0))
            clips.append(np.clip(np.pad(seg, (0, CLIP_SAMPLES - len(seg))), -32768, 32767).astype(np.int16))
            ys.append(classes.index(SILENCE))
        xs.append(_log_mel_warped(np.stack(clips), rng) if augment and vtlp else log_mel(np.stack(clips)))
    return np.concatenate(xs), np.asarray(ys)


def _log_mel_warped(clips: np.ndarray, rng: np.random.Generator, warps=np.linspace(0.88, 1.12, 7)):
    """Log-mel with a random vocal-tract-length warp per clip: more "speakers" from few."""
    which = rng.integers(len(warps), size=len(clips))
    out = np.empty((len(clips),) + log_mel(clips[:1]).shape[1:], np.float32)
    for k, warp in enumerate(warps):
        rows = np.flatnonzero(which == k)
        if len(rows):
            out[rows] = log_mel(clips[rows], float(warp))
    return out


def _features(data: Path, seed: int, n_espeak: int, copies: int, cache: Path | None, vtlp: bool = False):
    """Augmented training features and clean validation features (cached between runs)."""
    key = f"{data.resolve()}|{seed}|{n_espeak}|{copies}|v2" + ("|vtlp" if vtlp else "")
    path = cache / f"kws_features_{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz" if cache else None
    if path is not None and path.exists():
        z = np.load(path, allow_pickle=False)
        return z["xtr"], z["ytr"], z["xva"], z["yva"], json.loads(str(z["split"]))
    rng = np.random.default_rng(seed)
    sets, extra = build_sets(data, seed, n_espeak)
    classes = sorted(DEFAULT.words) + [UNKNOWN, SILENCE]
    aug = _Augmenter(extra["noise"]["train"], rng)
    xtr, ytr = featurize(sets["train"]["x"], sets["train"]["y"], classes, aug, copies,
                         extra["noise"]["train"], rng, vtlp)
    xva, yva = featurize(sets["val"]["x"], sets["val"]["y"], classes, None, 1, extra["noise"]["val"], rng)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, xtr=xtr, ytr=ytr, xva=xva, yva=yva, split=json.dumps(extra["split"]))
    return xtr, ytr, xva, yva, extra["split"]


def _spec_augment(x, rng: np.random.Generator):
    """Mask a random band of mel channels and of frames in each example (SpecAugment)."""
    import torch
    x = x.clone()
    for i in range(len(x)):
        f0, f = int(rng.integers(0, 36)), int(rng.integers(0, 7))
        t0, t = int(rng.integers(0, 90)), int(rng.integers(0, 13))
        x[i, f0:f0 + f, :] = x[i].mean()
        x[i, :, t0:t0 + t] = x[i].mean()
    return x if isinstance(x, torch.Tensor) else x


def _train_one(xtr, ytr, xva, yva, n_classes: int, copies: int, epochs: int, seed: int, width: int):
    import torch

    from research.voice._kws_net import KeywordNet

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    n_per = len(ytr) // copies
    model = KeywordNet(n_classes, width)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=1e-3)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=3e-3, total_steps=epochs * (-(-n_per // 64)))
    counts = np.bincount(ytr, minlength=n_classes).astype(np.float32)
    weight = torch.tensor((counts.sum() / np.maximum(counts, 1)) ** 0.5)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight / weight.mean(), label_smoothing=0.05)
    Xtr, Ytr = torch.from_numpy(xtr), torch.from_numpy(ytr)
    t0 = time.perf_counter()
    for epoch in range(epochs):
        model.train()
        copy = (epoch + seed) % copies  # each epoch sees another augmented copy of every clip
        rows = torch.from_numpy(copy * n_per + rng.permutation(n_per))
        total = 0.0
        for i in range(0, len(rows), 64):
            b = rows[i:i + 64]
            opt.zero_grad()
            loss = loss_fn(model(_spec_augment(Xtr[b], rng)), Ytr[b])
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(b)
        if epoch % 5 == 4 or epoch == epochs - 1:
            model.eval()
            with torch.no_grad():
                acc = float((model(torch.from_numpy(xva)).argmax(1).numpy() == yva).mean())
            print(f"  net {seed}: epoch {epoch + 1}/{epochs} loss {total / len(rows):.3f} "
                  f"val acc {acc:.3f} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return model.eval()


def train(data: Path, out: Path, epochs: int = 40, copies: int = 10, seed: int = 0,
          n_espeak: int = 60, threads: int = 1, n_nets: int = 3, width: int = 48,
          cache: Path | None = None, vtlp: bool = False) -> dict:
    """Train `n_nets` networks (seeds seed..seed+n-1) and export their averaged softmax."""
    import torch
    from safetensors.torch import save_file

    from research.voice._kws_net import KeywordEnsemble

    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    xtr, ytr, xva, yva, split = _features(data, seed, n_espeak, copies, cache, vtlp)
    classes = sorted(DEFAULT.words) + [UNKNOWN, SILENCE]
    print(f"features: train {xtr.shape} val {xva.shape} in {time.perf_counter() - t0:.0f} s", flush=True)
    nets = [_train_one(xtr, ytr, xva, yva, len(classes), copies, epochs, seed + k, width)
            for k in range(n_nets)]
    ensemble = KeywordEnsemble(nets).eval()
    with torch.no_grad():
        pva = ensemble(torch.from_numpy(xva)).numpy()
    print(f"ensemble val acc {float((pva.argmax(1) == yva).mean()):.3f}")
    threshold = tune_threshold(pva, yva, classes)
    out.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in ensemble.state_dict().items()}, str(out / "kws.safetensors"))
    import warnings
    warnings.filterwarnings("ignore", category=DeprecationWarning)  # the legacy exporter needs no onnxscript
    torch.onnx.export(ensemble, (torch.from_numpy(xva[:1]),), str(out / "kws.onnx"), dynamo=False,
                      input_names=["logmel"], output_names=["probs"], opset_version=17,
                      dynamic_axes={"logmel": {0: "batch"}, "probs": {0: "batch"}})
    meta = {"classes": classes, "threshold": threshold, "output": "probs", "n_nets": n_nets,
            "width": width, "vtlp": vtlp, "features": "brave_sim.voice.features.log_mel",
            "train_examples_per_epoch": int(len(ytr) // copies), "epochs": epochs, "seed": seed,
            "sha256": {f: file_sha256(out / f)
                       for f in ("kws.onnx", "kws.safetensors")}}
    (out / "kws.json").write_text(json.dumps(meta, indent=1) + "\n")
    (out / "kws_split.json").write_text(json.dumps(split, indent=1) + "\n")
    print(f"threshold {threshold:.3f}; wrote {out} in {time.perf_counter() - t0:.0f} s")
    return meta


def tune_threshold(proba: np.ndarray, y: np.ndarray, classes: list[str], max_fa: float = 0.02) -> float:
    """Lowest confidence threshold (0.01 steps) whose false accepts on validation other speech
    (the `_unknown_` class: other words, on, off) stay <= max_fa. Noise is left out: the VAD
    stops it before the network at run time."""
    reject = [classes.index(UNKNOWN), classes.index(SILENCE)]
    top, conf = proba.argmax(1), proba.max(1)
    negative = y == classes.index(UNKNOWN)
    for th in np.arange(0.30, 0.995, 0.01):
        accepted = (conf >= th) & ~np.isin(top, reject)
        if (accepted & negative).sum() <= max_fa * max(1, negative.sum()):
            return float(round(th, 2))
    return 0.99


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech")
    p.add_argument("--out", type=Path, default=MODELS_DIR)
    p.add_argument("--epochs", type=int, default=40)
    p.add_argument("--copies", type=int, default=10)
    p.add_argument("--espeak-per-word", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--nets", type=int, default=3, help="networks in the averaged ensemble")
    p.add_argument("--width", type=int, default=48)
    p.add_argument("--cache", type=Path, default=default_cache_dir(), help="feature cache folder")
    p.add_argument("--vtlp", action="store_true",
                   help="also warp the mel axis (vocal tract length); measured no gain on validation")
    a = p.parse_args(argv)
    train(a.data, a.out, a.epochs, a.copies, a.seed, a.espeak_per_word, a.threads, a.nets, a.width,
          a.cache, a.vtlp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
