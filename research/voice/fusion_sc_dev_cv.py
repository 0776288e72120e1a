"""Issue 16, round 10: a verifier over `embed-sc-dev` and the kws fold nets (`fusion-sc-dev`).

    python -m research.voice.fusion_sc_dev_cv [--report FILE]          # out-of-fold table, both variants
    python -m research.voice.fusion_sc_dev_cv --export VARIANT         # + models/fusion_sc_dev/

Why: embed-sc-dev's top word is right 93 % of the time out of fold but its softmax threshold
(set by the <= 1 % rules) rejects ~8 % of command words; fusion-embed showed that the kws fold
nets' evidence tells right top words from wrong ones better than one head's softmax. This is
fusion-embed's ranker + verifier (train_fusion.fit_classifier, the same features and C values)
with embed-sc-dev in place of the `embed` head.

Every number comes from models that never heard the clip's speaker (non-test speakers only; the
29 test speakers of kws_split.json are never read):
- embed-sc-dev: its two training folds' heads (train_embed_sc, cached fits; fold k's head also
  never heard bed resp. cat) for training speakers, the shipped final head for validation speakers;
- kws: for the test folder's 85 development speakers, the one fold net that did not hear the
  speaker (4 of 5 folds have a net; the fifth fold's clips are left out); speech_train speakers
  were heard by no net, so all four nets' rows are averaged, as at run time.
Variants: `dev` fits the combiner on the development speakers' clips only (as fusion-embed did);
`dev+st` on those and every speech_train clip. Combiner cross-validated over five speaker groups.
Threshold (docs/voice.md round 10; chosen on these out-of-fold figures, before any look at the
test speakers): the lowest (0.005 steps) whose out-of-fold false accepts stay <= 1 % on (a) the
development speakers' other speech and (c) speech_train's validation speakers' bed/cat (words
the heads heard, from new speakers: the kind of other speech the test folder holds), and <= 2 %
on (b) speech_train's unheard bed/cat (the fold head never heard that word); the 756-segment
validation noise pool (d) never passes the VAD. Candidate: the variant with the higher
out-of-fold accuracy on the development speakers' command words. Other rules are tabulated.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.paths import shared_data_dir
from brave_sim.voice.dataset import SILENCE, UNKNOWN

HEAD_VARIANT = "wide_long_uw16"      # the shipped embed-sc-dev (round 9)
MAX_FA = 0.01            # other speech of words the heads heard, from new speakers (what the test folder holds)
MAX_FA_UNHEARD = 0.02    # words no head heard (speech_train's bed/cat, dropped from that fold's fit)
#: the threshold rules tabulated beside the one used: (heard-word pools, unheard-word pool; None: not held)
OTHER_RULES = ((0.01, None), (0.01, 0.01), (0.01, 0.03), (0.005, None))
VARIANTS = ("dev", "dev+st")


def log_mels(audio: list[np.ndarray]) -> np.ndarray:
    from brave_sim.voice.features import fit_to_clip, log_mel
    return np.concatenate([log_mel(np.stack([fit_to_clip(a) for a in audio[i:i + 256]]))
                           for i in range(0, len(audio), 256)])


def kws_net_probabilities(audio: list[np.ndarray], cache: Path, key: str) -> np.ndarray:
    """(n, n_nets, classes) each shipped kws fold net's softmax of each utterance (cached)."""
    from brave_sim.voice._onnx import cpu_session
    from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR, NETS_FILE

    path = cache / f"kws_nets_{key}_{len(audio)}_v1.npz"
    if path.exists():
        return np.load(path, allow_pickle=False)["p"]
    session = cpu_session(FUSION_EMBED_DIR / NETS_FILE)
    out = []
    for i in range(0, len(audio), 512):
        out.append(session.run(None, {"logmel": log_mels(audio[i:i + 512])})[0])
    p = np.concatenate(out)
    np.savez(path, p=p)
    return p


def dev_audio(dclips) -> list[np.ndarray]:
    """The development clips' VAD-trimmed audio (the whole clip where the VAD stops it), as dev_clips."""
    from brave_sim.voice._audio import read_wav
    from brave_sim.voice.vad import SileroVAD

    vad, out = SileroVAD(), []
    for c in dclips:
        x = read_wav(c.path)
        s = vad.trim(x)
        out.append(s if s is not None and len(s) > 0 else x)
    return out


