"""Cross-validation that cannot leak: folds are cut over trials (or subjects), never windows.

Every model is fitted and scored on exactly the same folds in one run, so the ensemble and the
baselines are compared on equal terms. Splits are made on the trial level first and windows are
mapped onto them afterwards, which makes it structurally impossible for two windows of one trial
to sit on both sides of a split; `assert_disjoint` checks it again for every fold.
"""
from __future__ import annotations

import functools
import inspect
import sys
import time
from dataclasses import dataclass
from typing import Callable

import mne
import numpy as np
from sklearn.metrics import accuracy_score, balanced_accuracy_score, cohen_kappa_score, confusion_matrix

from brave_sim.metrics.decisions import trial_vote
from sklearn.model_selection import StratifiedKFold

from brave_sim.decode.models.baselines import align_per_subject, make_csp_lda, make_ts_lr
from brave_sim.decode.evaluation.datasets import DEFAULT_STEP, DEFAULT_WINDOW, TrialSet, window_set
from brave_sim.decode.models.members import MEMBER_NAMES
from brave_sim.errors import BraveError
from brave_sim.progress import tasks_of

PROTOCOLS = ("within", "loso", "holdout")
#: Nets beside the paper's members, each scored alone like them (trained as the ensemble's).
EXTRA_NETS = ("eegnet", "bplstm")
ALL_MODELS = ("ensemble",) + MEMBER_NAMES + EXTRA_NETS + ("csp_lda", "ts_lr", "fb_ts")
#: `fb_ts`'s filter bank over the imagery band (Hz): the whole band and mu, low and high beta,
#: one FFT band covariance each (brave_sim.decode.models.tangent.band_covariances)
FILTER_BANK = ((8.0, 30.0), (8.0, 13.0), (13.0, 20.0), (20.0, 30.0))
#: What `brave eval` scores unless --models says otherwise: EEGNet is a baseline to beat.
DEFAULT_MODELS = ("ensemble",) + MEMBER_NAMES + ("eegnet", "csp_lda", "ts_lr")

#: A model factory: (sfreq, ch_names, seed) -> an unfitted scikit-learn classifier on
#: windows (n, n_channels, n_samples) in µV.
ModelFactory = Callable[[float, tuple, int], object]


class ModelUnavailable(Exception):
    """A model whose code is not in this installation (reported, never replaced by a stand-in)."""


# ----------------------------------------------------------------------------- models
def _brave_models():
    try:
        import brave_sim.decode.models as decode
        return decode
    except ImportError as exc:  # pragma: no cover - the package itself always imports
        raise ModelUnavailable(str(exc)) from None


def _member_factory(member: str) -> ModelFactory:
    """One of the BRAVE ensemble's models (or the whole ensemble) from brave_sim.decode.models."""

    def factory(sfreq, ch_names, seed, **params):
        decode = _brave_models()
        if not hasattr(decode, "BraveEnsemble"):
            raise ModelUnavailable("brave_sim.decode.models has no BraveEnsemble")
        cls = decode.BraveEnsemble  # a member alone is BraveEnsemble(members=(name,)): same settings
        if member != "ensemble":
            params = {"members": (member,), **params}
        accepted = inspect.signature(cls).parameters
        kwargs = {k: v for k, v in dict(sfreq=sfreq, ch_names=tuple(ch_names), random_state=seed).items()
                  if k in accepted}
        return cls(**{**kwargs, **params})

    factory.brave_member = member
    return factory


def default_model_factories() -> dict[str, ModelFactory]:
    """The models of the BRAVE evaluation, keyed as in results.json."""
    return {
        "ensemble": _member_factory("ensemble"),
        **{name: _member_factory(name) for name in MEMBER_NAMES + EXTRA_NETS},
        "csp_lda": lambda sfreq, ch_names, seed, **p: make_csp_lda(**p),
        "ts_lr": lambda sfreq, ch_names, seed, **p: make_ts_lr(seed=seed, **p),
        "fb_ts": _filter_bank_ts,
    }


def _filter_bank_ts(sfreq, ch_names, seed, **params):
    """A filter-bank tangent space: FILTER_BANK's band covariances, each in its tangent space at
    the cohort's mean, concatenated into one strongly regularised logistic regression (C 0.01,
    the development table's best of 0.1 / 0.01; docs/evaluation.md)."""
    from brave_sim.decode.models.tangent import TangentSpaceClassifier

    return TangentSpaceClassifier(**{"sfreq": sfreq, "bands": FILTER_BANK, "C": 0.01,
                                     "random_state": seed, **params})


