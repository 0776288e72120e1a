"""Train the `bcresnet` back-end: a BC-ResNet on log-mels, end to end, with `_unknown_` and `_silence_`.

    python -m research.voice.train_bcresnet [--epochs 9] [--scale 1.5]   # features (cached), train, calibrate, export

Why: every back-end before it is a head over a pretrained embedding or a TC-ResNet fitted on ~68
speakers; the field's small KWS networks are trained end to end on many speakers. Data (no test
speaker is ever read):
- train: speech_train's training-split speakers (Opus) and the development folder's kws_split
  "train" speakers (WAV): command words as themselves, every other word as `_unknown_` (the
  enrolment evaluation's reserved words left out); espeak-ng renders of every vocabulary word
  (train voice variants only: ten words have no real recording); noise of the train noise files
  as `_silence_`.
- calibration: speech_train's validation-split speakers, the kws_split "val" speakers and the
  validation noise files (noise_pool's 756 segments), none of which was trained on.
Utterances are VAD-trimmed as at run time, then centred in one second. Augmentation: time shift
(+-100 ms), gain, speed, background noise at 0-30 dB SNR (in the audio, precomputed copies), and
SpecAugment on the fly. The threshold is the lowest whose false accepts on the calibration
speakers' other speech and on the validation noise are both <= --target-fa. Export: ONNX (softmax)
and bcresnet.json (classes, threshold, hashes, calibration figures).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

CACHE = Path("/tmp/brave_bcresnet")
FEATURES_VERSION = "v1"
SNR_DB = (0.0, 5.0, 10.0, 15.0, 20.0, 30.0)


def classes_of() -> list[str]:
    from brave_sim.voice.dataset import SILENCE, UNKNOWN
    from brave_sim.voice.vocabulary import DEFAULT
    return sorted(DEFAULT.words) + [UNKNOWN, SILENCE]


def list_sources(seed: int = 0) -> dict:
    """{"train": [(loader, label, group)], "val": [...], "noise_train": [Path], "noise_val": [Path]}:
    every clip a part may read (loader: a Path, or an espeak key)."""
    from brave_sim.paths import shared_data_dir
    from brave_sim.voice.dataset import SILENCE, UNKNOWN, list_clips, load_split, noise_part
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.vocabulary import DEFAULT
    from research.voice.sc_clips import RESERVED, speech_commands_split

    vocab = set(DEFAULT.words)
    out = {"train": [], "val": [], "noise_train": [], "noise_val": []}
    root = shared_data_dir() / "speech_train"
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        for f in sorted(folder.glob("*.opus")):
            parts = f.stem.split("_")
            speaker, word = parts[0], (parts[3] if folder.name == UNKNOWN and len(parts) > 3 else folder.name)
            if word in RESERVED:
                continue
            label = folder.name if folder.name in vocab else UNKNOWN
            split = speech_commands_split(speaker)
            if split == "testing":
                continue
            out["train" if split == "training" else "val"].append((f, label, f"st:{speaker}"))
    split = load_split(KWS_SPLIT)
    part = {s: "train" for s in split["speakers"]["train"]} | {s: "val" for s in split["speakers"]["val"]}
    for c in list_clips(shared_data_dir() / "speech"):
        if c.folder == SILENCE:
            p = noise_part(c.path, 0)
            if p in ("train", "val"):
                out[f"noise_{p}"].append(c.path)
            continue
        if c.speaker not in part or not c.word or c.word in RESERVED:
            continue
        out[part[c.speaker]].append((c.path, c.folder if c.folder in vocab else UNKNOWN, f"dev:{c.speaker}"))
    return out


def espeak_items(n_per_word: int, n_other: int, seed: int) -> list[tuple[str, str, str, int, int]]:
    """(word, label, voice, speed, pitch) of espeak renders from the split's TRAIN voice variants."""
    from brave_sim.voice.dataset import UNKNOWN, load_split
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.vocabulary import DEFAULT
    from research.voice.sc_clips import RESERVED
    from research.voice.train_kws import ESPEAK_OTHER_WORDS, voice_name

    split = load_split(KWS_SPLIT)
    variants, accents = split["espeak_variants"]["train"], split["espeak_accents"]
    rng = np.random.default_rng(seed)
    items = [(w, w, n_per_word) for w in sorted(DEFAULT.words)]
    items += [(w, UNKNOWN, n_other) for w in ESPEAK_OTHER_WORDS if w not in RESERVED and w not in DEFAULT.words]
    out = []
    for word, label, n in items:
        for _ in range(n):
            voice = voice_name(accents[rng.integers(len(accents))], variants[rng.integers(len(variants))])
            out.append((word, label, voice, int(rng.integers(110, 210)), int(rng.integers(20, 80))))
    return out