def net_of_fold(kws_p: np.ndarray, fold: np.ndarray, label: np.ndarray, classes: list[str]) -> dict[int, int]:
    """Which net left out which kws fold: the net with the lowest accuracy on a fold's clips is the
    one that never heard them (the shipped ONNX holds the trained folds' nets, in fold order)."""
    acc = np.array([[np.mean(kws_p[fold == k, j].argmax(1) == label[fold == k]) for j in range(kws_p.shape[1])]
                    for k in range(int(fold.max()) + 1)])
    mapping = {}
    for j in range(kws_p.shape[1]):
        k = int(np.argmin(acc[:, j]))
        mapping[k] = j
    if len(mapping) != kws_p.shape[1]:
        raise SystemExit(f"cannot tell which fold each net left out: accuracy table {acc.round(3).tolist()}")
    return mapping, acc


def build_pool(a, log):
    """Per scored clip: embed-sc-dev probabilities, kws rows, labels and what pool it belongs to."""
    from research.voice._fusion_cv import CLASSES as KWS_CLASSES
    from research.voice._fusion_cv import speaker_folds
    from research.voice.dev_clips import AUG_SPLIT, dev_features
    from research.voice.sc_features import DEFAULT_CACHE, load_features, one_clip_embeddings, trimmed_audio
    from research.voice.train_embed import CLASSES, SPLIT_PATH
    from research.voice.train_embed_sc import espeak_rows, out_of_fold_probabilities
    from brave_sim.voice.dataset import load_split

    assert list(KWS_CLASSES) == list(CLASSES)
    cache = DEFAULT_CACHE
    one = a.heads == "one-clip"      # heads fitted on one-clip rows (train_embed_sc --one-clip), never exported
    ex, ey = espeak_rows(1, 30, 2, cache, 0, one)
    x, clips, passed = load_features(a.data, cache, 1, 2)
    n_st = len(clips)
    dx, dclips, dpassed = dev_features(shared_data_dir() / "speech", SPLIT_PATH, cache, 3, 0, one)
    x, clips, passed = np.concatenate([x, dx], 1), clips + dclips, np.concatenate([passed, dpassed])
    y = np.array([CLASSES.index(c.label) for c in clips])
    split = np.array([c.split for c in clips])
    scored = np.flatnonzero(split != AUG_SPLIT)
    is_dev = np.arange(len(clips)) >= n_st
    dev_rows = scored[is_dev[scored]]
    st_audio = trimmed_audio(a.data, cache, n_st)
    d_audio = dev_audio([clips[i] for i in dev_rows])
    if a.embedding == "single":        # the scored rows as the back-end embeds them; fits stay as cached
        x = x.copy()
        x[0, :n_st] = one_clip_embeddings(st_audio, cache, "st")
        x[0, dev_rows] = one_clip_embeddings(d_audio, cache, "dev")
        log("scored rows re-embedded one clip at a time")
    log(f"rows {x.shape}; embed-sc-dev out of fold (cached fits)")
    oof, unheard, pv, _ = out_of_fold_probabilities(HEAD_VARIANT, x, y, clips, passed, ex, ey, 2, 0, log,
                                                    cache / "one_clip" if one else cache, must_be_cached=True)
    emb = oof.copy()
    emb[split == "validation"] = pv
    # kws evidence
    kst = kws_net_probabilities(st_audio, cache, "st")
    log(f"kws nets on speech_train: {kst.shape}")
    kdev = kws_net_probabilities(d_audio, cache, "dev")
    log(f"kws nets on the development clips: {kdev.shape}")
    kspl = load_split(SPLIT_PATH)["speakers"]
    folds = speaker_folds(list(kspl["train"]) + list(kspl["val"]))
    dfold = np.array([folds[clips[i].speaker] for i in dev_rows])
    mapping, acc = net_of_fold(kdev, dfold, y[dev_rows], CLASSES)
    log(f"kws fold -> net {mapping}; accuracy[fold][net] {acc.round(3).tolist()}")
    rows = []
    for i in scored:
        c = clips[i]
        if is_dev[i]:
            r = int(np.searchsorted(dev_rows, i))
            k = folds[c.speaker]
            if k not in mapping:
                continue                      # every net heard this speaker
            kws = kdev[r, mapping[k]][None]
        else:
            kws = kst[i]
        rows.append({"i": int(i), "path": str(c.path), "dev": bool(is_dev[i]), "split": c.split, "speaker": c.speaker,
                     "word": c.word, "folder": c.label if c.label != UNKNOWN else f"other:{c.word}",
                     "passed": bool(passed[i]), "unheard": bool(unheard[i]), "emb": emb[i], "kws": kws})
    return rows, CLASSES, {"kws_fold_to_net": mapping, "kws_accuracy_fold_by_net": acc.round(4).tolist()}


