"""Train the `embed-sc` head on speech_train's training speakers; threshold out of fold; export.

    python -m research.voice.sc_features --copy K --shard S --shards 2   # first: the cached embeddings
    python -m research.voice.train_embed_sc [--copies 3] [--variants base ...] [--export base]
    python -m research.voice.dev_clips --aug 3          # round 9 (embed-sc-dev): the test folder's
    python -m research.voice.train_embed_sc --with-dev 3 --variants wide_long_uw16 \
        --export wide_long_uw16 --out research/voice/models/embed_sc_dev   # non-test speakers too

The head is train_embed's (an MLP over Google's speech embedding, 18 words + `_unknown_` +
`_silence_`), fitted on the Speech Commands TRAINING speakers of speech_train (sc_clips: 8 real
command words; bed and cat as real speech that is no command; the reserved enrolment words never
read), espeak-ng renders by the train voice variants (the 18 words; other words minus the
reserved ones, as `_unknown_`) and noise alone from the train noise files (`_silence_`).

The threshold is chosen on non-test speakers only, by a rule fixed before any test look:
- out of fold: two speaker-grouped folds of the training speakers; the head of fold k is fitted
  on the other fold WITHOUT one of the two real negative words (bed in fold 0, cat in fold 1),
  so the held-out speakers' clips of that word stand for a word the head never heard (the test
  folder's other speech -- on, off, ... -- are all such words);
- the validation speakers (the data set's own split), scored by the head fitted on all training
  speakers;
- the validation noise files' segment pool (noise_pool.make_segments), through VAD and head.
Threshold = the lowest (0.01 steps from 0.30) whose false accepts stay <= 1 % on the out-of-fold
unheard-word clips, on the validation speakers' other speech and on the noise pool.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.hashing import file_sha256
from brave_sim.paths import shared_data_dir
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.speech_embedding import SpeechEmbedding, fit_to_length
from brave_sim.voice.vocabulary import DEFAULT
from research.voice.dev_clips import AUG_SPLIT
from research.voice.sc_clips import NEGATIVE_WORDS, RESERVED
from research.voice.sc_features import DEFAULT_CACHE, load_features
from research.voice.train_embed import CLASSES, SPLIT_PATH, Augmenter, as_stored, fit_heads, predict, train_noise

EMBED_SC_DIR = Path(__file__).resolve().parents[2] / "brave_sim" / "voice" / "models" / "embed_sc"
SPLIT_FILE = "embed_sc_split.json"
MAX_FA = 0.01

VARIANTS = {  # name: (hidden, epochs, dropout, weight_decay, unknown_weight); batch BATCH
    "base": (256, 8, 0.5, 1e-2, 8.0),     # round 4's recipe, narrower and shorter: 20x the data, 2 busy cores
    "uw2": (256, 8, 0.5, 1e-2, 2.0),
    "small": (128, 8, 0.3, 1e-2, 8.0),
    "long": (256, 30, 0.5, 1e-2, 8.0),     # base was under-trained (softmax under 0.8 for most right words)
    "wide_long": (512, 30, 0.5, 1e-2, 8.0),
    "wide_long_uw16": (512, 30, 0.5, 1e-2, 16.0),   # round 9: other speech costs twice as much again
    "wider_long": (1024, 30, 0.5, 1e-2, 8.0),       # round 9: a wider head for the mixed data
}
BATCH = 256


def espeak_rows(copies: int, per_word: int, other_per_word: int, cache: Path, seed: int = 0,
                one_clip: bool = False):
    """(copies, m, windows, 96) espeak-ng renders by the TRAIN voice variants (kws_split.json):
    every vocabulary word, and other words (train_kws's list + pocketsphinx's garbage words,
    minus the vocabulary and the reserved words) as `_unknown_`; plus noise-alone rows. Cached."""
    from brave_sim.voice.dataset import load_split
    from brave_sim.voice.vad import SileroVAD
    from research.voice.train_embed import extra_other_words
    from research.voice.train_kws import ESPEAK_OTHER_WORDS, render_espeak

    path = cache / f"espeak_rows_c{copies}_{per_word}_{other_per_word}_s{seed}_v1{'_one' if one_clip else ''}.npz"
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return z["x"], z["y"]
    rng = np.random.default_rng(seed)
    variants = load_split(SPLIT_PATH)["espeak_variants"]["train"]
    vocab = set(DEFAULT.words)
    others = sorted((set(ESPEAK_OTHER_WORDS) | set(extra_other_words())) - vocab - RESERVED)
    rendered = render_espeak(sorted(vocab), variants, per_word, rng)
    rendered += [(UNKNOWN, x) for _, x in render_espeak(others, variants, other_per_word, rng)]
    vad = SileroVAD()
    xs = []
    for _, x in rendered:
        s = vad.trim(x)
        xs.append(x if s is None or len(s) == 0 else s)
    aug = Augmenter(train_noise(shared_data_dir() / "speech"), np.random.default_rng(seed + 5))
    n_sil = 1000
    labels = np.array([CLASSES.index(w) for w, _ in rendered] + [CLASSES.index(SILENCE)] * n_sil)
    emb = SpeechEmbedding()
    out = []
    for k in range(copies):
        clips = [fit_to_length(u) if k == 0 else aug(u) for u in xs] + [aug.silence() for _ in range(n_sil)]
        if one_clip:     # round 10: each alone, as at run time (sc_features.embed_each)
            from research.voice.sc_features import embed_each
            out.append(embed_each(clips))
        else:
            out.append(np.concatenate([emb.embed(np.stack(clips[i:i + 512])) for i in range(0, len(clips), 512)]))
    x = np.stack(out).astype(np.float16)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x, y=labels)
    return x, labels


def noise_pool_rows(cache: Path):
    """The validation noise files' segment pool through the VAD: (embeddings of passed, passed)."""
    from brave_sim.voice.vad import SileroVAD
    from research.voice.noise_pool import make_segments, val_noise_files

    path = cache / "noise_pool_v1.npz"
    if path.exists():
        z = np.load(path, allow_pickle=False)
        return z["x"], z["passed"]
    seg = make_segments({0: val_noise_files(shared_data_dir() / "speech")})
    vad, emb = SileroVAD(), SpeechEmbedding()
    kept, passed = [], []
    for a in seg["audio"]:
        s = vad.trim(a)
        passed.append(s is not None and len(s) > 0)
        if passed[-1]:
            kept.append(fit_to_length(s))
    x = emb.embed(np.stack(kept)) if kept else np.zeros((0, 9, 96), np.float32)
    np.savez(path, x=x, passed=np.array(passed))
    return x, np.array(passed)


