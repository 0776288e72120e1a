"""The calibration protocol of `brave eval --calibration`: cohort -> adapt on the wearer -> score.

For each test subject, the model trained on the cohort is adapted (brave_sim.decode.transfer)
on that subject's calibration trials and scored on its test trials; the cohort never holds a
test subject. The baselines get the same data the same way: TS+LR and CSP+LDA trained on the
calibration trials alone, and TS+LR trained on the cohort (every subject re-centred on its own
mean covariance) with the test subject re-centred on its calibration trials' mean.
Scores are per trial (the mean of a trial's window probabilities decides it) and per window,
pooled and per subject (accuracy, balanced accuracy, trials, a 95% Wilson interval), with a
paired Wilcoxon test over subjects of every adapted ensemble against the best baseline.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from brave_sim.decode.evaluation.datasets import _SUBJECT_PATTERN, TrialSet, subject_of, window_set
from brave_sim.decode.transfer import METHODS, adapt, check_calibration, check_selectable, choose_method
from brave_sim.errors import BraveError
from brave_sim.progress import tasks_of

BASELINES = ("ts_lr_calibration", "csp_lda_calibration", "ts_lr_recentred")
#: The adaptation chosen per wearer by cross-validation on its own calibration trials, among
#: every method in transfer.METHODS ("none" first: an adaptation must beat the cohort model).
SELECTED = "selected"
#: Every `--adapt` name: the fixed methods, then the per-wearer choice.
ALL_METHODS = (*METHODS, SELECTED)


def ensemble_name(method: str) -> str:
    return f"ensemble_{method}"


# ---------------------------------------------------------------- subjects
def recording_subject(path: Path) -> str:
    """The subject of a recording: the id in its file (or folder) name, e.g. S051 in
    S051R04.edf, else the subject info in its header (his_id / id), else the file's stem."""
    path = Path(path)
    if _SUBJECT_PATTERN.search(path.name) or _SUBJECT_PATTERN.search(path.parent.name):
        return subject_of(path)
    try:
        import mne

        info = mne.io.read_raw(path, preload=False, verbose="error").info.get("subject_info") or {}
    except Exception:  # noqa: BLE001 - an unreadable header is reported when the file is loaded
        info = {}
    for key in ("his_id", "id"):
        if info.get(key) not in (None, "", 0):
            return str(info[key])
    return path.stem


def match_subjects(calibration_files, test_files, train_files=()) -> dict[str, dict]:
    """{subject: {"calibration": [files], "test": [files]}}; a BraveError for a subject with
    only one side, or a test subject that is also in the training cohort."""
    sides: dict[str, dict] = {}
    for side, files in (("calibration", calibration_files), ("test", test_files)):
        for f in files:
            sides.setdefault(recording_subject(f), {"calibration": [], "test": []})[side].append(Path(f))
    lonely_cal = sorted(s for s, v in sides.items() if not v["test"])
    lonely_test = sorted(s for s, v in sides.items() if not v["calibration"])
    if lonely_cal:
        raise BraveError(f"the --calibration files of subject(s) {', '.join(lonely_cal)} have no "
                         f"--test files of the same subject.")
    if lonely_test:
        raise BraveError(f"the --test files of subject(s) {', '.join(lonely_test)} have no "
                         f"--calibration files of the same subject.")
    cohort = {recording_subject(f) for f in train_files}
    leaked = sorted(cohort & set(sides))
    if leaked:
        raise BraveError(f"subject(s) {', '.join(leaked)} are in --train and in --test; the cohort "
                         f"must not hold the wearer it is calibrated to.")
    return sides


def with_subjects(trials: TrialSet, subject_of_file: dict) -> TrialSet:
    """The TrialSet with each trial's subject taken from `subject_of_file` (keyed by resolved
    source path, as the trials' relative or absolute sources are looked up)."""
    subjects = np.asarray([subject_of_file.get(str(Path(s).resolve()), subj)
                           for s, subj in zip(trials.sources, trials.subjects)], dtype=object)
    return TrialSet(trials.data, trials.labels, subjects, trials.sources, trials.ch_names,
                    trials.sfreq, trials.classes)