def tables(rows, classes):
    from brave_sim.voice.recognizers.fusion_embed import candidate_features

    X, clip, words = [], [], None
    for n, r in enumerate(rows):
        if not r["passed"]:
            continue
        words, f = candidate_features(r["emb"], r["kws"], classes)
        X.append(f)
        clip.extend([n] * len(words))
    X, clip = np.concatenate(X), np.asarray(clip)
    folders = [r["folder"] for r in rows]
    y = np.array([float(words[k % len(words)] == folders[clip[k]]) for k in range(len(X))])
    return X, y, clip, words


def group_folds(rows, n_folds: int = 5) -> np.ndarray:
    from sklearn.model_selection import GroupKFold

    groups = [r["speaker"] for r in rows]
    out = np.zeros(len(rows), int)
    for k, (_, test) in enumerate(GroupKFold(n_splits=n_folds).split(groups, groups=groups)):
        out[test] = k
    return out


def combiner_out_of_fold(X, y, clip, words, rows, fit_mask, C, C_verify):
    """Best word and P(right) per clip: clips in fit_mask scored by combiners that never saw their
    speaker group; other clips by the combiner fitted on all of fit_mask."""
    from research.voice.train_fusion import decisions, fit_classifier, fused_best

    n_w = len(words)
    fold = group_folds(rows)
    in_fit = fit_mask[clip]
    best_rows, best_p = [], []
    for k in range(5):
        train = np.flatnonzero(in_fit & (fold[clip] != k))
        test = np.flatnonzero(in_fit & (fold[clip] == k))
        m = fit_classifier(X[train], y[train], n_w, C, C_verify)
        b, p = fused_best(m, X[test], n_w)
        best_rows.append(test[b])
        best_p.append(p)
    rest = np.flatnonzero(~in_fit)
    if len(rest):
        m = fit_classifier(X[in_fit], y[in_fit], n_w, C, C_verify)
        b, p = fused_best(m, X[rest], n_w)
        best_rows.append(rest[b])
        best_p.append(p)
    return decisions(np.concatenate(best_rows), np.concatenate(best_p), clip, words, len(rows))


def alone(rows, classes):
    """embed-sc-dev alone (top word, softmax threshold) on the same clips, for comparison."""
    out_w, out_p = [], []
    for r in rows:
        j = int(np.argmax(r["emb"]))
        ok = r["passed"] and classes[j] not in (UNKNOWN, SILENCE)
        out_w.append(classes[j] if ok else None)
        out_p.append(float(r["emb"][j]) if ok else 0.0)
    return out_w, np.asarray(out_p)


def pools(rows) -> dict[str, np.ndarray]:
    dev = np.array([r["dev"] for r in rows])
    other = np.array([r["folder"].startswith("other:") for r in rows])
    st_val = np.array([r["split"] == "validation" for r in rows]) & ~dev
    unheard = np.array([r["unheard"] for r in rows])
    return {"dev_other": dev & other, "st_unheard": unheard & ~dev, "st_val_other": st_val & other,
            "dev_command": dev & ~other, "dev_val_command": dev & ~other & np.array([r["split"] == "validation"
                                                                                    for r in rows]),
            "st_command": ~dev & ~other, "st_val_command": st_val & ~other}


