"""Training: recordings -> the online filters -> ICA -> windows -> BraveEnsemble -> a bundle.

The signal the decoder is trained on goes through exactly what it meets online: the causal
`StreamingFilter` (band-pass + notch) and the ICA cleaning matrix, so a bundle's figures hold in
the loop. Run as a script to (re)build the shipped default bundle:

    python -m brave_sim.decode.train --synthetic-subjects 8 --trials 20 --out models/default
"""
from __future__ import annotations

import argparse
import time
from dataclasses import asdict

import mne
import numpy as np
from sklearn.metrics import accuracy_score, balanced_accuracy_score, cohen_kappa_score, confusion_matrix

from brave_sim.decode.bundle import save_bundle
from brave_sim.decode.models.ensemble import BraveEnsemble
from brave_sim.decode.models.ica import ArtifactICA
from brave_sim.decode.train_settings import TrainOptions, TrainSettings
from brave_sim.eeg.trials import trial_spans, window_starts
from brave_sim.errors import BraveError
from brave_sim.progress import tasks_of

__all__ = ["TrainOptions", "TrainSettings", "filtered_uv", "fit_ica", "scores", "synthetic_raws",
           "train_bundle", "trial_windows", "windows_of"]


# ---------------------------------------------------------------- signal path
def filtered_uv(raw: mne.io.BaseRaw, settings: TrainSettings) -> np.ndarray:
    """The recording in µV after the online StreamingFilter (causal, one pass)."""
    from brave_sim.eeg.filters import StreamingFilter

    data = raw.get_data() * 1e6
    filt = StreamingFilter(raw.info["sfreq"], data.shape[0], band=settings.band,
                           order=settings.filter_order, notch=settings.notch)
    return filt.process(data)


def fit_ica(raws: list[mne.io.BaseRaw], settings: TrainSettings) -> tuple[np.ndarray, dict]:
    """The ICA cleaning matrix from all calibration recordings (identity when ICA is off)."""
    n_ch = len(raws[0].ch_names)
    if not settings.ica:
        return np.eye(n_ch), {"used": False}
    raw = mne.concatenate_raws([r.copy().load_data() for r in raws], verbose="error") \
        if len(raws) > 1 else raws[0].copy().load_data()
    ica = ArtifactICA(sfreq=raw.info["sfreq"], ch_names=tuple(raw.ch_names)).fit(raw)
    return ica.matrix_, {"used": True, "n_components": int(ica.ica_.n_components_),
                         "excluded": {str(k): v for k, v in ica.reasons_.items()}}


def trial_windows(data_uv: np.ndarray, raw: mne.io.BaseRaw, event_map: dict[str, str],
                  settings: TrainSettings, trial_offset: int = 0):
    """Sliding windows inside every annotated trial named in `event_map`.

    Returns X (n, C, window) float32, y labels, trial ids (unique from `trial_offset`).
    """
    X, y, trials = [], [], []
    # every trial counts (also one the recording's end leaves without a window): ids stay as cut
    for trial, span in enumerate(trial_spans(raw, event_map, settings.tmin, stop="end",
                                             min_s=None), start=trial_offset):
        for s in window_starts(span.start, min(span.stop, data_uv.shape[1]), settings.window,
                               settings.step):
            X.append(data_uv[:, s:s + settings.window])
            y.append(span.label)
            trials.append(trial)
    if not X:
        raise BraveError(f"no trial of the events {', '.join(event_map)} is long enough for a "
                         f"{settings.window}-sample window.")
    return np.asarray(X, np.float32), np.asarray(y), np.asarray(trials)


def windows_of(raws, event_map, settings: TrainSettings, ica_matrix: np.ndarray, subjects=None):
    """Filter + clean + cut every recording; windows of all recordings with trial/subject ids.

    subjects: the subject of each recording (default: each recording its own subject).
    """
    subject_of_raw = list(subjects) if subjects is not None else list(range(len(raws)))
    Xs, ys, trials, subject_ids = [], [], [], []
    offset = 0
    for i, raw in enumerate(raws):
        cleaned = ica_matrix @ filtered_uv(raw, settings)
        X, y, t = trial_windows(cleaned, raw, event_map, settings, offset)
        offset = int(t.max()) + 1
        Xs.append(X)
        ys.append(y)
        trials.append(t)
        subject_ids.append(np.full(len(y), str(subject_of_raw[i]), dtype=object))
    return np.concatenate(Xs), np.concatenate(ys), np.concatenate(trials), np.concatenate(subject_ids)


def scores(model, X, y, subject_ids=None) -> dict:
    """Accuracy, balanced accuracy, kappa and confusion matrix of a model on labelled windows."""
    pred = model.predict(X, subject_ids=subject_ids) if isinstance(model, BraveEnsemble) \
        else model.predict(X)
    labels = list(model.classes_)
    return {"n_windows": int(len(y)), "accuracy": float(accuracy_score(y, pred)),
            "balanced_accuracy": float(balanced_accuracy_score(y, pred)),
            "kappa": float(cohen_kappa_score(y, pred)), "labels": [str(c) for c in labels],
            "confusion": confusion_matrix(y, pred, labels=labels).tolist()}


