"""Train the `fusion` back-end on the non-test speakers only, and export it.

    python -m research.voice.train_fusion [--out research/voice/models/fusion] [--target-fa 0.02] [--only-cached]

1. Five speaker-grouped folds over the 85 train+validation speakers; one keyword-spotting net per
   fold, trained on the other folds (`_fusion_cv.py`, cached): out-of-fold network outputs.
2. pocketsphinx scores (`sphinx_scores.py`) of every one of those clips (cached).
3. The fusion classifier (`fusion.py`), cross-validated over five speaker-grouped folds; the accept
   threshold is the lowest one whose pooled out-of-fold false accepts on other speech and on
   validation noise stay <= --target-fa; then the classifier is refit on all those clips.
   `--only-cached` uses the fold nets trained so far (the shipped model: 4 of the 5 folds, the
   fifth did not fit in the time; its 17 speakers' clips are left out of the fusion's training).
4. Export: the fold nets averaged in one ONNX file, the classifier and threshold in JSON,
   with hashes. The test speakers of `kws_split.json` are never read.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.hashing import file_sha256
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from research.voice.fusion import FEATURE_NAMES, FUSION_DIR, FusionModel, LogisticModel, candidate_features
from research.voice.sphinx_scores import SphinxEvidence, SphinxScorer
from brave_sim.voice.vocabulary import DEFAULT


def sphinx_evidence(rows: dict, cache: Path) -> list[SphinxEvidence | None]:
    """pocketsphinx scores of every VAD-passed utterance, cached as JSON by clip and segment."""
    from dataclasses import asdict

    path = cache / "sphinx_evidence_v2.json"
    seen: dict[str, int] = {}
    keys = []
    for p in rows["path"]:  # clip path and segment number within the clip
        keys.append(f"{p}#{seen.get(p, 0)}")
        seen[p] = seen.get(p, 0) + 1
    stored = json.loads(path.read_text()) if path.exists() else {}
    scorer = None
    out = []
    t0 = time.perf_counter()
    for k, speech in zip(keys, rows["speech"]):
        if speech is None:
            out.append(None)
            continue
        if k not in stored:
            scorer = scorer or SphinxScorer(DEFAULT.words)
            stored[k] = asdict(scorer.score(speech))
        fields = {f: v for f, v in stored[k].items() if f not in ("phone_score", "n_phones")}
        out.append(SphinxEvidence(**fields))  # the phone loop is not used (see sphinx_scores)
    if scorer is not None:
        cache.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(stored))
        print(f"pocketsphinx scores in {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def candidate_table(rows: dict, oof: np.ndarray, evidence, classes: list[str], folds: dict[str, int]):
    """Stacked candidate rows: X, y (the candidate is the spoken word), clip index, clip fold."""
    X, y, clip, words_of = [], [], [], None
    for i, (folder, ev) in enumerate(zip(rows["folder"], evidence)):
        if ev is None or np.isnan(oof[i]).any():
            continue
        words, f = candidate_features(oof[i], classes, ev)
        words_of = words
        X.append(f)
        y.extend(float(w == folder) for w in words)
        clip.extend([i] * len(words))
    # the classifier's own folds: five speaker groups (noise by file), as many as the clips allow
    from sklearn.model_selection import GroupKFold
    groups = [s or p for s, p in zip(rows["speaker"], rows["path"])]
    fold_of_clip = np.zeros(len(groups), int)
    for k, (_, test) in enumerate(GroupKFold(n_splits=5).split(groups, groups=groups)):
        fold_of_clip[test] = k
    clip = np.asarray(clip)
    return np.concatenate(X), np.asarray(y), clip, fold_of_clip, words_of


def fit_logistic(X: np.ndarray, y: np.ndarray, C: float = 1.0) -> LogisticModel:
    from sklearn.linear_model import LogisticRegression

    mean, scale = X.mean(0), X.std(0) + 1e-9
    lr = LogisticRegression(C=C, max_iter=3000).fit((X - mean) / scale, y)
    return LogisticModel(mean, scale, lr.coef_[0], lr.intercept_[0])


def _best_rows(ranker: LogisticModel, X: np.ndarray, n_w: int):
    """Row index of each utterance's best-ranked candidate, and the ranker's probabilities."""
    p = ranker.probability(X)
    starts = np.arange(0, len(X), n_w)
    best = starts + p.reshape(-1, n_w).argmax(1)
    return best, p


def fit_classifier(X: np.ndarray, y: np.ndarray, n_w: int, C: float = 1.0, C_verify: float = 1.0) -> FusionModel:
    """Ranker on every candidate row, verifier on each utterance's best-ranked row."""
    ranker = fit_logistic(X, y, C)
    best, p = _best_rows(ranker, X, n_w)
    verifier = fit_logistic(FusionModel.verifier_features(X[best], p[best]), y[best], C_verify)
    return FusionModel(ranker, verifier, threshold=0.5, feature_names=FEATURE_NAMES)