def rates(best_word, best_p, rows, th, pool_masks) -> dict:
    acc = np.array([w is not None for w in best_word]) & (np.asarray(best_p) >= th)
    right = acc & np.array([w == r["folder"] for w, r in zip(best_word, rows)])
    out = {}
    for name, m in pool_masks.items():
        if not m.any():
            continue
        out[name] = {"n": int(m.sum()), ("right" if "command" in name else "fa"):
                     round(float((right if "command" in name else acc)[m].mean()), 4)}
    return out


def pick(best_word, best_p, rows, pool_masks, steps, max_fa=MAX_FA, max_fa_unheard=MAX_FA_UNHEARD) -> float:
    """Lowest threshold with false accepts <= max_fa on the heard-word pools and <= max_fa_unheard
    (None: not held) on the unheard-word pool."""
    named = np.array([w is not None for w in best_word])
    for th in steps:
        a = named & (np.asarray(best_p) >= th)
        if all(a[pool_masks[k]].mean() <= max_fa for k in ("dev_other", "st_val_other")) and (
                max_fa_unheard is None or a[pool_masks["st_unheard"]].mean() <= max_fa_unheard):
            return float(round(th, 3))
    return float(steps[-1])


def main(argv=None) -> int:
    from research.voice.noise_pool import make_segments  # noqa: F401  (the pool's VAD result is cached)
    from research.voice.sc_features import DEFAULT_CACHE
    from research.voice.train_embed_sc import noise_pool_rows

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech_train")
    p.add_argument("--C", type=float, default=1.0)
    p.add_argument("--C-verify", type=float, default=0.1)
    p.add_argument("--report", type=Path, default=None)
    p.add_argument("--embedding", choices=("single", "cached"), default="single",
                   help="score the clips' embeddings made one clip at a time (run time) or the batched caches")
    p.add_argument("--heads", choices=("batched", "one-clip"), default="batched",
                   help="embed-sc-dev's cached fits: the shipped recipe's (batched rows) or refitted on one-clip rows "
                        "(train_embed_sc --with-dev 3 --one-clip; out-of-fold figures only, no export)")
    p.add_argument("--export", default=None, choices=VARIANTS)
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    t0 = time.perf_counter()

    def log(msg):
        print(f"[{time.perf_counter() - t0:5.0f} s] {msg}", flush=True)

    rows, classes, info = build_pool(a, log)
    _, npassed = noise_pool_rows(DEFAULT_CACHE)
    masks = pools(rows)
    X, y, clip, words = tables(rows, classes)
    log(f"pool: {len(rows)} clips, {len(X)} candidate rows; " +
        ", ".join(f"{k} {int(m.sum())}" for k, m in masks.items()))
    report = {"info": info, "noise_pool": {"n": int(len(npassed)), "passed_vad": int(npassed.sum()),
                                           "note": "segments the VAD stops are rejected by every back-end"},
              "n": {k: int(m.sum()) for k, m in masks.items()}, "variants": {}}
    steps = np.arange(0.05, 0.995, 0.005)
    dev = np.array([r["dev"] for r in rows])
    results = {}
    for name in VARIANTS:
        fit_mask = dev if name == "dev" else np.ones(len(rows), bool)
        bw, bp = combiner_out_of_fold(X, y, clip, words, rows, fit_mask, a.C, a.C_verify)
        th = pick(bw, bp, rows, masks, steps)
        curve = {f"{t:.2f}": rates(bw, bp, rows, t, {k: masks[k] for k in ("dev_command", "dev_other",
                                                                            "st_unheard")})
                 for t in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)}
        top = np.mean([w == r["folder"] for w, r, m in zip(bw, rows, masks["dev_command"]) if m])
        other = {f"heard<={h}, unheard<={u}": (lambda t: {"threshold": t, **rates(bw, bp, rows, t, masks)})(
            pick(bw, bp, rows, masks, steps, h, u)) for h, u in OTHER_RULES}
        report["variants"][name] = {"threshold": th, "at_threshold": rates(bw, bp, rows, th, masks),
                                    "dev_top_word_right": round(float(top), 4), "curve": curve,
                                    "other_threshold_rules": other}
        results[name] = (th, bw, bp)
        log(f"{name}: threshold {th}: {json.dumps(report['variants'][name]['at_threshold'])}")
    aw, ap = alone(rows, classes)
    th_alone = pick(aw, ap, rows, masks, np.round(np.arange(0.30, 0.995, 0.01), 2))
    report["embed_sc_dev_alone"] = {"threshold_by_this_rule": th_alone,
                                    "at_threshold": rates(aw, ap, rows, th_alone, masks),
                                    "at_shipped_0.64": rates(aw, ap, rows, 0.64, masks)}
    log(f"embed-sc-dev alone: threshold {th_alone}: {json.dumps(report['embed_sc_dev_alone']['at_threshold'])}")
    cand = max(VARIANTS, key=lambda v: report["variants"][v]["at_threshold"]["dev_command"]["right"])
    report["candidate"] = cand
    log(f"candidate by the rule: {cand}")
    if a.report:
        a.report.parent.mkdir(parents=True, exist_ok=True)
        a.report.write_text(json.dumps(report, indent=1) + "\n")
    if a.export and a.heads != "batched":
        raise SystemExit("--export goes with the shipped head's fits (--heads batched)")
    if a.export:
        from research.voice.train_fusion import fit_classifier
        fit_mask = dev if a.export == "dev" else np.ones(len(rows), bool)
        model = fit_classifier(X[fit_mask[clip]], y[fit_mask[clip]], len(words), a.C, a.C_verify)
        model.threshold = report["variants"][a.export]["threshold"]
        refs = reference_decisions(model, X, clip, words, rows, a.data)
        out = export(a.out, model, report, a.export, classes, a.C, a.C_verify, refs)
        log(f"wrote {out}")
    return 0


