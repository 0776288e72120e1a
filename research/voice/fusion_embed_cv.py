"""Does fusing the `embed` head with the kws fold nets and pocketsphinx beat `embed` alone?

    python -m research.voice.fusion_embed_cv [--threads 1]            # the out-of-fold table
    python -m research.voice.fusion_embed_cv --export [--out DIR]     # + build the `fusion-embed` back-end

Decided on out-of-fold outputs of the 85 train+validation speakers only (test speakers never
read): every source of evidence comes from models that did not hear the clip's speaker, on the
same five speaker-grouped folds (`_fusion_cv.speaker_folds`): `embed` fold heads
(`_embed_cv.py`), the cached kws fold nets (4 of 5 folds trained) and pocketsphinx's scores
(cached). The fused classifier is train_fusion's logistic ranker + verifier (weights shared by
all words, plain numbers), cross-validated over speaker groups; each variant's threshold is the
lowest whose pooled out-of-fold false accepts on other speech and validation noise stay <= the
target. Prints the trade-off table (accuracy at 1 / 2 / 3 % false accepts) as JSON.

`--export` refits the embed+kws classifier on all those clips, keeps the CV threshold for
<= --target-fa, and writes models/fusion_embed/: the four fold nets in one ONNX file (each net's
softmax, not their mean: see fusion_embed.py) and fusion_embed.json (classifier, threshold,
hashes, the cross-validated table).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.vocabulary import DEFAULT

def top_word_rule(proba: np.ndarray, passed, classes: list[str]):
    """A back-end alone: its top word (None when `_unknown_`/`_silence_` or VAD-stopped) and softmax."""
    words, conf = [], []
    for p, ok in zip(proba, passed):
        j = int(np.argmax(p))
        words.append(None if not ok or classes[j] in (UNKNOWN, SILENCE) else classes[j])
        conf.append(float(p[j]) if ok else 0.0)
    return words, np.asarray(conf)


def build_tables(rows, evidence, kws_oof, emb_oof, classes):
    """Per variant: candidate features (stacked, n_words rows per scored clip) and the clip index."""
    from research.voice.fusion import candidate_features
    from brave_sim.voice.recognizers.fusion_embed import candidate_features as embed_kws_features
    from brave_sim.voice.recognizers.fusion_embed import network_candidate_features

    sources = {"embed": [], "embed+sphinx": [], "embed+kws": [], "embed+kws+sphinx": [], "kws+sphinx": []}
    clip, words = [], None
    ps_cols = slice(5, 14)  # the pocketsphinx block of fusion.FEATURE_NAMES (+ duration)
    for i, ev in enumerate(evidence):
        if ev is None:
            continue
        words, f_ks = candidate_features(kws_oof[i], classes, ev)
        f_e = network_candidate_features(emb_oof[i], classes, entropy=True)
        sources["embed"].append(f_e)
        sources["embed+sphinx"].append(np.column_stack([f_e, f_ks[:, ps_cols]]))
        sources["embed+kws"].append(embed_kws_features(emb_oof[i], kws_oof[i][None], classes)[1])
        sources["embed+kws+sphinx"].append(np.column_stack([f_e, f_ks]))
        sources["kws+sphinx"].append(f_ks)
        clip.extend([i] * len(words))
    return {k: np.concatenate(v) for k, v in sources.items()}, np.asarray(clip), words


def speaker_fold_of_clips(rows) -> np.ndarray:
    """The classifier's own CV folds: five speaker groups (noise grouped by file)."""
    from sklearn.model_selection import GroupKFold

    groups = [s or p for s, p in zip(rows["speaker"], rows["path"])]
    out = np.zeros(len(groups), int)
    for k, (_, test) in enumerate(GroupKFold(n_splits=5).split(groups, groups=groups)):
        out[test] = k
    return out


TARGETS = (0.01, 0.02, 0.03)


def tradeoff(best_word, best_p, folders) -> dict:
    from research.voice.train_fusion import figures, pick_threshold

    out = {}
    for t in TARGETS:
        th = pick_threshold(best_word, best_p, folders, t)
        f = figures(best_word, best_p, folders, th)
        out[f"{t:.2f}"] = {"threshold": th, "accuracy": round(f["accuracy"], 4),
                           "fa_unknown": round(f["fa_unknown"], 4), "fa_silence": round(f["fa_silence"], 4)}
    return out


def export_fold_nets(nets, path) -> None:
    """The fold nets in one ONNX file: (batch, n_nets, classes) softmax of each net."""
    import warnings

    import torch

    from brave_sim.voice.features import log_mel

    class Stacked(torch.nn.Module):
        def __init__(self, nets):
            super().__init__()
            self.nets = torch.nn.ModuleList(nets)

        def forward(self, x):
            return torch.stack([torch.softmax(n(x), dim=1) for n in self.nets], dim=1)

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    x = torch.from_numpy(log_mel(np.zeros((1, 16000), np.int16)))
    torch.onnx.export(Stacked(nets).eval(), (x,), str(path), dynamo=False, input_names=["logmel"],
                      output_names=["probs"], opset_version=17,
                      dynamic_axes={"logmel": {0: "batch"}, "probs": {0: "batch"}})