def check_sessions(calibration: TrialSet, test: TrialSet, classes, methods=()) -> None:
    """Every test subject's calibration trials are enough to adapt on, and to cross-validate
    the choice of adaptation when `methods` holds SELECTED (before any training)."""
    check = check_selectable if SELECTED in methods else check_calibration
    for s in dict.fromkeys(map(str, test.subjects)):
        rows = np.asarray(calibration.subjects).astype(str) == s
        try:
            check(calibration.labels[rows], classes, np.flatnonzero(rows))
        except BraveError as exc:
            raise BraveError(f"subject {s}: {exc}") from None


# ---------------------------------------------------------------- one fold
def transfer_fold(*args, **kwargs) -> dict:
    """`_transfer_fold` with MNE's per-fit log lines (CSP prints several) silenced."""
    from brave_sim.decode.evaluation.evaluate import _quiet_mne

    return _quiet_mne(_transfer_fold)(*args, **kwargs)


def _transfer_fold(cohort: TrialSet, calibration: TrialSet, test: TrialSet, ensemble_factory,
                  ensemble_params: dict | None = None, methods=METHODS, window: int = 500,
                  step: int = 500, seed: int = 0, progress=None, log=lambda m: None) -> dict:
    """Train on `cohort`, adapt per test subject, score. Returns {subject: {model: trial and
    window predictions}} for `summarise`."""
    from brave_sim.decode.models.baselines import align_per_subject, alignment_matrix, make_csp_lda, make_ts_lr
    from brave_sim.decode.evaluation.evaluate import _fit
    from brave_sim.metrics.decisions import trial_vote

    classes = tuple(cohort.classes)
    test_subjects = list(dict.fromkeys(map(str, test.subjects)))
    if set(test_subjects) & set(map(str, cohort.subjects)):
        raise BraveError("a test subject is in the training cohort.")
    check_sessions(calibration, test, classes, methods)
    wc = window_set(cohort, window, step)
    task = tasks_of(progress).task(2 + len(test_subjects), "training the cohort ensemble")
    params = {**(ensemble_params or {}), "align": "euclidean"}
    ensemble = ensemble_factory(cohort.sfreq, cohort.ch_names, seed, **params)
    _fit(ensemble, wc.X, wc.y, wc.trial_ids, wc.subject_ids, progress)
    task.advance(description="training the cohort TS+LR")
    ts_cohort = make_ts_lr(seed=seed).fit(align_per_subject(wc.X.astype(np.float64), wc.subject_ids), wc.y)
    task.advance()
    out: dict[str, dict] = {}
    for s in test_subjects:
        task.update(f"adapting to {s}")
        cal = _subset(calibration, s)
        tst = _subset(test, s)
        c, t = window_set(cal, window, step), window_set(tst, window, step)
        Xc, Xt = c.X.astype(np.float64), t.X.astype(np.float64)
        proba, chosen = {}, {}
        for method in methods:
            if method == SELECTED:
                pick, cv = choose_method(ensemble, Xc, c.y, groups=c.trial_ids, seed=seed)
                chosen = {"method": pick, "cross_validation": cv}
                if ensemble_name(pick) in proba:   # that method's adapted model is scored already
                    proba[ensemble_name(method)] = proba[ensemble_name(pick)]
                    continue
                method_to_fit = pick
            else:
                method_to_fit = method
            model = adapt(ensemble, Xc, c.y, method_to_fit, groups=c.trial_ids, seed=seed)
            proba[ensemble_name(method)] = (model.predict_proba(Xt), model.classes_)
        for name, make in (("ts_lr_calibration", lambda: make_ts_lr(seed=seed)),
                           ("csp_lda_calibration", make_csp_lda)):
            est = make().fit(Xc, c.y)
            proba[name] = (est.predict_proba(Xt), est.classes_)
        M = alignment_matrix(Xc)
        proba["ts_lr_recentred"] = (ts_cohort.predict_proba(np.einsum("ij,njt->nit", M, Xt)),
                                    ts_cohort.classes_)
        out[s] = {}
        for name, (p, cls) in proba.items():
            uniq, trial_pred = trial_vote(p, cls, t.trial_ids)
            out[s][name] = {"window_true": t.y.astype(str), "window_pred": np.asarray(cls)[p.argmax(1)].astype(str),
                            "trial_true": tst.labels[uniq].astype(str), "trial_pred": trial_pred.astype(str),
                            "n_calibration_trials": int(len(cal))}
            if name == ensemble_name(SELECTED):
                out[s][name]["chosen"] = chosen
        log(f"{s}: " + " ".join(f"{n}={np.mean(v['trial_true'] == v['trial_pred']):.2f}"
                                for n, v in out[s].items()))
        task.advance()
    task.close()
    return out