def fused_best(model: FusionModel, X: np.ndarray, n_w: int):
    best, p = _best_rows(model.ranker, X, n_w)
    return best, model.verifier.probability(FusionModel.verifier_features(X[best], p[best]))


def decisions(best_rows: np.ndarray, best_p: np.ndarray, clip: np.ndarray, words: list[str], n_clips: int):
    """Per clip: the best word and P(right) (None / 0 where the VAD stopped the clip)."""
    best_word = [None] * n_clips
    p = np.zeros(n_clips)
    n_w = len(words)
    for r, q in zip(best_rows, best_p):
        best_word[clip[r]], p[clip[r]] = words[r % n_w], q
    return best_word, p


def figures(best_word, best_p, folders, threshold: float) -> dict:
    vocab = set(DEFAULT.words)
    folders = np.asarray(folders)
    accepted = np.array([w is not None for w in best_word]) & (best_p >= threshold)
    cmd = np.isin(folders, list(vocab))
    other = ~cmd & (folders != SILENCE)
    noise = folders == SILENCE
    right = accepted & np.array([w == f for w, f in zip(best_word, folders)])
    per_word = {w: float(right[folders == w].mean()) for w in sorted(set(folders[cmd]))}
    return {"accuracy": float(right[cmd].mean()), "fa_unknown": float(accepted[other].mean()),
            "fa_silence": float(accepted[noise].mean()), "per_word": per_word,
            "n": {"command": int(cmd.sum()), "other": int(other.sum()), "noise": int(noise.sum())}}


def pick_threshold(best_word, best_p, folders, target_fa: float) -> float:
    """Lowest threshold (0.005 steps) whose false accepts on other speech and noise stay <= target."""
    for th in np.arange(0.05, 0.995, 0.005):
        f = figures(best_word, best_p, folders, th)
        if f["fa_unknown"] <= target_fa and f["fa_silence"] <= target_fa:
            return float(round(th, 3))
    return 0.995


def cross_validate(X, y, clip, fold_of_clip, words, folders, C: float = 1.0, C_verify: float = 1.0):
    """Out-of-fold fused decisions (both regressions refit without each speaker fold)."""
    n_w = len(words)
    rows_all, p_all = [], []
    cf = fold_of_clip[clip]
    for k in np.unique(cf):
        test = np.flatnonzero(cf == k)
        train = np.flatnonzero(cf != k)
        m = fit_classifier(X[train], y[train], n_w, C, C_verify)
        best, p = fused_best(m, X[test], n_w)
        rows_all.append(test[best])
        p_all.append(p)
    return decisions(np.concatenate(rows_all), np.concatenate(p_all), clip, words, len(folders))


def kws_only(oof: np.ndarray, rows: dict, classes: list[str]):
    """The network alone (out-of-fold): top word and its softmax, for comparison."""
    best_word, best_p = [], []
    for i, s in enumerate(rows["speech"]):
        if s is None:
            best_word.append(None)
            best_p.append(0.0)
            continue
        j = int(np.argmax(oof[i]))
        c = classes[j]
        best_word.append(None if c in (UNKNOWN, SILENCE) else c)
        best_p.append(float(oof[i, j]))
    return best_word, np.asarray(best_p)


