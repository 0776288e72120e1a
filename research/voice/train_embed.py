"""Train the `embed` head over Google's speech embedding, choose it on validation speakers, export.

    python -m research.voice.train_embed --search           # compare heads on the validation speakers
    python -m research.voice.train_embed [--kind mlp ...]   # train the pick, write models/embed/

Data and split are the keyword spotter's (models/kws_split.json): the head learns ONLY from the
train speakers' real clips (the ten Speech Commands words; `_unknown_`, `on`, `off` as speech that
is no command), espeak-ng renderings of every vocabulary word and of other words by the train
voice variants, and noise from the train `_silence_` files. Augmentation: speed (resampling),
gain, background noise from train noise files at 0-30 dB SNR, time shift. Hyper-parameters and
the rejection threshold are chosen on the validation speakers' clips run through the VAD exactly
as the recogniser runs them; the test speakers are never read here. Embeddings are cached (npz)
so each experiment only retrains the head (seconds).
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
from brave_sim.voice._audio import read_wav
from brave_sim.voice.dataset import SILENCE, UNKNOWN, list_clips, load_split, noise_part, tuning_pieces
from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.recognizers.embed_head import EMBED_DIR, META_FILE, WEIGHTS_FILE
from brave_sim.voice.speech_embedding import UTTERANCE_SAMPLES, SpeechEmbedding, fit_to_length
from brave_sim.voice.vad import SileroVAD
from brave_sim.voice.vocabulary import DEFAULT
from research.voice.grow_kws import tune_threshold_on
from research.voice.train_kws import ESPEAK_OTHER_WORDS, render_espeak

CLASSES = sorted(DEFAULT.words) + [UNKNOWN, SILENCE]
SPLIT_PATH = KWS_SPLIT
DEFAULT_CACHE = Path("/tmp/brave_embed")


def train_utterances(data: Path, split: dict, n_espeak: int, seed: int):
    """VAD-trimmed training utterances with labels, and the train noise recordings."""
    vad = SileroVAD()
    train = set(split["speakers"]["train"])
    vocab = set(DEFAULT.words)
    xs, ys, noise = [], [], []
    for c in list_clips(data):
        if c.folder == SILENCE:
            if noise_part(c.path, split["seed"]) == "train":
                noise.append(read_wav(c.path))
            continue
        if c.speaker not in train:
            continue
        x = read_wav(c.path)
        trimmed = vad.trim(x)
        xs.append(x if trimmed is None or len(trimmed) == 0 else trimmed)
        ys.append(c.folder if c.folder in vocab else UNKNOWN)
    rng = np.random.default_rng(seed)
    variants = split["espeak_variants"]["train"]
    rendered = render_espeak(sorted(vocab), variants, n_espeak, rng)
    rendered += [(UNKNOWN, x) for _, x in render_espeak(ESPEAK_OTHER_WORDS, variants, max(2, n_espeak // 8), rng)]
    for label, x in rendered:
        trimmed = vad.trim(x)
        xs.append(x if trimmed is None or len(trimmed) == 0 else trimmed)
        ys.append(label)
    return xs, ys, noise


class Augmenter:
    """Speed, gain and background noise on the utterance itself, then a random shift in the
    1.5 s window (the padding stays digital silence, as after the VAD at run time)."""

    def __init__(self, noise: list[np.ndarray], rng: np.random.Generator, max_shift_s: float = 0.15):
        self.noise, self.rng, self.max_shift = noise, rng, int(max_shift_s * 16000)

    def noise_piece(self, n: int) -> np.ndarray:
        rec = self.noise[self.rng.integers(len(self.noise))]
        start = int(self.rng.integers(0, max(1, len(rec) - n)))
        seg = rec[start:start + n].astype(np.float32)
        return np.pad(seg, (0, n - len(seg)))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        rng = self.rng
        y = x.astype(np.float32)
        if rng.random() < 0.5:
            from scipy.signal import resample
            y = resample(y, max(160, int(len(y) * rng.uniform(0.88, 1.12))))
        y = y * 10 ** (rng.uniform(-10, 6) / 20)
        if self.noise and rng.random() < 0.8:
            seg = self.noise_piece(len(y))
            snr = rng.uniform(0, 30)
            y = y + seg * np.sqrt((np.mean(y ** 2) + 1e-3) / (np.mean(seg ** 2) + 1e-3) / 10 ** (snr / 10))
        y = np.clip(y, -32768, 32767).astype(np.int16)
        return fit_to_length(y, UTTERANCE_SAMPLES, int(rng.integers(-self.max_shift, self.max_shift + 1)))

    def silence(self) -> np.ndarray:
        """Noise alone, of a length the VAD might let through, at a random level."""
        n = int(self.rng.integers(4800, 16001))
        seg = self.noise_piece(n) * self.rng.uniform(0.05, 2.0)
        return fit_to_length(np.clip(seg, -32768, 32767).astype(np.int16), UTTERANCE_SAMPLES)


def _cache_path(cache: Path, name: str, key: str) -> Path:
    return cache / f"{name}_{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"


def train_embeddings(data: Path, copies: int, n_espeak: int, seed: int, cache: Path, threads: int):
    """(copies, n, windows, 96) augmented train embeddings with labels (cached)."""
    path = _cache_path(cache, "embed_train", f"{data.resolve()}|{copies}|{n_espeak}|{seed}|v1")
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return z["x"], z["y"]
    t0 = time.perf_counter()
    split = load_split(SPLIT_PATH)
    xs, ys, noise = train_utterances(data, split, n_espeak, seed)
    print(f"train utterances {len(xs)} ({time.perf_counter() - t0:.0f} s)", flush=True)
    rng = np.random.default_rng(seed + 1)
    aug = Augmenter(noise, rng)
    emb = SpeechEmbedding(threads=threads)
    n_sil = max(1, len(xs) // (len(CLASSES) - 1))
    labels = np.array([CLASSES.index(y) for y in ys] + [CLASSES.index(SILENCE)] * n_sil)
    out = []
    for k in range(copies):
        clips = [fit_to_length(x) if k == 0 else aug(x) for x in xs] + [aug.silence() for _ in range(n_sil)]
        out.append(emb.embed(np.stack(clips)).astype(np.float16))
        print(f"  copy {k + 1}/{copies} ({time.perf_counter() - t0:.0f} s)", flush=True)
    x = np.stack(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x, y=labels)
    return x, labels


def extra_other_words() -> list[str]:
    """More words that are no command, for espeak-ng to say: pocketsphinx's garbage list
    (common English words) minus every vocabulary word and the words train_kws already uses."""
    from brave_sim.voice.recognizers.sphinx import PocketSphinx
    skip = set(DEFAULT.words) | set(ESPEAK_OTHER_WORDS)
    return sorted(set(PocketSphinx.GARBAGE) - skip)


def extra_unknown_embeddings(copies: int, per_word: int, seed: int, cache: Path, noise, threads: int):
    """(copies, m, windows, 96) espeak-ng renderings of extra_other_words() by the train voice
    variants, augmented like the train set (cached): many more examples of speech that is no command."""
    words = extra_other_words()
    path = _cache_path(cache, "embed_extra", f"{copies}|{per_word}|{seed}|{','.join(words)}|v1")
    if path.exists():
        return np.load(path, allow_pickle=False)["x"]
    vad = SileroVAD()
    rng = np.random.default_rng(seed + 2)
    variants = load_split(SPLIT_PATH)["espeak_variants"]["train"]
    xs = []
    for _, x in render_espeak(words, variants, per_word, rng):
        trimmed = vad.trim(x)
        xs.append(x if trimmed is None or len(trimmed) == 0 else trimmed)
    aug = Augmenter(noise, np.random.default_rng(seed + 3))
    emb = SpeechEmbedding(threads=threads)
    x = np.stack([emb.embed(np.stack([fit_to_length(u) if k == 0 else aug(u) for u in xs])).astype(np.float16)
                  for k in range(copies)])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x)
    return x


def train_noise(data: Path) -> list[np.ndarray]:
    split = load_split(SPLIT_PATH)
    return [read_wav(c.path) for c in list_clips(data)
            if c.folder == SILENCE and noise_part(c.path, split["seed"]) == "train"]


def train_speakers(data: Path, n: int) -> np.ndarray:
    """The speaker of each row of train_embeddings (None for espeak-ng and noise rows): the
    real clips come first, in list_clips order, exactly as train_utterances reads them."""
    train = set(load_split(SPLIT_PATH)["speakers"]["train"])
    real = [c.speaker for c in list_clips(data) if c.folder != SILENCE and c.speaker in train]
    return np.array(real + [""] * (n - len(real)))


def validation_embeddings(data: Path, cache: Path, threads: int):
    """Every validation-speaker clip and validation noise segment as the recogniser sees it:
    (embeddings of those the VAD passes, folders of all, passed mask). Cached."""
    path = _cache_path(cache, "embed_val", f"{data.resolve()}|v1")
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return z["x"], list(z["folders"]), z["passed"]
    vad = SileroVAD()
    folders, clips, passed = [], [], []
    for c, piece in tuning_pieces(data, load_split(SPLIT_PATH)["speakers"]["val"]):
        speech = vad.trim(piece)
        ok = speech is not None and len(speech) > 0
        folders.append(c.folder)
        passed.append(ok)
        if ok:
            clips.append(fit_to_length(speech))
    x = SpeechEmbedding(threads=threads).embed(np.stack(clips))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x, folders=np.array(folders), passed=np.array(passed))
    return x, folders, np.array(passed)


def fit_heads(x, y, kind: str, hidden: int, epochs: int, n_heads: int, seed: int, dropout: float = 0.3,
              weight_decay: float = 1e-2, threads: int = 1, unknown_weight: float = 1.0, batch: int = 128):
    """Train n_heads heads (seeds seed..) on the augmented copies; returns (mean, std, [arrays])."""
    import torch

    from research.voice._embed_head import HEADS

    torch.set_num_threads(threads)
    copies, n, w, d = x.shape
    flat = x.reshape(-1, w, d).astype(np.float32)
    mean, std = flat.mean(0), flat.std(0) + 1e-3
    counts = np.bincount(y, minlength=len(CLASSES)).astype(np.float32)
    weight = (counts.sum() / np.maximum(counts, 1)) ** 0.5
    weight[CLASSES.index(UNKNOWN)] *= unknown_weight   # > 1: other speech costs more when taken for a word
    weight = torch.tensor(weight / weight.mean(), dtype=torch.float32)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight, label_smoothing=0.05)
    X = torch.from_numpy((x.astype(np.float32) - mean) / std)
    Y = torch.from_numpy(y).long()
    members = []
    for k in range(n_heads):
        torch.manual_seed(seed + k)
        rng = np.random.default_rng(seed + k)
        model = HEADS[kind](w, len(CLASSES), hidden, dropout)
        opt = torch.optim.AdamW(model.parameters(), lr=2e-3, weight_decay=weight_decay)
        steps = epochs * -(-n // batch)
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=2e-3, total_steps=steps)
        model.train()
        for epoch in range(epochs):
            c = (epoch + k) % copies
            order = torch.from_numpy(rng.permutation(n))
            for i in range(0, n, batch):
                b = order[i:i + batch]
                opt.zero_grad()
                loss_fn(model(X[c, b]), Y[b]).backward()
                opt.step()
                sched.step()
        members.append(model.eval().arrays())
    return mean, std, members


def val_figures(proba: np.ndarray, folders: list[str], passed: np.ndarray, threshold: float | None = None) -> dict:
    """Threshold (chosen here when None) and accuracy / false accepts on the validation clips."""
    full = np.zeros((len(folders), len(CLASSES)), np.float32)
    full[:, CLASSES.index(SILENCE)] = 1.0          # the VAD stopped it: rejected
    full[passed] = proba
    if threshold is None:
        threshold = tune_threshold_on(full, folders, passed, CLASSES)
    top, conf = full.argmax(1), full.max(1)
    words = set(DEFAULT.words)
    accepted = np.isin(top, [CLASSES.index(w) for w in words]) & (conf >= threshold) & passed
    f = np.array(folders)
    cmd = np.isin(f, list(words))
    right = accepted & cmd & (np.array(CLASSES)[top] == f)
    other = ~cmd & (f != SILENCE)
    noise = f == SILENCE
    rate = lambda hit, rows: float(hit[rows].mean()) if rows.any() else None  # noqa: E731
    return {"threshold": threshold, "accuracy": rate(right, cmd), "fa_other": rate(accepted, other),
            "fa_noise": rate(accepted, noise), "argmax_accuracy": rate(np.array(CLASSES)[top] == f, cmd & passed),
            "n": {"command": int(cmd.sum()), "other": int(other.sum()), "noise": int(noise.sum())}}


def predict(mean, std, members, kind: str, x: np.ndarray) -> np.ndarray:
    from brave_sim.voice.recognizers.embed_head import head_logits, softmax
    z = (x.astype(np.float32) - mean) / std
    return np.mean([softmax(head_logits(kind, m, z)) for m in members], axis=0)


def out_of_fold(x, y, speakers, kind: str, hidden: int, epochs: int, dropout: float, wd: float,
                n_heads: int, seed: int, folds: int = 5, extra=None, unknown_weight: float = 1.0):
    """Speaker-grouped cross-validation over the TRAIN speakers: each fold's real clips scored
    (clean copy) by heads trained on the other folds (+ all espeak-ng and noise rows).
    Returns (probabilities, folders) of the real train clips: 5x more non-command speech than
    the validation speakers hold, to choose the rejection threshold on."""
    ids = sorted(set(speakers) - {""})
    fold_of = {s: i % folds for i, s in enumerate(np.random.default_rng(seed).permutation(ids))}
    fold = np.array([fold_of.get(s, -1) for s in speakers])
    probs, folders = [], []
    for k in range(folds):
        keep = fold != k
        xt, yt = x[:, keep], y[keep]
        if extra is not None:
            xt = np.concatenate([xt, extra], axis=1)
            yt = np.concatenate([yt, np.full(extra.shape[1], CLASSES.index(UNKNOWN))])
        mean, std, members = fit_heads(xt, yt, kind, hidden, epochs, n_heads, seed, dropout, wd,
                                       unknown_weight=unknown_weight)
        rows = fold == k
        probs.append(predict(mean, std, [as_stored(m) for m in members], kind, x[0, rows]))
        folders += [CLASSES[i] for i in y[rows]]
    return np.concatenate(probs), folders


SEARCH = [  # (kind, hidden, epochs, dropout, weight_decay)
    ("mlp", 128, 30, 0.3, 1e-2), ("mlp", 256, 30, 0.5, 1e-2), ("mlp", 64, 30, 0.3, 1e-2),
    ("conv", 96, 30, 0.3, 1e-2), ("conv", 128, 40, 0.3, 1e-2), ("mlp", 128, 60, 0.5, 5e-2),
]


def search(x, y, vx, folders, passed, n_heads: int, seed: int, threads: int) -> list[dict]:
    rows = []
    for kind, hidden, epochs, dropout, wd in SEARCH:
        t0 = time.perf_counter()
        mean, std, members = fit_heads(x, y, kind, hidden, epochs, n_heads, seed, dropout, wd, threads)
        fig = val_figures(predict(mean, std, members, kind, vx), folders, passed)
        row = {"kind": kind, "hidden": hidden, "epochs": epochs, "dropout": dropout, "weight_decay": wd, **fig}
        rows.append(row)
        print(f"{kind:4s} h{hidden:<4d} e{epochs:<3d} d{dropout} wd{wd}: th {fig['threshold']:.2f} "
              f"acc {fig['accuracy']:.1%} fa {fig['fa_other']:.1%}/{fig['fa_noise']:.1%} "
              f"argmax {fig['argmax_accuracy']:.1%} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return rows


def as_stored(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The head's weights as they ship: float16 on disk (half the size), float32 in use."""
    return {n: v.astype(np.float16).astype(np.float32) for n, v in arrays.items()}