def _accepts(fn, name: str) -> bool:
    try:
        return name in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


def _fit(estimator, X, y, groups, subject_ids=None, progress=None):
    """Fit, handing trial ids to estimators whose fit takes them (for their own inner OOF folds)
    and subject ids to those that take `subject_ids` (per-subject alignment, subject-grouped
    stacking). Subject ids are not labels: they name whose recording a window is. `progress`
    goes to estimators whose fit reports its steps (brave_sim.progress)."""
    if isinstance(estimator, WithICA):
        return estimator.fit(X, y, groups)
    kwargs = {}
    if progress is not None and _accepts(estimator.fit, "progress"):
        kwargs["progress"] = progress
    for name in ("groups", "trial_ids"):
        if _accepts(estimator.fit, name):
            kwargs[name] = groups
            break
    if subject_ids is not None and _accepts(estimator.fit, "subject_ids"):
        kwargs["subject_ids"] = subject_ids
    return estimator.fit(X, y, **kwargs)


def _predict_proba(estimator, X, subject_ids=None) -> np.ndarray:
    """predict_proba, with the windows' subject ids for estimators that re-centre per subject."""
    if subject_ids is not None and _accepts(estimator.predict_proba, "subject_ids"):
        return np.asarray(estimator.predict_proba(X, subject_ids=subject_ids))
    return np.asarray(estimator.predict_proba(X))


def training_report(estimator) -> dict | None:
    """What a fitted model chose while training (an ensemble's `fit_report_`, a member's
    `training_report()`), for results.json; None for models that report nothing."""
    report = getattr(estimator, "fit_report_", None)
    if report is None and callable(getattr(estimator, "training_report", None)):
        report = estimator.training_report()
    return report or None


class _FittedMember:
    """One member of a fitted, unaligned BraveEnsemble, scored alone.

    BraveEnsemble fits each member on all training windows with the same settings and seed as
    BraveEnsemble(members=(name,)) would, so scoring `members_[name]` is scoring that model
    without paying for a second identical fit (tests/decode_eval checks the equivalence).
    """

    def __init__(self, ensemble, name: str):
        self.member = ensemble.members_[name]
        self.classes_ = np.asarray(self.member.classes_)

    def predict_proba(self, X):
        return self.member.predict_proba(np.asarray(X, dtype=np.float64))

    def transform(self, X):
        return self.member.transform(np.asarray(X, dtype=np.float64))

    def training_report(self):
        report = getattr(self.member, "training_report", None)
        return report() if callable(report) else None


def shared_members(models: dict, model_params: dict) -> set[str]:
    """Members (lstm, cnn, rf) that can be read off the fitted ensemble instead of refitted:
    members of the ensemble, default factories on both sides, and no parameter of the member
    that the ensemble lacks."""
    ensemble = models.get("ensemble")
    if getattr(ensemble, "brave_member", None) != "ensemble" or model_params.get("ensemble", {}).get("align"):
        return set()
    ens_params = model_params.get("ensemble", {})
    members = set(ens_params.get("members", MEMBER_NAMES))  # only members the ensemble has
    return {name for name, f in models.items()
            if name != "ensemble" and name in members and getattr(f, "brave_member", None) == name
            and all(ens_params.get(k, object()) == v for k, v in model_params.get(name, {}).items())}


class WithICA:
    """A model behind the BRAVE ICA cleaning (brave_sim.decode.models.ica.ArtifactICA), fitted on the
    training fold only: ICA is unsupervised, but it still must not see the test windows.

    ICA is fitted on non-overlapping training windows joined in time, then its one cleaning
    matrix is applied to every window before the model. Trial ids pass through to the model.
    """

    def __init__(self, model, sfreq: float, ch_names, stride: int = 1, seed: int = 0):
        self.model, self.sfreq, self.ch_names, self.stride, self.seed = model, sfreq, tuple(ch_names), stride, seed

    def fit(self, X, y, groups=None):
        from brave_sim.decode.models.ica import ArtifactICA

        self.ica_ = ArtifactICA(sfreq=self.sfreq, ch_names=self.ch_names, random_state=self.seed)
        self.ica_.fit(np.asarray(X)[::max(self.stride, 1)])
        _fit(self.model, self.ica_.transform(X), y, groups)
        self.classes_ = np.asarray(self.model.classes_)
        return self

    def predict_proba(self, X):
        return self.model.predict_proba(self.ica_.transform(X))

    def predict(self, X):
        return self.classes_[self.predict_proba(X).argmax(1)]

    def transform(self, X):
        return model_features(self.model, self.ica_.transform(X))