def accepted_word(proba: np.ndarray, passed: np.ndarray, threshold: float) -> np.ndarray:
    """The index of the accepted class per row, -1 where rejected (VAD stop, non-word top, unsure)."""
    words = [CLASSES.index(w) for w in DEFAULT.words]
    top, conf = proba.argmax(1), proba.max(1)
    ok = passed & np.isin(top, words) & (conf >= threshold)
    return np.where(ok, top, -1)


def figures(proba, passed, labels, words_spoken, threshold: float) -> dict:
    """Accuracy on command clips, false accepts on other speech (per word) at a threshold."""
    got = accepted_word(proba, passed, threshold)
    cmd = labels != CLASSES.index(UNKNOWN)
    out = {"threshold": threshold, "accuracy": float((got[cmd] == labels[cmd]).mean()) if cmd.any() else None,
           "n_command": int(cmd.sum())}
    for w in sorted(set(words_spoken[~cmd])):
        rows = words_spoken == w
        out[f"fa_{w}"] = float((got[rows] >= 0).mean())
    out["fa_other"] = float((got[~cmd] >= 0).mean()) if (~cmd).any() else None
    out["per_word"] = {CLASSES[c]: float((got[labels == c] == c).mean()) for c in sorted(set(labels[cmd]))}
    return out