def reference_decisions(model, X, clip, words, rows, data: Path, per_kind: int = 3) -> list[dict]:
    """The exported classifier's decisions on a few speech_train validation clips (heard by no
    part of the back-end; scored exactly as at run time: final head, the four nets averaged), far
    from the threshold, so a test can check the back-end decides as this pipeline did."""
    refs, taken = [], {}
    for n, r in enumerate(rows):
        if r["dev"] or r["split"] != "validation" or not r["passed"]:
            continue
        j, p = model.best(X[clip == n])
        if abs(p - model.threshold) < 0.03:
            continue
        kind = "other" if r["folder"].startswith("other:") else (
            "rejected command" if p < model.threshold else r["folder"])
        if taken.get(kind, 0) >= per_kind or kind not in ("yes", "stop", "left", "up", "other", "rejected command"):
            continue
        taken[kind] = taken.get(kind, 0) + 1
        refs.append({"path": str(Path(r["path"]).relative_to(data)), "best_word": words[j], "p": round(p, 4),
                     "heard": words[j] if p >= model.threshold else None})
    return refs


def export(out: Path | None, model, report: dict, variant: str, classes, C, C_verify, refs) -> Path:
    from brave_sim.hashing import file_sha256
    from brave_sim.voice.recognizers.embed_head import WEIGHTS_FILE
    from research.voice.backends import EMBED_SC_DEV_DIR
    from brave_sim.voice.recognizers.fusion_embed import FEATURE_NAMES, FUSION_EMBED_DIR, NETS_FILE
    from research.voice.fusion_sc_dev import FUSION_SC_DEV_DIR, META_FILE, NETS_PATH

    out = out or FUSION_SC_DEV_DIR
    out.mkdir(parents=True, exist_ok=True)
    model.feature_names = FEATURE_NAMES
    meta = {"classes": classes, "network": NETS_PATH, "classifier": model.to_dict(), "C": C, "C_verify": C_verify,
            "variant": variant, "cross_validated": report, "reference_decisions": refs,
            "reference_data": "../shared/data/speech_train (paths relative to it)",
            "note": "embed evidence: the shipped models/embed_sc_dev head; kws evidence: fusion-embed's 4 fold nets, "
                    "feature rows averaged at run time; classifier and threshold fitted on out-of-fold outputs of "
                    "non-test speakers only (research/voice/fusion_sc_dev_cv.py); the 29 test speakers of "
                    "kws_split.json were never read",
            "sha256": {NETS_PATH: file_sha256(FUSION_EMBED_DIR / NETS_FILE),
                       "embed_head": file_sha256(EMBED_SC_DEV_DIR / WEIGHTS_FILE)}}
    (out / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")
    (out / META_FILE).chmod(0o644)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
