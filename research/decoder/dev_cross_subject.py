"""The fast development protocol of round 2 (issue 3): candidates on 24 unseen-subject folds.

The first 24 subjects of the EEGMMIDB cohort (S002-S025), 3 folds of whole subjects (the
`brave eval --protocol loso --folds 3` folds, seed 0), Euclidean alignment per subject,
causal 8-30 Hz, windows of 150 samples every 75 from the cue: the protocol of the 49-subject
run, smaller. Only candidates that looked useful here were run on all 49 subjects
(research/decoder/run_evaluations.sh stage loso_stack). Prints one JSON line per candidate:
window accuracy, trial vote accuracy (mean window probability per trial), per-fold window
accuracy and seconds. Trials are cached in $TMPDIR (npz) so that reruns are cheap.

    nice -n 10 .venv/bin/python -m research.decoder.dev_cross_subject csp_lda ts_lr fb4_C0.1 ...
    ... dev_cross_subject.py --window 500 --step 500 csp_lda ts_lr     (whole-trial epochs)
"""
from __future__ import annotations

import inspect
import json
import os
import sys
import time
from pathlib import Path

import numpy as np




def candidates() -> dict:
    from brave_sim.decode import BraveEnsemble
    from brave_sim.decode.models.baselines import make_csp_lda, make_ts_lr
    from brave_sim.decode.models.tangent import FILTER_BANK, TangentSpaceClassifier as T
    from brave_sim.interfaces import CYTON_DAISY_CHANNELS as CH

    six = ((8, 30), (8, 12), (12, 16), (16, 20), (20, 24), (24, 30))
    E = lambda **kw: (lambda: BraveEnsemble(ch_names=CH, **kw))  # noqa: E731
    return {
        "csp_lda": make_csp_lda, "ts_lr": make_ts_lr,
        "ts_fft_broad": lambda: T(bands=((8, 30),), recentre="subject", C=1.0),
        "ts_fft_broad_C0.1": lambda: T(bands=((8, 30),), recentre="subject", C=0.1),
        "fb4_C0.1": lambda: T(bands=FILTER_BANK, recentre="subject", C=0.1),
        "fb4_C0.01": lambda: T(bands=FILTER_BANK, recentre="subject", C=0.01),
        "fb6_C0.1": lambda: T(bands=six, recentre="subject", C=0.1),
        "fb4_norecentre": lambda: T(bands=FILTER_BANK, C=0.1),
        "ts_member": lambda: T(),
        "ts_subject": lambda: T(recentre="subject"),
        "ts_subject_scale": lambda: T(recentre="subject", subject_scale=True),
        "cnn_e3": E(members=("cnn",), epochs=3),
        "cnn_e5": E(members=("cnn",), epochs=5),
        "cnn_e10": E(members=("cnn",), epochs=10),
        "cnn_e15": E(members=("cnn",), epochs=15),
        "cnn_e15_mirror": E(members=("cnn",), epochs=15, augment="mirror"),
        "ens_rf_ts_csp_subject": E(members=("rf", "ts", "csp"), cv=3, stack_cv="subject"),
        "ens_rf_ts_csp_trial": E(members=("rf", "ts", "csp"), cv=3),
    }


def load_dev_trials(n_subjects: int = 24):
    from brave_sim.decode.evaluation.datasets import TrialSet, expand_paths, load_trials
    from brave_sim.decode.evaluation.evaluate import align_trials
    from brave_sim.paths import shared_data_dir

    cache = Path(os.environ.get("TMPDIR", "/tmp")) / "brave_dev_eegmmidb16_8_30.npz"
    if not cache.exists():
        ts = load_trials(expand_paths([shared_data_dir() / "eeg" / "eegmmidb16"]), "T1=left,T2=right",
                         band=(8.0, 30.0))
        np.savez(cache, data=ts.data, labels=ts.labels.astype(str), subjects=np.asarray(ts.subjects).astype(str),
                 ch=np.asarray(ts.ch_names))
    z = np.load(cache)
    keep = np.isin(z["subjects"], np.unique(z["subjects"])[:n_subjects])
    ts = TrialSet(z["data"][keep], z["labels"][keep].astype(object), z["subjects"][keep],
                  np.asarray(["cache"] * int(keep.sum())), tuple(z["ch"]), 125.0, ("left", "right"))
    return align_trials(ts, "euclidean")


def score(make, trials, folds, ws) -> dict:
    hits, trial_hits, t0 = [], [], time.time()
    for fold in folds:
        tr, te = np.isin(ws.trial_ids, fold.train), np.isin(ws.trial_ids, fold.test)
        est = make()
        kw = {}
        fit_params = inspect.signature(est.fit).parameters
        if "groups" in fit_params:
            kw["groups"] = ws.trial_ids[tr]
        if "subject_ids" in fit_params:
            kw["subject_ids"] = ws.subject_ids[tr]
        est.fit(ws.X[tr], ws.y[tr], **kw)
        pkw = ({"subject_ids": ws.subject_ids[te]}
               if "subject_ids" in inspect.signature(est.predict_proba).parameters else {})
        P = est.predict_proba(ws.X[te], **pkw)
        classes = np.asarray(est.classes_)
        hits.append(classes[P.argmax(1)] == ws.y[te])
        uniq, inv = np.unique(ws.trial_ids[te], return_inverse=True)
        summed = np.zeros((len(uniq), P.shape[1]))
        np.add.at(summed, inv, P)
        trial_hits.append(classes[summed.argmax(1)] == trials.labels[uniq])
    return {"accuracy": round(float(np.mean(np.concatenate(hits))), 4),
            "trial_accuracy": round(float(np.mean(np.concatenate(trial_hits))), 4),
            "per_fold": [round(float(h.mean()), 3) for h in hits], "seconds": round(time.time() - t0, 1)}


def main(argv=None) -> int:
    import mne
    import torch

    from brave_sim.decode.evaluation.datasets import TrialSet, window_set
    from brave_sim.decode.evaluation.evaluate import make_folds

    torch.set_num_threads(1)
    mne.set_log_level("ERROR")
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*")
    parser.add_argument("--window", type=int, default=150)
    parser.add_argument("--step", type=int, default=75)
    parser.add_argument("--skip", type=int, default=0, help="samples dropped after the cue (every trial)")
    args = parser.parse_args(argv)
    names = args.names
    table = candidates()
    unknown = [n for n in names if n not in table]
    if unknown or not names:
        print(f"candidates: {', '.join(table)}", file=sys.stderr)
        return 2
    trials = load_dev_trials()
    if args.skip:
        trials = TrialSet(trials.data[:, :, args.skip:], trials.labels, trials.subjects, trials.sources,
                          trials.ch_names, trials.sfreq, trials.classes)
    folds = make_folds(trials, "loso", 3, seed=0)
    ws = window_set(trials, args.window, args.step)
    for name in names:
        print(json.dumps({"candidate": name, **score(table[name], trials, folds, ws)}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