def pick_threshold(pools: list[tuple[np.ndarray, np.ndarray]], max_fa: float = MAX_FA) -> float:
    """Lowest threshold (0.01 steps from 0.30) with false accepts <= max_fa in every pool of
    (probabilities, passed) rows that are all no command."""
    for th in np.round(np.arange(0.30, 0.995, 0.01), 2):
        if all((accepted_word(p, ok, th) >= 0).mean() <= max_fa for p, ok in pools if len(ok)):
            return float(th)
    return 0.99


def _full(proba_passed: np.ndarray, passed: np.ndarray) -> np.ndarray:
    full = np.zeros((len(passed), len(CLASSES)), np.float32)
    full[:, CLASSES.index(SILENCE)] = 1.0
    full[passed] = proba_passed
    return full


def _fit(name, piece: str, xs, ys, seed: int, fit_cache: Path | None, must_be_cached: bool = False):
    """fit_heads with the variant's settings; with fit_cache, each piece (a fold, or the final
    head) is kept as npz, so the pieces can be fitted by separate processes at once."""
    hidden, epochs, dropout, wd, uw = VARIANTS[name]
    path = fit_cache / f"fit_{name}_{piece}_{len(ys)}_s{seed}.npz" if fit_cache else None
    if path is not None and path.exists():
        z = dict(np.load(path, allow_pickle=False))
        return z.pop("mean"), z.pop("std"), [z]
    if must_be_cached:
        raise SystemExit(f"no cached fit {path}; run train_embed_sc first")
    mean, std, members = fit_heads(xs, ys, "mlp", hidden, epochs, 1, seed, dropout, wd, unknown_weight=uw,
                                   batch=BATCH)
    members = [as_stored(m) for m in members]
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, mean=mean, std=std, **members[0])
    return mean, std, members


def training_folds(clips, folds: int, seed: int) -> np.ndarray:
    """Each row's speaker-grouped fold over the training speakers (-1: a validation speaker)."""
    split = np.array([c.split for c in clips])
    speaker = np.array([c.speaker for c in clips])
    ids = sorted(set(speaker[split == "training"]))
    fold_of = {s: i % folds for i, s in enumerate(np.random.default_rng(seed).permutation(ids))}
    return np.array([fold_of.get(s, -1) for s in speaker])


def out_of_fold_probabilities(name, x, y, clips, passed, ex, ey, folds: int, seed: int, log,
                              fit_cache: Path | None = None, must_be_cached: bool = False):
    """(out-of-fold probabilities of the training rows, their unheard-word mask, the final head's
    probabilities of the validation rows, the final head): fold k's head never hears fold k's
    speakers nor NEGATIVE_WORDS[k]; VAD-stopped rows are all `_silence_`. must_be_cached: use
    fit_cache's heads only (a SystemExit instead of fitting on rows the caller changed)."""
    split = np.array([c.split for c in clips])
    word = np.array([c.word for c in clips])
    tr = np.flatnonzero(split == "training")
    fit_rows = np.flatnonzero((split == "training") | (split == AUG_SPLIT))
    fold = training_folds(clips, folds, seed)
    oof = np.zeros((len(clips), len(CLASSES)), np.float32)
    unheard = np.zeros(len(clips), bool)
    for k in range(folds):
        drop = NEGATIVE_WORDS[k % len(NEGATIVE_WORDS)]
        fit = fit_rows[(fold[fit_rows] != k) & (word[fit_rows] != drop)]
        t0 = time.perf_counter()
        mean, std, members = _fit(name, str(k), np.concatenate([x[:, fit], ex], 1), np.concatenate([y[fit], ey]),
                                  seed, fit_cache, must_be_cached)
        rows = tr[fold[tr] == k]
        oof[rows] = predict(mean, std, members, "mlp", x[0, rows])
        unheard[rows[word[rows] == drop]] = True
        log(f"  {name} fold {k} (no {drop}): {len(fit)} real rows ({time.perf_counter() - t0:.0f} s)")
    oof[~passed] = 0.0                       # the VAD stopped it: rejected
    oof[~passed, CLASSES.index(SILENCE)] = 1.0
    mean, std, members = _fit(name, "final", np.concatenate([x[:, fit_rows], ex], 1),
                              np.concatenate([y[fit_rows], ey]), seed, fit_cache, must_be_cached)
    va = np.flatnonzero(split == "validation")
    pv = predict(mean, std, members, "mlp", x[0, va])
    pv[~passed[va]] = 0.0
    pv[~passed[va], CLASSES.index(SILENCE)] = 1.0
    return oof, unheard, pv, (mean, std, members)