# ---------------------------------------------------------------- the whole thing
def train_bundle(raws, event_map: dict[str, str], out, settings: TrainSettings | None = None,
                 test_raws=None, metadata: dict | None = None, log=print, subjects=None,
                 test_subjects=None, progress=None):
    """Train on `raws` (one per session), score on `test_raws`, write a bundle to `out`.

    subjects / test_subjects: subject of each recording (alignment is per subject).
    progress: a brave_sim.progress.Progress for the steps and the ensemble's fits (None: silent).

    Returns (model, manifest path). Every step's settings and figures go into the manifest.
    """
    settings = settings or TrainSettings()
    if not raws:
        raise BraveError("no recording to train on.")
    sfreq = float(raws[0].info["sfreq"])
    ch_names = tuple(raws[0].ch_names)
    for raw in raws[1:] + list(test_raws or []):
        if tuple(raw.ch_names) != ch_names or abs(raw.info["sfreq"] - sfreq) > 1e-6:
            raise BraveError("all recordings must have the same channels and rate.")
    t0 = time.perf_counter()
    task = tasks_of(progress).task(4 if test_raws else 3, "training: ICA" if settings.ica else
                                   "training: preparing")
    ica_matrix, ica_info = fit_ica(raws, settings)
    log(f"ICA: {ica_info}")
    task.advance(description="training: filtering and cutting windows")
    X, y, trials, subject_ids = windows_of(raws, event_map, settings, ica_matrix, subjects)
    task.advance(description="training: the ensemble")
    log(f"training on {len(y)} windows from {len(np.unique(trials))} trials, "
        f"{len(raws)} recording(s), classes {sorted(str(c) for c in set(y))}")
    params = dict(sfreq=sfreq, ch_names=ch_names)
    params.update(settings.ensemble)
    model = BraveEnsemble(**params).fit(X, y, groups=trials, subject_ids=subject_ids,
                                        progress=progress)
    task.advance(description="training: scoring the test subjects" if test_raws else "training")
    metrics = {"train_seconds": round(time.perf_counter() - t0, 1),
               "train": {"n_windows": int(len(y)), "n_trials": int(len(np.unique(trials))),
                         "n_recordings": len(raws)}}
    if getattr(model, "fit_report_", None) and model.fit_report_.get("final"):
        metrics["deep_training"] = model.fit_report_  # epochs chosen, validation subjects
    if test_raws:
        Xt, yt, _, st = windows_of(test_raws, event_map, settings, ica_matrix,
                                   test_subjects or [f"test{i}" for i in range(len(test_raws))])
        metrics["test"] = scores(model, Xt, yt, st)
        Pt = model.member_probabilities(model._aligned(model._check_X(Xt), st))
        K = len(model.classes_)
        metrics["test_members"] = {
            name: float(np.mean(model.classes_[Pt[:, i * K:(i + 1) * K].argmax(1)] == yt))
            for i, name in enumerate(model.members_)} if len(model.members_) > 1 else {}
        log(f"test: accuracy {metrics['test']['accuracy']:.3f} on {len(yt)} windows; "
            f"members {metrics['test_members']}")
        task.advance(description="training")
    task.close()
    meta = {"ica_matrix": ica_matrix, "ica": ica_info, "event_map": event_map,
            "filters": {"band": list(settings.band), "notch": settings.notch,
                        "order": settings.filter_order, "kind": "StreamingFilter (causal Butterworth SOS)"},
            "step": settings.step, "tmin": settings.tmin, "training": asdict(settings),
            "metrics": metrics}
    meta.update(metadata or {})
    path = save_bundle(model, out, meta)
    log(f"bundle written to {path}")
    return model, path


def synthetic_raws(n_subjects: int, n_trials: int, seed: int, classes=("left", "right", "idle"),
                   artifacts=None, first_subject: int = 0):
    """Calibration sessions of the synthetic cohort (brave_sim.eeg.synthetic): one Raw each."""
    from brave_sim.eeg.synthetic import make_cohort, synthesize_session

    cohort = make_cohort(first_subject + n_subjects, seed)
    return [synthesize_session(subject, n_trials, classes, seed=seed * 1000 + i, artifacts=artifacts)
            for i, subject in enumerate(cohort[first_subject:], start=first_subject)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Train the default bundle on a synthetic cohort.")
    p.add_argument("--synthetic-subjects", type=int, default=8)
    p.add_argument("--test-subjects", type=int, default=2)
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--out", default="models/default")
    args = p.parse_args(argv)
    train = synthetic_raws(args.synthetic_subjects, args.trials, args.seed)
    test = synthetic_raws(args.test_subjects, args.trials, args.seed, first_subject=args.synthetic_subjects)
    settings = TrainSettings(ensemble={"epochs": args.epochs})
    train_bundle(train, {"left": "left", "right": "right", "idle": "idle"}, args.out, settings,
                 test_raws=test, metadata={"data": {
                     "kind": "synthetic cohort (brave_sim.eeg.synthetic)", "seed": args.seed,
                     "train_subjects": list(range(args.synthetic_subjects)),
                     "test_subjects": list(range(args.synthetic_subjects,
                                                 args.synthetic_subjects + args.test_subjects)),
                     "trials_per_class": args.trials}})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