def _subset(trials: TrialSet, subject: str) -> TrialSet:
    rows = np.asarray(trials.subjects).astype(str) == subject
    return TrialSet(trials.data[rows], trials.labels[rows], trials.subjects[rows], trials.sources[rows],
                    trials.ch_names, trials.sfreq, trials.classes)


# ---------------------------------------------------------------- scores
def summarise(per_subject: dict, classes, primary: str | None = None) -> dict:
    """Pooled and per-subject scores of every model, paired tests against the best baseline, and
    how many subjects each adapted ensemble leaves above, level with or below no calibration.
    primary: the headline model (default: the per-wearer choice where it was run, else
    recentre_meta)."""
    from scipy.stats import wilcoxon

    from brave_sim.decode.evaluation.evaluate import score_predictions
    from brave_sim.metrics.episode import wilson_interval

    subjects = list(per_subject)
    names = list(per_subject[subjects[0]])
    models = {}
    for name in names:
        rows = [per_subject[s][name] for s in subjects]
        cat = lambda key: np.concatenate([r[key] for r in rows])  # noqa: E731
        trial = score_predictions(cat("trial_true"), cat("trial_pred"), classes)
        entry = {"accuracy": trial["accuracy"], "balanced_accuracy": trial["balanced_accuracy"],
                 "kappa": trial["kappa"], "confusion": trial["confusion"],
                 "n_trials": trial["n_windows"], "trial_accuracy": trial["accuracy"],
                 "window_accuracy": float(np.mean(cat("window_true") == cat("window_pred"))),
                 "n_windows": int(len(cat("window_true"))), "per_subject": {}}
        for s, r in zip(subjects, rows):
            hits = int(np.sum(r["trial_true"] == r["trial_pred"]))
            n = int(len(r["trial_true"]))
            sc = score_predictions(r["trial_true"], r["trial_pred"], classes)
            entry["per_subject"][s] = {"accuracy": hits / n, "balanced_accuracy": sc["balanced_accuracy"],
                                       "n_trials": n, "n_calibration_trials": r["n_calibration_trials"],
                                       "wilson_95": list(wilson_interval(hits, n))}
            if "chosen" in r:
                entry["per_subject"][s]["chosen"] = r["chosen"]
        accs = np.array([v["accuracy"] for v in entry["per_subject"].values()])
        entry["subject_accuracy_mean"], entry["subject_accuracy_std"] = float(accs.mean()), float(accs.std())
        models[name] = entry
    baselines = [n for n in BASELINES if n in models]
    best = max(baselines, key=lambda n: models[n]["accuracy"]) if baselines else None
    paired = {}
    for name in names:
        if best is None or name in BASELINES:
            continue
        a = np.array([models[name]["per_subject"][s]["accuracy"] for s in subjects])
        b = np.array([models[best]["per_subject"][s]["accuracy"] for s in subjects])
        diff = a - b
        p = float(wilcoxon(a, b).pvalue) if np.any(diff != 0) and len(subjects) > 1 else 1.0
        paired[name] = {"against": best, "mean_difference": float(diff.mean()), "wilcoxon_p": p,
                        "better": int(np.sum(diff > 0)), "worse": int(np.sum(diff < 0)),
                        "ties": int(np.sum(diff == 0))}
    if primary is None:
        primary = ensemble_name(SELECTED) if ensemble_name(SELECTED) in models else ensemble_name("recentre_meta")
    out = {"protocol": "calibration", "classes": list(classes), "primary": primary,
           "best_baseline": best, "subjects": subjects, "models": models, "paired": paired}
    none = ensemble_name("none")
    if none in models:
        out["vs_uncalibrated"] = {name: _against(models[name], models[none], subjects) for name in names
                                  if name.startswith("ensemble_") and name != none}
    if ensemble_name(SELECTED) in models:
        picks = [models[ensemble_name(SELECTED)]["per_subject"][s]["chosen"]["method"] for s in subjects]
        out["chosen_methods"] = {m: picks.count(m) for m in dict.fromkeys(picks)}
    return out