def run_variant(name, x, y, clips, passed, ex, ey, nx, npassed, folds: int, seed: int, log,
                fit_cache: Path | None = None, only_fit: str | None = None, dev: np.ndarray | None = None) -> dict:
    """Out-of-fold and validation figures of one head recipe, its threshold and its final head.
    only_fit ("0", "1", ... or "final"): fit that piece into fit_cache and return None.
    dev (a mask over clips, round 9): rows from the test folder's non-test speakers (dev_clips);
    their other speech, scored out of fold / on validation, is one more pool for the threshold.
    Rows of split AUG_SPLIT are fitted on (in their speaker's fold) but never scored."""
    split = np.array([c.split for c in clips])
    word = np.array([c.word for c in clips])
    tr = np.flatnonzero(split == "training")
    dev = np.zeros(len(clips), bool) if dev is None else np.asarray(dev, bool)
    if only_fit is not None:
        fold = training_folds(clips, folds, seed)
        fit_rows = np.flatnonzero((split == "training") | (split == AUG_SPLIT))
        k = None if only_fit == "final" else int(only_fit)
        fit = fit_rows if k is None else fit_rows[(fold[fit_rows] != k)
                                                  & (word[fit_rows] != NEGATIVE_WORDS[k % len(NEGATIVE_WORDS)])]
        _fit(name, only_fit, np.concatenate([x[:, fit], ex], 1), np.concatenate([y[fit], ey]), seed, fit_cache)
        return None
    oof, unheard, pv, (mean, std, members) = out_of_fold_probabilities(name, x, y, clips, passed, ex, ey, folds,
                                                                        seed, log, fit_cache)
    va = np.flatnonzero(split == "validation")
    pn = _full(predict(mean, std, members, "mlp", nx) if len(nx) else np.zeros((0, len(CLASSES))), npassed)
    neg = y == CLASSES.index(UNKNOWN)
    pools = [(oof[unheard], passed[unheard]), (pv[neg[va]], passed[va][neg[va]]), (pn, npassed)]
    in_tr = np.isin(np.arange(len(clips)), tr)
    dev_other = in_tr & dev & neg & ~unheard      # on/off/... of development speakers no fold head heard
    if dev_other.any():
        pools.append((oof[dev_other], passed[dev_other]))
    th = pick_threshold(pools)
    seen_neg = in_tr & neg & ~unheard
    res = {"variant": name, "config": dict(zip(("hidden", "epochs", "dropout", "weight_decay", "unknown_weight"),
                                               VARIANTS[name])), "threshold": th,
           "out_of_fold": figures(oof[tr], passed[tr], y[tr], word[tr], th),
           "out_of_fold_unheard_word_fa": float((accepted_word(oof[unheard], passed[unheard], th) >= 0).mean()),
           "out_of_fold_heard_word_fa": float((accepted_word(oof[seen_neg], passed[seen_neg], th) >= 0).mean()),
           "validation": figures(pv, passed[va], y[va], word[va], th),
           "noise_pool_fa": float((accepted_word(pn, npassed, th) >= 0).mean()),
           "noise_pool_passed_vad": int(npassed.sum()), "noise_pool_n": int(len(npassed)),
           "out_of_fold_argmax_accuracy": float((oof[tr].argmax(1) == y[tr])[y[tr] != CLASSES.index(UNKNOWN)].mean()),
           "n": {"training_clips": int(len(tr)), "validation_clips": int(len(va)),
                 "unheard_word_clips": int(unheard.sum()), "espeak_and_noise_rows": int(ex.shape[1])}}
    trade = {}
    for t in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
        f = figures(oof[tr], passed[tr], y[tr], word[tr], t)
        trade[f"{t:.2f}"] = {"accuracy": f["accuracy"],
                             "fa_unheard": float((accepted_word(oof[unheard], passed[unheard], t) >= 0).mean())}
    res["out_of_fold_tradeoff"] = trade
    if dev.any():
        dtr, dva = tr[dev[tr]], va[dev[va]]
        res["dev_out_of_fold"] = figures(oof[dtr], passed[dtr], y[dtr], word[dtr], th)
        res["dev_validation"] = figures(pv[dev[va]], passed[dva], y[dva], word[dva], th)
        res["n"]["dev_training_clips"], res["n"]["dev_validation_clips"] = int(len(dtr)), int(len(dva))
        res["n"]["dev_augmented_rows"] = int((split == AUG_SPLIT).sum())
        for t, row in trade.items():
            f = figures(oof[dtr], passed[dtr], y[dtr], word[dtr], float(t))
            row["dev_accuracy"], row["dev_fa_other"] = f["accuracy"], f["fa_other"]
    return res, (mean, std, members)