def with_ica(factory: ModelFactory, stride: int) -> ModelFactory:
    """The same model factory, each model behind an ICA fitted on its training windows."""

    def wrapped(sfreq, ch_names, seed, **params):
        return WithICA(factory(sfreq, ch_names, seed, **params), sfreq, ch_names, stride, seed)

    return wrapped


def model_features(estimator, X: np.ndarray) -> np.ndarray:
    """What a model sees just before its decision, for t-SNE: a `features`/`transform` hook,
    everything but a pipeline's last step, or else its class probabilities."""
    for hook in ("features", "transform"):
        fn = getattr(estimator, hook, None)
        if callable(fn):
            try:
                return np.asarray(fn(X)).reshape(len(X), -1)
            except Exception:  # noqa: BLE001 - e.g. a transform only defined for some configs
                pass
    steps = getattr(estimator, "steps", None)
    if steps and len(steps) > 1:
        return np.asarray(estimator[:-1].transform(X)).reshape(len(X), -1)
    return np.asarray(estimator.predict_proba(X))


# ----------------------------------------------------------------------------- folds
@dataclass(frozen=True)
class Fold:
    """Trial indices (into a TrialSet) on each side of one split."""

    name: str
    train: np.ndarray
    test: np.ndarray


def make_folds(trials: TrialSet, protocol: str = "within", n_folds: int | None = 5, seed: int = 0,
               n_train_trials: int | None = None) -> list[Fold]:
    """Trial-level folds.

    within: per subject, stratified K folds over that subject's trials.
    loso: leave one subject out (n_folds=None or >= n_subjects), else K folds of whole subjects.
    holdout: the first `n_train_trials` trials train, the rest test (for --train/--test runs).
    """
    rng = np.random.default_rng(seed)
    subjects = np.asarray(trials.subjects)
    all_idx = np.arange(len(trials))
    folds: list[Fold] = []
    if protocol == "holdout":
        if not n_train_trials or n_train_trials >= len(trials):
            raise BraveError("a hold-out evaluation needs trials on both sides.")
        return [Fold("holdout", all_idx[:n_train_trials], all_idx[n_train_trials:])]
    if protocol == "within":
        k_wanted = n_folds or 5
        for subject in dict.fromkeys(subjects):
            idx = all_idx[subjects == subject]
            labels = trials.labels[idx]
            smallest = min(np.unique(labels, return_counts=True)[1])
            k = min(k_wanted, int(smallest))
            if k < 2 or len(np.unique(labels)) < 2:
                raise BraveError(f"subject {subject} has too few trials of some class for {k_wanted}-fold CV.")
            splitter = StratifiedKFold(n_splits=k, shuffle=True, random_state=int(rng.integers(2**31)))
            for f, (tr, te) in enumerate(splitter.split(idx, labels)):
                folds.append(Fold(f"{subject}/fold{f}", idx[tr], idx[te]))
        return folds
    if protocol == "loso":
        unique = np.array(list(dict.fromkeys(subjects)), dtype=object)
        if len(unique) < 2:
            raise BraveError("leave-subject-out evaluation needs recordings of at least two subjects.")
        if n_folds is None or n_folds >= len(unique):
            groups = [[s] for s in unique]
        else:
            groups = [list(g) for g in np.array_split(rng.permutation(unique), n_folds)]
        for held in groups:
            test = np.isin(subjects, held)
            folds.append(Fold("+".join(held), all_idx[~test], all_idx[test]))
        return folds
    raise BraveError(f"protocol {protocol!r} is unknown; use within or loso.")


def assert_disjoint(fold: Fold, trial_ids: np.ndarray, subject_ids: np.ndarray, train_rows, test_rows,
                    by_subject: bool) -> None:
    """Refuse a split in which a trial (or, for LOSO, a subject) is on both sides."""
    if np.intersect1d(trial_ids[train_rows], trial_ids[test_rows]).size:
        raise AssertionError(f"fold {fold.name}: a trial is on both sides of the split")
    if by_subject and set(subject_ids[train_rows]) & set(subject_ids[test_rows]):
        raise AssertionError(f"fold {fold.name}: a subject is on both sides of the split")