def _against(model: dict, reference: dict, subjects) -> dict:
    """Subjects whose trial accuracy ends above, level with, or below `reference`'s."""
    diff = np.array([model["per_subject"][s]["accuracy"] - reference["per_subject"][s]["accuracy"]
                     for s in subjects])
    return {"above": int(np.sum(diff > 1e-12)), "level": int(np.sum(np.abs(diff) <= 1e-12)),
            "below": int(np.sum(diff < -1e-12)), "share_at_or_above": float(np.mean(diff >= -1e-12)),
            "mean_difference": float(diff.mean())}


# ---------------------------------------------------------------- from files
def evaluate_calibration(train_files, calibration_files, test_files, event_map: dict, load_kw: dict,
                         ensemble_factory, ensemble_params: dict | None = None, methods=METHODS,
                         window: int = 500, step: int = 500, seed: int = 0, progress=None,
                         log=lambda m: None) -> dict:
    """`brave eval --train ... --calibration ... --test ...`: match subjects, load, check the
    calibration sessions (all before any training), run one fold, summarise."""
    from brave_sim.decode.evaluation.datasets import load_trials

    sides = match_subjects(calibration_files, test_files, train_files)
    subject_of_file = {str(Path(f).resolve()): s for s, v in sides.items()
                       for f in v["calibration"] + v["test"]}
    calibration = with_subjects(load_trials(calibration_files, event_map, progress=progress, **load_kw),
                                subject_of_file)
    test = with_subjects(load_trials(test_files, event_map, progress=progress, **load_kw), subject_of_file)
    check_sessions(calibration, test, tuple(dict.fromkeys(event_map.values())), methods)
    cohort = load_trials(train_files, event_map, progress=progress, **load_kw)
    for name, ts in (("--calibration", calibration), ("--test", test)):
        if ts.ch_names != cohort.ch_names or abs(ts.sfreq - cohort.sfreq) > 1e-6:
            raise BraveError(f"the {name} recordings have other channels or another rate than the "
                             f"--train ones.")
    n = min(ts.data.shape[2] for ts in (cohort, calibration, test))  # cut all to the shortest trial
    cohort, calibration, test = (_cut(ts, n) for ts in (cohort, calibration, test))
    if window > cohort.data.shape[2]:
        raise BraveError(f"--window {window} is longer than the trials ({cohort.data.shape[2]} samples).")
    check_sessions(calibration, test, cohort.classes, methods)
    per_subject = transfer_fold(cohort, calibration, test, ensemble_factory, ensemble_params, methods,
                                window, step, seed, progress, log)
    results = summarise(per_subject, cohort.classes)
    results.update(window=window, step=step, sfreq=cohort.sfreq, ch_names=list(cohort.ch_names),
                   methods=list(methods), seed=seed,
                   n_cohort_trials=int(len(cohort)), cohort_subjects=sorted(set(map(str, cohort.subjects))))
    return results


def _cut(trials: TrialSet, n: int) -> TrialSet:
    return TrialSet(trials.data[:, :, :n], trials.labels, trials.subjects, trials.sources,
                    trials.ch_names, trials.sfreq, trials.classes)