DEV_ABOUT = ("; round 9: also the test folder's kws_split.json train speakers (fitted on) and val speakers "
             "(tuned on), never one of its 29 test speakers")


def export(out: Path, mean, std, members, result: dict, clips, with_dev: bool = False) -> None:
    from safetensors.numpy import save_file

    from brave_sim.voice.recognizers.embed_head import META_FILE, WEIGHTS_FILE
    from brave_sim.voice.speech_embedding import UTTERANCE_SAMPLES

    out.mkdir(parents=True, exist_ok=True)
    state = {"mean": mean.astype(np.float32), "std": std.astype(np.float32)}
    for k, m in enumerate(members):
        state.update({f"h{k}.{n}": np.ascontiguousarray(v, np.float16) for n, v in m.items()})
    save_file(state, str(out / WEIGHTS_FILE))
    speakers = {s: sorted({c.speaker for c in clips if c.split == s}) for s in ("training", "validation")}
    split = {"about": "speech_train speakers (none is in the test folder): the head was fitted on 'train', "
                      "its threshold chosen on 'val' and out of fold on 'train'; noise: the test folder's "
                      "_silence_ files by dataset.noise_part (seed 0): train part learned from, val part tuned on"
                      + (DEV_ABOUT if with_dev else ""),
             "seed": 0, "speakers": {"train": speakers["training"], "val": speakers["validation"]}}
    (out / SPLIT_FILE).write_text(json.dumps(split) + "\n")
    meta = {"classes": CLASSES, "kind": "mlp", "n_heads": len(members), "threshold": result["threshold"],
            "utterance_samples": UTTERANCE_SAMPLES,
            "embedding": "google/speech_embedding/1 via openwakeword==0.5.1 resources/models/"
                         "{melspectrogram,embedding_model}.onnx",
            "data": "speech_train (Speech Commands training/validation speakers); reserved enrolment words "
                    f"never read: {sorted(RESERVED)}" + (DEV_ABOUT if with_dev else ""), "split_file": SPLIT_FILE,
            "figures": result, "recipe": "python -m research.voice.train_embed_sc" + (" --with-dev" if with_dev else ""),
            "sha256": {WEIGHTS_FILE: file_sha256(out / WEIGHTS_FILE), SPLIT_FILE: file_sha256(out / SPLIT_FILE)}}
    (out / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")
    for name in (WEIGHTS_FILE, META_FILE, SPLIT_FILE):
        (out / name).chmod(0o644)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech_train")
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    p.add_argument("--copies", type=int, default=1, help="copies of the cached features (0 = clean, 1.. augmented)")
    p.add_argument("--shards", type=int, default=2)
    p.add_argument("--folds", type=int, default=2)
    p.add_argument("--espeak-per-word", type=int, default=30)
    p.add_argument("--other-per-word", type=int, default=2)
    p.add_argument("--espeak-only", action="store_true", help="only cache the espeak-ng, noise and noise-pool rows")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--variants", nargs="+", default=["base"], choices=sorted(VARIANTS))
    p.add_argument("--export", default=None, choices=sorted(VARIANTS), help="write this variant to --out")
    p.add_argument("--out", type=Path, default=EMBED_SC_DIR)
    p.add_argument("--only-fit", default=None, help="fit one piece (a fold number or 'final') into the cache, then stop")
    p.add_argument("--report", type=Path, default=None, help="write every variant's figures (JSON) here")
    p.add_argument("--one-clip", action="store_true",
                   help="round 10: every row embedded alone, as at run time; fits kept under CACHE/one_clip")
    p.add_argument("--with-dev", type=int, default=None, metavar="N",
                   help="round 9: add the test folder's non-test speakers (dev_clips) with N augmented copies")
    a = p.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    t0 = time.perf_counter()

    def log(msg):
        print(f"[{time.perf_counter() - t0:5.0f} s] {msg}", flush=True)

    ex, ey = espeak_rows(a.copies, a.espeak_per_word, a.other_per_word, a.cache, a.seed, a.one_clip)
    nx, npassed = noise_pool_rows(a.cache)
    if a.espeak_only:
        log(f"espeak+noise rows {ex.shape}, noise pool {int(npassed.sum())}/{len(npassed)} passed the VAD")
        return 0
    x, clips, passed = load_features(a.data, a.cache, a.copies, a.shards)
    fit_cache = a.cache
    if a.one_clip:
        from research.voice.sc_features import one_clip_embeddings, trimmed_audio
        if a.copies != 1:
            raise SystemExit("--one-clip re-embeds the clean copy only: use --copies 1")
        x = one_clip_embeddings(trimmed_audio(a.data, a.cache, len(clips), a.shards), a.cache, "st")[None]
        fit_cache = a.cache / "one_clip"
    dev = np.zeros(len(clips), bool)
    if a.with_dev is not None:
        from research.voice.dev_clips import dev_features
        if a.copies != 1:
            raise SystemExit("--with-dev needs --copies 1 (the development rows carry their own augmented copies)")
        dx, dclips, dpassed = dev_features(shared_data_dir() / "speech", SPLIT_PATH, a.cache, a.with_dev, a.seed,
                                           a.one_clip)
        x, clips, passed = np.concatenate([x, dx], 1), clips + dclips, np.concatenate([passed, dpassed])
        dev = np.concatenate([dev, np.ones(len(dclips), bool)])
    y = np.array([CLASSES.index(c.label) for c in clips])
    log(f"features: real {x.shape}, espeak+noise {ex.shape}, noise pool {int(npassed.sum())}/{len(npassed)} passed")
    results = []
    for name in a.variants:
        if a.only_fit is not None:
            run_variant(name, x, y, clips, passed, ex, ey, nx, npassed, a.folds, a.seed, log, fit_cache, a.only_fit,
                        dev=dev)
            log(f"{name}: fitted piece {a.only_fit}")
            continue
        res, head = run_variant(name, x, y, clips, passed, ex, ey, nx, npassed, a.folds, a.seed, log, fit_cache,
                                dev=dev)
        results.append(res)
        o, v = res["out_of_fold"], res["validation"]
        log(f"{name}: threshold {res['threshold']:.2f}; out of fold {o['accuracy']:.1%} right, "
            f"unheard-word FA {res['out_of_fold_unheard_word_fa']:.1%}, heard {res['out_of_fold_heard_word_fa']:.1%}; "
            f"validation {v['accuracy']:.1%} right, FA {v['fa_other']:.1%}; noise pool {res['noise_pool_fa']:.1%}; "
            f"argmax {res['out_of_fold_argmax_accuracy']:.1%}")
        if dev.any():
            d, dv = res["dev_out_of_fold"], res["dev_validation"]
            log(f"  dev speakers: out of fold {d['accuracy']:.1%} right, FA {d['fa_other']:.1%} "
                f"(off {d.get('fa_off', 0):.1%}, on {d.get('fa_on', 0):.1%}); validation {dv['accuracy']:.1%}, "
                f"FA {dv['fa_other']:.1%}")
        if name == a.export:
            export(a.out, *head, res, clips, with_dev=a.with_dev is not None)
            log(f"wrote {a.out}")
    if a.report:
        a.report.parent.mkdir(parents=True, exist_ok=True)
        a.report.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