def export_network(nets, out: Path) -> str:
    import warnings

    import torch

    from brave_sim.voice.features import log_mel
    from research.voice._kws_net import KeywordEnsemble

    ensemble = KeywordEnsemble(nets).eval()
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    x = torch.from_numpy(log_mel(np.zeros((1, 16000), np.int16)))
    name = "kws_folds.onnx"
    torch.onnx.export(ensemble, (x,), str(out / name), dynamo=False, input_names=["logmel"],
                      output_names=["probs"], opset_version=17,
                      dynamic_axes={"logmel": {0: "batch"}, "probs": {0: "batch"}})
    return name


def main(argv=None) -> int:
    from brave_sim.paths import shared_data_dir
    from brave_sim.voice._audio import default_cache_dir
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.vad import SileroVAD
    from research.voice._fusion_cv import CLASSES, fold_nets, heldout_utterances, speaker_folds

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=FUSION_DIR)
    p.add_argument("--target-fa", type=float, default=0.02,
                   help="false-accept rate the threshold holds on pooled out-of-fold clips")
    p.add_argument("--C", type=float, default=1.0, help="inverse L2 strength of the ranker")
    p.add_argument("--C-verify", type=float, default=0.1, help="inverse L2 strength of the verifier")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--no-export", action="store_true", help="only print the cross-validated figures")
    p.add_argument("--only-cached", action="store_true", help="use only the fold nets trained so far")
    a = p.parse_args(argv)
    data, cache = shared_data_dir() / "speech", default_cache_dir() / "fusion"
    t0 = time.perf_counter()
    rows = heldout_utterances(data, KWS_SPLIT, SileroVAD())
    folds = speaker_folds([s for s in rows["speaker"] if s])
    nets, oof, _ = fold_nets(data, rows, folds, cache, threads=a.threads, only_cached=a.only_cached)
    used = ~np.isnan(oof).any(1)
    rows = {k: [v[i] for i in np.flatnonzero(used)] for k, v in rows.items()}
    oof = oof[used]
    evidence = sphinx_evidence(rows, cache)
    X, y, clip, fold_of_clip, words = candidate_table(rows, oof, evidence, CLASSES, folds)
    folders = rows["folder"]
    report = {}
    kw, kp = kws_only(oof, rows, CLASSES)
    th = pick_threshold(kw, kp, folders, a.target_fa)
    report["kws_fold_nets_alone"] = dict(figures(kw, kp, folders, th), threshold=th)
    bw, bp = cross_validate(X, y, clip, fold_of_clip, words, folders, a.C, a.C_verify)
    th = pick_threshold(bw, bp, folders, a.target_fa)
    report["fusion"] = dict(figures(bw, bp, folders, th), threshold=th)
    report["accuracy_at_false_accepts"] = {
        f"{t:.3f}": {name: figures(w, q, folders, pick_threshold(w, q, folders, t))["accuracy"]
                     for name, (w, q) in (("kws", (kw, kp)), ("fusion", (bw, bp)))}
        for t in (0.01, 0.015, 0.02, 0.03, 0.05)}
    report["n_fold_nets"] = len(nets)
    report["fusion_thresholds_at_false_accepts"] = {
        f"{t:.3f}": pick_threshold(bw, bp, folders, t) for t in (0.01, 0.015, 0.02, 0.03, 0.05)}
    report["vad_stopped_command_clips"] = int(sum(1 for f, s in zip(folders, rows["speech"])
                                                  if s is None and f in DEFAULT.words))
    print(json.dumps(report, indent=1))
    if a.no_export:
        return 0
    model = fit_classifier(X, y, len(words), a.C, a.C_verify)
    model.threshold = th
    a.out.mkdir(parents=True, exist_ok=True)
    net_file = export_network(nets, a.out)
    meta = {"classes": CLASSES, "network": net_file, "classifier": model.to_dict(),
            "feature_names": list(FEATURE_NAMES), "C": a.C, "C_verify": a.C_verify, "target_fa": a.target_fa,
            "cross_validated": report,
            "note": "network: mean softmax of 5 fold nets (each trained on 4/5 of the 85 train+val "
                    "speakers); classifier and threshold fitted on their out-of-fold outputs; the "
                    "test speakers of kws_split.json were never used",
            "sha256": {net_file: file_sha256(a.out / net_file)}}
    (a.out / "fusion.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"threshold {th:.3f}; wrote {a.out} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