def export(out, nets, X, y, n_w, C, C_verify, threshold, report, classes) -> None:
    import hashlib

    from brave_sim.voice.recognizers.embed_head import EMBED_DIR, WEIGHTS_FILE
    from brave_sim.voice.recognizers.fusion_embed import FEATURE_NAMES, META_FILE, NETS_FILE
    from research.voice.train_fusion import fit_classifier

    model = fit_classifier(X, y, n_w, C, C_verify)
    model.threshold = threshold
    model.feature_names = FEATURE_NAMES
    out.mkdir(parents=True, exist_ok=True)
    export_fold_nets(nets, out / NETS_FILE)
    sha = lambda p: hashlib.sha256(p.read_bytes()).hexdigest()  # noqa: E731
    meta = {"classes": classes, "network": NETS_FILE, "classifier": model.to_dict(), "C": C, "C_verify": C_verify,
            "cross_validated": report,
            "note": "embed evidence: the shipped models/embed head (train speakers); kws evidence: the 4 cached "
                    "fold nets (each trained on 4/5 of the 85 train+val speakers), feature rows averaged at run "
                    "time; classifier and threshold fitted on out-of-fold outputs of those speakers (same folds "
                    "for every source); the test speakers of kws_split.json were never used",
            "sha256": {NETS_FILE: sha(out / NETS_FILE), "embed_head": sha(EMBED_DIR / WEIGHTS_FILE)}}
    (out / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")
    (out / NETS_FILE).chmod(0o644)


def main(argv=None) -> int:
    from brave_sim.paths import shared_data_dir
    from brave_sim.voice._audio import default_cache_dir
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.vad import SileroVAD
    from research.voice._embed_cv import embed_out_of_fold
    from research.voice._fusion_cv import CLASSES, fold_nets, heldout_utterances, speaker_folds
    from research.voice.train_fusion import cross_validate, pick_threshold, sphinx_evidence

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--C", type=float, default=1.0)
    p.add_argument("--C-verify", type=float, default=0.1)
    p.add_argument("--target-fa", type=float, default=0.02)
    p.add_argument("--export", action="store_true", help="build the fusion-embed back-end (embed+kws)")
    p.add_argument("--out", type=Path, default=None, help="model folder (default models/fusion_embed)")
    a = p.parse_args(argv)
    import torch
    torch.set_num_threads(a.threads)
    data, cache = shared_data_dir() / "speech", default_cache_dir() / "fusion"
    t0 = time.perf_counter()
    rows = heldout_utterances(data, KWS_SPLIT, SileroVAD())
    folds = speaker_folds([s for s in rows["speaker"] if s])
    print(f"{len(rows['folder'])} clips ({time.perf_counter() - t0:.0f} s)", flush=True)
    emb = embed_out_of_fold(data, rows, folds, cache, a.threads)
    passed_all = np.array([s is not None for s in rows["speech"]])
    report = {"embed_alone_all_85_speakers": tradeoff(*top_word_rule(emb, passed_all, CLASSES), rows["folder"])}
    nets, kws, _ = fold_nets(data, rows, folds, cache, threads=a.threads, only_cached=True)
    used = ~np.isnan(kws).any(1)
    rows = {k: [v[i] for i in np.flatnonzero(used)] for k, v in rows.items()}
    kws, emb, passed = kws[used], emb[used], passed_all[used]
    folders = rows["folder"]
    evidence = sphinx_evidence(rows, cache)
    cmd = np.isin(folders, list(DEFAULT.words))
    report["clips"] = {"command": int(cmd.sum()), "other": int((~cmd & (np.array(folders) != SILENCE)).sum()),
                       "noise": int((np.array(folders) == SILENCE).sum()),
                       "speakers": len(set(rows["speaker"]) - {""}), "vad_stopped_command": int((cmd & ~passed).sum())}
    ew, ep = top_word_rule(emb, passed, CLASSES)
    report["embed_alone"] = tradeoff(ew, ep, folders)
    report["embed_argmax_accuracy_of_passed"] = float(np.mean([w == f for w, f, ok in zip(ew, folders, passed)
                                                               if ok and f in DEFAULT.words]))
    report["kws_alone"] = tradeoff(*top_word_rule(kws, passed, CLASSES), folders)
    tables, clip, words = build_tables(rows, evidence, kws, emb, CLASSES)
    fold_of_clip = speaker_fold_of_clips(rows)
    labels, threshold = {}, None
    for name, X in tables.items():
        y = labels[name] = np.array([float(words[r % len(words)] == folders[clip[r]]) for r in range(len(X))])
        bw, bp = cross_validate(X, y, clip, fold_of_clip, words, folders, a.C, a.C_verify)
        report[f"fused[{name}]"] = tradeoff(bw, bp, folders)
        if name == "embed+kws":
            threshold = pick_threshold(bw, bp, folders, a.target_fa)
        print(name, json.dumps(report[f"fused[{name}]"]), flush=True)
    print(json.dumps(report, indent=1))
    if a.export:
        from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR
        out = a.out or FUSION_EMBED_DIR
        report["threshold"] = threshold
        report["target_fa"] = a.target_fa
        export(out, nets, tables["embed+kws"], labels["embed+kws"], len(words), a.C, a.C_verify, threshold,
               report, CLASSES)
        print(f"threshold {threshold:.3f}; wrote {out}")
    print(f"done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