def export(out: Path, mean, std, members, kind: str, config: dict, figures: dict) -> dict:
    from safetensors.numpy import save_file

    out.mkdir(parents=True, exist_ok=True)
    state = {"mean": mean.astype(np.float32), "std": std.astype(np.float32)}
    for k, m in enumerate(members):
        state.update({f"h{k}.{n}": np.ascontiguousarray(v, np.float16) for n, v in m.items()})
    save_file(state, str(out / WEIGHTS_FILE))
    meta = {"classes": CLASSES, "kind": kind, "n_heads": len(members), "threshold": figures["threshold"],
            "utterance_samples": UTTERANCE_SAMPLES, "embedding": "google/speech_embedding/1 via openwakeword==0.5.1 "
            "resources/models/{melspectrogram,embedding_model}.onnx", "config": config,
            "figures": figures, "split": "models/kws_split.json (trained on train, tuned on val)",
            "sha256": {WEIGHTS_FILE: file_sha256(out / WEIGHTS_FILE)}}
    (out / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")
    (out / WEIGHTS_FILE).chmod(0o644)
    return meta


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech")
    p.add_argument("--out", type=Path, default=EMBED_DIR)
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="embedding cache folder (npz)")
    p.add_argument("--copies", type=int, default=8, help="augmented copies of the train set (the first is clean)")
    p.add_argument("--espeak-per-word", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--search", action="store_true", help="print validation figures of the candidate heads")
    p.add_argument("--kind", default="mlp", choices=("mlp", "conv"))
    p.add_argument("--hidden", type=int, default=512)
    p.add_argument("--epochs", type=int, default=40)
    p.add_argument("--dropout", type=float, default=0.6)
    p.add_argument("--weight-decay", type=float, default=1e-2)
    p.add_argument("--heads", type=int, default=1,
                   help="heads averaged (seeds seed..seed+n-1); 3 did worse out of fold (88.1 vs 89.7 %%)")
    p.add_argument("--unknown-weight", type=float, default=8.0,
                   help="extra loss weight of the _unknown_ class (chosen by cross-validation: 8)")
    p.add_argument("--cv-folds", type=int, default=5,
                   help="choose the threshold on out-of-fold train-speaker clips + validation (0: validation only)")
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    x, y = train_embeddings(a.data, a.copies, a.espeak_per_word, a.seed, a.cache, a.threads)
    vx, folders, passed = validation_embeddings(a.data, a.cache, a.threads)
    print(f"embeddings: train {x.shape} val {vx.shape} ({time.perf_counter() - t0:.0f} s)", flush=True)
    if a.search:
        search(x, y, vx, folders, passed, a.heads, a.seed, a.threads)
        return 0
    mean, std, members = fit_heads(x, y, a.kind, a.hidden, a.epochs, a.heads, a.seed, a.dropout,
                                   a.weight_decay, a.threads, a.unknown_weight)
    members = [as_stored(m) for m in members]  # the threshold is chosen on the weights that ship
    pv = predict(mean, std, members, a.kind, vx)
    figures = {"validation_at_own_threshold": val_figures(pv, folders, passed)}
    if a.cv_folds:
        # the rejection threshold on a pool 6x the validation speakers' other speech: out-of-fold
        # scores of the train speakers' real clips + the validation clips (never a test speaker)
        po, fo = out_of_fold(x, y, train_speakers(a.data, len(y)), a.kind, a.hidden, a.epochs, a.dropout,
                             a.weight_decay, a.heads, a.seed, a.cv_folds, unknown_weight=a.unknown_weight)
        full_v = np.zeros((len(folders), len(CLASSES)), np.float32)
        full_v[:, CLASSES.index(SILENCE)] = 1.0
        full_v[passed] = pv
        ok = np.concatenate([np.ones(len(fo), bool), passed])
        pooled = val_figures(np.concatenate([po, full_v])[ok], list(fo) + list(folders), ok)
        figures["pooled_out_of_fold_and_validation"] = pooled
        figures["out_of_fold_at_pooled_threshold"] = val_figures(po, fo, np.ones(len(fo), bool), pooled["threshold"])
        figures["validation"] = val_figures(pv, folders, passed, pooled["threshold"])
    else:
        figures["validation"] = figures["validation_at_own_threshold"]
    figures["threshold"] = figures["validation"]["threshold"]
    config = {"kind": a.kind, "hidden": a.hidden, "epochs": a.epochs, "dropout": a.dropout,
              "weight_decay": a.weight_decay, "unknown_weight": a.unknown_weight, "heads": a.heads,
              "copies": a.copies, "espeak_per_word": a.espeak_per_word, "seed": a.seed, "cv_folds": a.cv_folds}
    export(a.out, mean, std, members, a.kind, config, figures)
    print(json.dumps(figures, indent=1))
    print(f"threshold {figures['threshold']:.2f}; wrote {a.out} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