# ----------------------------------------------------------------------------- metrics
def score_predictions(y_true, y_pred, classes) -> dict:
    """Accuracy, balanced accuracy, Cohen's kappa and the confusion matrix (rows = truth)."""
    return {
        "accuracy": float(accuracy_score(y_true, y_pred)),
        "balanced_accuracy": float(balanced_accuracy_score(y_true, y_pred)),
        "kappa": float(cohen_kappa_score(y_true, y_pred)),
        "confusion": confusion_matrix(y_true, y_pred, labels=list(classes)).tolist(),
        "n_windows": int(len(y_true)),
    }


def time_single_window(estimator, X: np.ndarray, repeats: int = 30) -> dict:
    """Median and p99 milliseconds of predict_proba on ONE window (as online)."""
    times = []
    for i in range(repeats + 3):
        x = X[i % len(X)][None]
        t0 = time.perf_counter()
        estimator.predict_proba(x)
        times.append(time.perf_counter() - t0)
    times = np.asarray(times[3:]) * 1e3
    return {"p50_ms": float(np.median(times)), "p99_ms": float(np.percentile(times, 99))}


# ----------------------------------------------------------------------------- evaluation
def _log(msg):
    print(f"[eval {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def align_trials(trials: TrialSet, method: str) -> TrialSet:
    """Per-subject re-centring of whole trials (labels unused); identity for method 'none'."""
    if method == "none":
        return trials
    data = align_per_subject(trials.data, np.asarray(trials.subjects), method)
    return TrialSet(data, trials.labels, trials.subjects, trials.sources, trials.ch_names, trials.sfreq,
                    trials.classes)


def _quiet_mne(fn):
    """Silence MNE's per-fit log lines (CSP prints several per fold)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with mne.utils.use_log_level("WARNING"):
            return fn(*args, **kwargs)
    return wrapper


@_quiet_mne
def evaluate(trials: TrialSet, models: dict[str, ModelFactory] | None = None, protocol: str = "within",
             n_folds: int | None = 5, seed: int = 0, window: int = DEFAULT_WINDOW, step: int = DEFAULT_STEP,
             align: str = "none", n_train_trials: int | None = None, model_params: dict | None = None,
             tsne_max_points: int = 1500, sweep_windows=(), sweep_folds: int = 2, reuse_members: bool = True,
             log=_log, progress=None, tmin: float = 0.0) -> dict:
    """Fit and score every model on the same trial-grouped folds; return the results dict.

    `trials` holds all trials (for protocol 'holdout': the training trials first, then
    `n_train_trials` marks where the test trials begin). `model_params` maps a model name to
    keyword arguments of its factory (e.g. {"lstm": {"epochs": 5}}). With `reuse_members`, the
    lstm/cnn/rf scores come from the ensemble's own fitted members when they are the same model.
    `progress` (a brave_sim.progress.Progress, or None: silent) counts fold x model fits.
    Where a trial holds more than one window, each model's entry gains `accumulation`: the
    accuracy per window and accumulated against decision time, `tmin` s after the cue being the
    start of the cut (brave_sim.decode.evaluation.accumulation).
    """
    models = models if models is not None else default_model_factories()
    model_params = model_params or {}
    trials = align_trials(trials, align)
    folds = make_folds(trials, protocol, n_folds, seed, n_train_trials)
    ws = window_set(trials, window, step)
    by_subject = protocol == "loso"
    classes = tuple(trials.classes)
    log(f"{len(trials)} trials, {len(ws.y)} windows of {window} samples, {len(set(trials.subjects))} "
        f"subject(s), {len(folds)} folds ({protocol}), models: {', '.join(models)}, align={align}")

    collected = {name: {"y": [], "pred": [], "trial": [], "fold_rows": [], "fit_s": 0.0, "predict_s": 0.0,
                        "proba": [], "classes_": None} for name in models}
    unavailable: dict[str, str] = {}
    tsne: dict[str, dict] = {}
    timing: dict[str, dict] = {}
    shared = shared_members(models, model_params) if reuse_members else set()
    if shared:  # the ensemble must be fitted first in each fold
        models = {"ensemble": models["ensemble"], **{n: f for n, f in models.items() if n != "ensemble"}}
        log(f"{', '.join(sorted(shared))}: scored as the fitted ensemble's own members (same fit)")
    task = tasks_of(progress).task(len(folds) * len(models), f"fold 1/{len(folds)}")
    for k, fold in enumerate(folds):
        fitted_ensemble = None
        train_rows = np.isin(ws.trial_ids, fold.train)
        test_rows = np.isin(ws.trial_ids, fold.test)
        assert_disjoint(fold, ws.trial_ids, ws.subject_ids, train_rows, test_rows, by_subject)
        X_tr, y_tr, X_te, y_te = ws.X[train_rows], ws.y[train_rows], ws.X[test_rows], ws.y[test_rows]
        for name, factory in models.items():
            task.update(f"fold {k + 1}/{len(folds)} · {name}")
            if name in unavailable:
                task.advance()
                continue
            t0 = time.perf_counter()
            if name in shared and fitted_ensemble is not None:
                est = _FittedMember(fitted_ensemble, name)
            else:
                try:
                    est = factory(trials.sfreq, trials.ch_names, seed + k, **model_params.get(name, {}))
                except ModelUnavailable as exc:
                    unavailable[name] = str(exc)
                    log(f"{name}: unavailable ({exc})")
                    task.advance()
                    continue
                t0 = time.perf_counter()
                _fit(est, X_tr, y_tr, ws.trial_ids[train_rows], ws.subject_ids[train_rows], progress)
                if name == "ensemble":
                    fitted_ensemble = est
            t1 = time.perf_counter()
            proba = _predict_proba(est, X_te, ws.subject_ids[test_rows])
            t2 = time.perf_counter()
            classes_ = np.asarray(est.classes_)
            pred = classes_[proba.argmax(1)]
            c = collected[name]
            c["fit_s"] += t1 - t0
            c["predict_s"] += t2 - t1
            c["y"].append(y_te)
            c["pred"].append(pred)
            c["trial"].append(ws.trial_ids[test_rows])
            c["proba"].append(proba)
            c["classes_"] = classes_
            c["fold_rows"].append({"fold": fold.name, **{m: v for m, v in score_predictions(
                y_te, pred, classes).items() if m != "confusion"}, "n_train_windows": int(len(y_tr))})
            training = training_report(est)
            if training:  # e.g. the epochs early stopping chose, and on which held-out subjects
                c["fold_rows"][-1]["training"] = training
            if k == 0:
                timing[name] = time_single_window(est, X_te)
            if tsne_max_points and (name not in tsne or len(tsne[name]["y"]) < tsne_max_points):
                take = min(len(y_te), tsne_max_points - (len(tsne[name]["y"]) if name in tsne else 0))
                rows = np.random.default_rng(seed + k).permutation(len(y_te))[:take]
                feats = model_features(est, X_te[rows])
                prev = tsne.get(name)
                if prev is None or prev["features"].shape[1] == feats.shape[1]:
                    tsne[name] = {"features": feats if prev is None else np.vstack([prev["features"], feats]),
                                  "y": y_te[rows] if prev is None else np.concatenate([prev["y"], y_te[rows]])}
            task.advance()
        accs = " ".join(f"{n}={collected[n]['fold_rows'][-1]['accuracy']:.2f}" for n in models
                        if n not in unavailable and collected[n]["fold_rows"])
        log(f"fold {k + 1}/{len(folds)} {fold.name}: {accs}")
    task.update(f"{len(folds)} folds x {len(models)} models")
    task.close()

    results = {"protocol": protocol, "align": align, "window": window, "step": step, "sfreq": trials.sfreq,
               "ch_names": list(trials.ch_names), "classes": list(classes), "seed": seed,
               "n_folds": len(folds), "n_trials": int(len(trials)), "n_windows": int(len(ws.y)),
               "subjects": sorted(set(map(str, trials.subjects))),
               "folds": [{"name": f.name, "n_train_trials": int(len(f.train)), "n_test_trials": int(len(f.test))}
                         for f in folds],
               "models": {}}
    for name in models:
        if name in unavailable:
            results["models"][name] = {"available": False, "reason": unavailable[name]}
            continue
        c = collected[name]
        y, pred, trial = np.concatenate(c["y"]), np.concatenate(c["pred"]), np.concatenate(c["trial"])
        proba = np.concatenate(c["proba"])
        entry = {"available": True, **score_predictions(y, pred, classes)}
        uniq, trial_pred = trial_vote(proba, c["classes_"], trial)
        entry["trial_accuracy"] = float(np.mean(trial_pred == trials.labels[uniq]))
        trial_subject = np.asarray(trials.subjects)[uniq]
        trial_hit = trial_pred == trials.labels[uniq]
        entry["per_subject_trial"] = {str(s): float(np.mean(trial_hit[trial_subject == s]))
                                      for s in dict.fromkeys(trial_subject)}
        entry["per_fold"] = c["fold_rows"]
        fold_accs = np.array([r["accuracy"] for r in c["fold_rows"]])
        entry["fold_accuracy_mean"], entry["fold_accuracy_std"] = float(fold_accs.mean()), float(fold_accs.std())
        subj = ws.subject_ids[np.concatenate([np.flatnonzero(np.isin(ws.trial_ids, f.test)) for f in folds])]
        entry["per_subject"] = {str(s): float(np.mean(pred[subj == s] == y[subj == s])) for s in dict.fromkeys(subj)}
        per_subj = np.array(list(entry["per_subject"].values()))
        entry["subject_accuracy_mean"], entry["subject_accuracy_std"] = float(per_subj.mean()), float(per_subj.std())
        entry["fit_seconds"] = round(c["fit_s"], 3)
        if name in shared:
            entry["fit"] = "the fitted ensemble's own member (identical settings and seed)"
        entry["predict_ms_per_window_batched"] = 1e3 * c["predict_s"] / max(len(y), 1)
        entry["single_window_latency"] = timing.get(name)
        if len(trial) > len(np.unique(trial)):
            from brave_sim.decode.evaluation.accumulation import summarise_accumulation
            entry["accumulation"] = summarise_accumulation(proba, c["classes_"], y, trial, window=window, step=step,
                                                           sfreq=trials.sfreq, tmin=tmin)
        results["models"][name] = entry
    results["_tsne_features"] = tsne  # arrays, removed before results.json is written
    if sweep_windows:
        results["sweep"] = window_sweep(trials, models, folds[:sweep_folds], sweep_windows, step, seed,
                                        model_params, by_subject, unavailable, log, reuse_members, progress)
    return results


@_quiet_mne
def window_sweep(trials: TrialSet, models, folds, windows, step, seed, model_params, by_subject,
                 unavailable=(), log=_log, reuse_members: bool = True, progress=None) -> dict:
    """Accuracy and single-window inference time of each model for each window length."""
    names = [n for n in models if n not in unavailable]
    shared = shared_members({n: models[n] for n in names}, model_params) if reuse_members else set()
    if shared:
        names = ["ensemble"] + [n for n in names if n != "ensemble"]
    out: dict[str, dict] = {name: {} for name in names}
    task = tasks_of(progress).task(len(windows) * len(folds) * len(names), "window sweep")
    for window in windows:
        window = int(window)
        if window > trials.data.shape[2]:
            log(f"sweep: window {window} is longer than a trial, skipped")
            task.advance(len(folds) * len(names))
            continue
        ws = window_set(trials, window, step)
        hits = {n: [] for n in names}
        latency: dict[str, dict] = {}
        for k, fold in enumerate(folds):
            train_rows, test_rows = np.isin(ws.trial_ids, fold.train), np.isin(ws.trial_ids, fold.test)
            assert_disjoint(fold, ws.trial_ids, ws.subject_ids, train_rows, test_rows, by_subject)
            fitted_ensemble = None
            for name in names:
                task.update(f"window sweep {window} · fold {k + 1}/{len(folds)} · {name}")
                if name in shared and fitted_ensemble is not None:
                    est = _FittedMember(fitted_ensemble, name)
                else:
                    est = models[name](trials.sfreq, trials.ch_names, seed + k, **model_params.get(name, {}))
                    _fit(est, ws.X[train_rows], ws.y[train_rows], ws.trial_ids[train_rows],
                         ws.subject_ids[train_rows], progress)
                    fitted_ensemble = est if name == "ensemble" else fitted_ensemble
                proba = _predict_proba(est, ws.X[test_rows], ws.subject_ids[test_rows])
                hits[name].append(np.asarray(est.classes_)[proba.argmax(1)] == ws.y[test_rows])
                if name not in latency:
                    latency[name] = time_single_window(est, ws.X[test_rows])
                task.advance()
        for name in names:
            out[name][str(window)] = {"accuracy": float(np.mean(np.concatenate(hits[name]))),
                                      "seconds": window / trials.sfreq, **latency[name]}
        log(f"sweep window {window}: " + " ".join(f"{n}={out[n][str(window)]['accuracy']:.2f}" for n in names))
    task.close()
    return out