def _read(path: Path) -> np.ndarray:
    from brave_sim.voice._audio import read_wav
    if path.suffix == ".opus":
        from research.voice.sc_clips import read_opus
        return read_opus(path)
    return read_wav(path)


def _noise_segment(pool: list[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """One second of training noise: a pool file, a mix of two, or coloured noise."""
    r = rng.random()
    if r < 0.7 or not pool:
        seg = pool[rng.integers(len(pool))].astype(np.float32)
        if rng.random() < 0.3:
            seg = (seg + pool[rng.integers(len(pool))].astype(np.float32)) / np.sqrt(2)
        seg = np.roll(seg, int(rng.integers(len(seg))))
    else:
        white = rng.standard_normal(16000)
        spec = np.fft.rfft(white) / np.maximum(np.arange(8001), 1) ** rng.choice([0.0, 0.5, 1.0])
        seg = np.fft.irfft(spec, 16000)
        seg = (seg / (seg.std() + 1e-9) * 1000).astype(np.float32)
    return np.pad(seg, (0, max(0, 16000 - len(seg))))[:16000]


def augment(u: np.ndarray, pool: list[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """Speed, gain, time shift and background noise at one of SNR_DB, as int16 one second."""
    from brave_sim.voice.features import fit_to_clip
    y = u.astype(np.float32)
    if rng.random() < 0.3:
        from scipy.signal import resample
        y = resample(y, max(160, int(len(y) * rng.uniform(0.9, 1.1))))
    y = y * 10 ** (rng.uniform(-10, 6) / 20)
    clip = fit_to_clip(np.clip(y, -32768, 32767).astype(np.int16), shift=int(rng.integers(-1600, 1601)))
    clip = clip.astype(np.float32)
    if rng.random() < 0.8:
        seg = _noise_segment(pool, rng)
        snr = SNR_DB[rng.integers(len(SNR_DB))]
        clip = clip + seg * np.sqrt((np.mean(clip ** 2) + 1e-3) / (np.mean(seg ** 2) + 1e-3) / 10 ** (snr / 10))
    return np.clip(clip, -32768, 32767).astype(np.int16)


def silence_clip(pool, rng) -> np.ndarray:
    seg = _noise_segment(pool, rng) * 10 ** (rng.uniform(-30, 6) / 20)
    return np.clip(seg, -32768, 32767).astype(np.int16)


def build_features(seed: int = 0, copies: int = 3, n_espeak: int = 40, n_espeak_other: int = 5) -> dict:
    """Log-mel features, cached: train (copies: clean + copies-1 augmented, float16), val (clean),
    the val noise pool, and per-row metadata."""
    from brave_sim.voice._audio import espeak
    from brave_sim.voice.dataset import SILENCE
    from brave_sim.voice.features import fit_to_clip, log_mel
    from brave_sim.voice.vad import SileroVAD
    from research.voice.noise_pool import make_segments

    key = f"{seed}|{copies}|{n_espeak}|{n_espeak_other}|{FEATURES_VERSION}"
    path = CACHE / f"features_{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return {k: z[k] for k in z.files}
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    classes = classes_of()
    src = list_sources(seed)
    vad = SileroVAD()
    pool = [_read(p) for p in src["noise_train"]]

    def utter(x):
        s = vad.trim(x)
        return x if s is None or len(s) == 0 else s

    train_u, train_y, train_g = [], [], []
    for p, label, group in src["train"]:
        train_u.append(utter(_read(p)))
        train_y.append(classes.index(label))
        train_g.append(group)
    for word, label, voice, speed, pitch in espeak_items(n_espeak, n_espeak_other, seed):
        train_u.append(utter(espeak(word, voice, speed, pitch, cache_dir=CACHE / "espeak")))
        train_y.append(classes.index(label))
        train_g.append(f"espeak:{voice}")
    print(f"train utterances {len(train_u)} ({time.perf_counter() - t0:.0f} s)", flush=True)
    n_sil = len(train_u) // (len(classes) - 1)
    xtr = []
    for k in range(copies):
        clips = [fit_to_clip(u) if k == 0 else augment(u, pool, rng) for u in train_u]
        clips += [silence_clip(pool, rng) for _ in range(n_sil)]
        xtr.append(np.concatenate([log_mel(np.stack(clips[i:i + 1024])) for i in range(0, len(clips), 1024)])
                   .astype(np.float16))
        print(f"copy {k + 1}/{copies} ({time.perf_counter() - t0:.0f} s)", flush=True)
    ytr = np.array(train_y + [classes.index(SILENCE)] * n_sil)
    # calibration rows: VAD as at run time; a clip the VAD stops is a rejection (passed = False)
    val_x, val_y, val_g, val_ok = [], [], [], []
    for p, label, group in src["val"]:
        x = _read(p)
        s = vad.trim(x)
        val_ok.append(s is not None and len(s) > 0)
        val_x.append(fit_to_clip(s if val_ok[-1] else x))
        val_y.append(classes.index(label))
        val_g.append(group)
    seg = make_segments({0: src["noise_val"]})
    for a, source in zip(seg["audio"], seg["source"]):
        s = vad.trim(a)
        val_ok.append(s is not None and len(s) > 0)
        val_x.append(fit_to_clip(s if val_ok[-1] else a))
        val_y.append(classes.index(SILENCE))
        val_g.append(f"noise:{source}")
    xva = np.concatenate([log_mel(np.stack(val_x[i:i + 1024])) for i in range(0, len(val_x), 1024)])
    out = {"xtr": np.stack(xtr), "ytr": ytr, "xva": xva.astype(np.float16), "yva": np.array(val_y),
           "va_ok": np.array(val_ok), "va_group": np.array(val_g), "tr_group": np.array(train_g)}
    CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(path, **out)
    print(f"features {out['xtr'].shape} val {out['xva'].shape} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return out


def spec_augment(x, rng: np.random.Generator, n_freq: int = 2, max_f: int = 7, n_time: int = 2, max_t: int = 12):
    """Mask random mel bands and frames (SpecAugment), each filled with the example's mean."""
    import torch
    b, f, t = x.shape
    mean = x.mean(dim=(1, 2), keepdim=True)
    mask = torch.zeros(b, f, t, dtype=torch.bool)
    fr, tr = torch.arange(f)[None, :], torch.arange(t)[None, :]
    for _ in range(n_freq):
        w, s = rng.integers(0, max_f + 1, b), rng.integers(0, f, b)
        mask |= ((fr >= torch.from_numpy(s)[:, None]) & (fr < torch.from_numpy(s + w)[:, None]))[:, :, None]
    for _ in range(n_time):
        w, s = rng.integers(0, max_t + 1, b), rng.integers(0, t, b)
        mask |= ((tr >= torch.from_numpy(s)[:, None]) & (tr < torch.from_numpy(s + w)[:, None]))[:, None, :]
    return torch.where(mask, mean.expand_as(x), x)


def train_net(feats: dict, epochs: int, scale: float, seed: int, batch: int = 128, lr: float = 5e-3,
              checkpoint: Path | None = None):
    """Train with a checkpoint after every epoch (model, optimiser, schedule and both random
    states), so a long schedule on one core that is stopped resumes where it stood and ends
    with the same weights as an uninterrupted run."""
    import torch

    from research.voice._bcresnet import BCResNet

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed + 1)
    xtr, ytr = feats["xtr"], feats["ytr"]
    n_copies, n = xtr.shape[0], xtr.shape[1]
    n_classes = len(classes_of())
    model = BCResNet(n_classes, scale)
    print(f"BC-ResNet-{scale}: {sum(p.numel() for p in model.parameters())} parameters", flush=True)
    steps = epochs * (-(-n // batch))
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=1e-3)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps, pct_start=0.15)
    counts = np.bincount(ytr, minlength=n_classes).astype(np.float64)
    weight = torch.tensor((counts.sum() / np.maximum(counts, 1)) ** 0.5, dtype=torch.float32)
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight / weight.mean(), label_smoothing=0.05)
    xva = torch.from_numpy(feats["xva"].astype(np.float32))
    t0 = time.perf_counter()
    start = 0
    if checkpoint is not None and checkpoint.exists():
        state = torch.load(checkpoint, weights_only=False)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
        start = state["epoch"]
        print(f"resumed after epoch {start} from {checkpoint}", flush=True)
    for epoch in range(start, epochs):
        model.train()
        order = rng.permutation(n)
        copy = rng.integers(0, n_copies, n)   # each row: the clean copy or one augmented copy
        total = 0.0
        for i in range(0, n, batch):
            rows = order[i:i + batch]
            x = torch.from_numpy(xtr[copy[rows], rows].astype(np.float32))
            y = torch.from_numpy(ytr[rows])
            opt.zero_grad()
            loss = loss_fn(model(spec_augment(x, rng)), y)
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(rows)
        model.eval()
        with torch.no_grad():
            pred = torch.cat([model(xva[j:j + 1024]) for j in range(0, len(xva), 1024)]).argmax(1).numpy()
        print(f"epoch {epoch + 1}/{epochs} loss {total / n:.3f} val argmax acc {np.mean(pred == feats['yva']):.3f} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
        if checkpoint is not None:
            tmp = checkpoint.with_suffix(".tmp")
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                        "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                        "epoch": epoch + 1}, tmp)
            tmp.replace(checkpoint)
    return model.eval()


def val_probabilities(model, feats) -> np.ndarray:
    import torch
    xva = torch.from_numpy(feats["xva"].astype(np.float32))
    with torch.no_grad():
        return torch.cat([torch.softmax(model(xva[j:j + 1024]), 1) for j in range(0, len(xva), 1024)]).numpy()


def decisions(p: np.ndarray, ok: np.ndarray, classes: list[str], threshold: float) -> np.ndarray:
    """Accepted class per row, -1 for a rejection (top class `_unknown_`/`_silence_`, under the
    threshold, or the VAD stopped it): the back-end's rule (_base.top_word)."""
    top = p.argmax(1)
    n_words = len(classes) - 2
    acc = ok & (top < n_words) & (p[np.arange(len(p)), top] >= threshold)
    return np.where(acc, top, -1)


def _rate(x: np.ndarray) -> float:
    return float(np.mean(x)) if len(x) else float("nan")


def calibrate(p, feats, classes, target: float, hold_dev_other: bool = False) -> dict:
    """The lowest threshold (0.005 steps) with false accepts <= target on the calibration speakers'
    other speech and on the validation noise (and, with hold_dev_other, on the development `val`
    speakers' other speech alone: on/off); figures per pool at that threshold."""
    y, ok, g = feats["yva"], feats["va_ok"], feats["va_group"]
    n_words = len(classes) - 2
    unk, sil = y == classes.index("_unknown_"), y == classes.index("_silence_")
    cmd = y < n_words
    real_cmd = cmd & np.isin(y, [classes.index(w) for w in ("down", "go", "left", "no", "right", "stop", "up", "yes")])
    dev = np.char.startswith(g.astype(str), "dev:")

    def figs(th):
        d = decisions(p, ok, classes, th)
        return {"threshold": round(float(th), 3),
                "right": _rate(d[real_cmd] == y[real_cmd]),
                "right_dev_speakers": _rate(d[real_cmd & dev] == y[real_cmd & dev]),
                "fa_unknown": _rate(d[unk] >= 0), "fa_unknown_dev_speakers": _rate(d[unk & dev] >= 0),
                "fa_noise": _rate(d[sil] >= 0),
                "top_word_right": _rate(p[real_cmd].argmax(1) == y[real_cmd])}

    chosen = None
    for th in np.arange(0.0, 1.0, 0.005):
        f = figs(th)
        if f["fa_unknown"] <= target and f["fa_noise"] <= target and (
                not hold_dev_other or f["fa_unknown_dev_speakers"] <= target):
            chosen = f
            break
    if chosen is None:
        raise SystemExit("no threshold meets the false-accept target")
    return {"chosen": chosen, "target_fa": target, "hold_dev_other": hold_dev_other,
            "counts": {"command_words": int(real_cmd.sum()), "command_words_dev_speakers": int((real_cmd & dev).sum()),
                       "other_speech": int(unk.sum()), "other_speech_dev_speakers": int((unk & dev).sum()),
                       "noise_segments": int(sil.sum()), "vad_stopped": int((~ok).sum())},
            "at": {f"{t:.2f}": figs(t) for t in (0.3, 0.5, 0.7, 0.8, 0.9, 0.95)}}


def export(model, out: Path, classes, calibration: dict, args: dict) -> None:
    import warnings

    import torch

    from brave_sim.voice.recognizers.bcresnet import META_FILE, NET_FILE

    class WithSoftmax(torch.nn.Module):
        def __init__(self, net):
            super().__init__()
            self.net = net

        def forward(self, x):
            return torch.softmax(self.net(x), dim=1)

    warnings.filterwarnings("ignore")
    out.mkdir(parents=True, exist_ok=True)
    x = torch.zeros(1, 40, 98)
    torch.onnx.export(WithSoftmax(model).eval(), (x,), str(out / NET_FILE), dynamo=False, input_names=["logmel"],
                      output_names=["probs"], opset_version=17,
                      dynamic_axes={"logmel": {0: "batch"}, "probs": {0: "batch"}})
    sha = hashlib.sha256((out / NET_FILE).read_bytes()).hexdigest()
    meta = {"classes": classes, "network": NET_FILE, "threshold": calibration["chosen"]["threshold"],
            "parameters": int(sum(p.numel() for p in model.parameters())), "train_args": args,
            "calibration": calibration, "sha256": {NET_FILE: sha},
            "recipe": "python -m research.voice.train_bcresnet",
            "note": "trained on speech_train training-split speakers, kws_split train speakers, espeak train "
                    "voices and train noise; threshold set on speech_train validation-split speakers, kws_split "
                    "val speakers and the validation noise; the kws_split test speakers were never read"}
    (out / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")


def main(argv=None) -> int:
    import torch

    from brave_sim.voice.recognizers.bcresnet import BCRESNET_DIR

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--epochs", type=int, default=9)
    p.add_argument("--scale", type=float, default=1.5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--copies", type=int, default=3)
    p.add_argument("--target-fa", type=float, default=0.01)
    p.add_argument("--features-only", action="store_true")
    p.add_argument("--calibrate-only", action="store_true",
                   help="print the calibration of the cached run; export nothing")
    p.add_argument("--hold-dev-other", action="store_true",
                   help="the threshold also holds the development val speakers' other speech to --target-fa")
    p.add_argument("--out", type=Path, default=BCRESNET_DIR)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    feats = build_features(a.seed, a.copies)
    if a.features_only:
        return 0
    classes = classes_of()
    weights = CACHE / f"bcresnet_s{a.scale}_e{a.epochs}_seed{a.seed}_c{a.copies}.pt"
    if weights.exists():
        from research.voice._bcresnet import BCResNet
        model = BCResNet(len(classes), a.scale)
        model.load_state_dict(torch.load(weights))
        model.eval()
    else:
        model = train_net(feats, a.epochs, a.scale, a.seed, checkpoint=weights.with_suffix(".ckpt"))
        torch.save(model.state_dict(), weights)
    cal = calibrate(val_probabilities(model, feats), feats, classes, a.target_fa, a.hold_dev_other)
    print(json.dumps(cal, indent=1), flush=True)
    if a.calibrate_only:
        return 0
    export(model, a.out, classes, cal, {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(a).items()})
    print(f"wrote {a.out} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
