"""Early stopping inside evaluate: validation subjects come from the training fold only."""
import numpy as np

from brave_sim.decode.evaluation.datasets import TrialSet
from brave_sim.decode.evaluation.evaluate import default_model_factories, evaluate
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ
from tests.decode.conftest import make_mi_windows


def _modelled_cohort(n_subjects=6):
    """Whole 2 s trials of modelled mu-ERD subjects (not real EEG), 8 trials each."""
    data, labels, subjects = [], [], []
    for s in range(n_subjects):
        X, y, _ = make_mi_windows(n_trials_per_class=4, windows_per_trial=1, n_samples=250, seed=s)
        data.append(X)
        labels.append(y)
        subjects += [f"S{s:03d}"] * len(y)
    subjects = np.asarray(subjects)
    return TrialSet(np.concatenate(data), np.concatenate(labels), subjects, subjects,
                    tuple(CYTON_DAISY_CHANNELS), CYTON_DAISY_SFREQ, ("left", "right"))


def test_validation_subjects_never_include_a_test_subject():
    trials = _modelled_cohort()
    factories = default_model_factories()
    models = {k: factories[k] for k in ("ensemble", "cnn")}
    params = dict(members=("cnn", "rf"), epochs=3, cv=2, n_estimators=10, cnn_filters=4,
                  stack_cv="subject", val_fraction=0.25, patience=2)
    r = evaluate(trials, models, protocol="loso", n_folds=3, window=250, step=250,
                 model_params={"ensemble": params}, tsne_max_points=0, log=lambda m: None)
    assert r["models"]["cnn"].get("fit", "").startswith("the fitted ensemble")
    for fold_row, fold in zip(r["models"]["ensemble"]["per_fold"], r["folds"]):
        test_subjects = set(fold_row["fold"].split("+"))
        final = fold_row["training"]["final"]["cnn"]
        assert final["val_by"] == "subject" and final["val_units"]
        assert not set(final["val_units"]) & test_subjects
        assert set(final["val_units"]) <= set(r["subjects"]) - test_subjects
        assert 1 <= final["best_epoch"] <= final["epochs_run"] <= 3
        assert len(fold_row["training"]["out_of_fold"]["cnn"]) == 2
    cnn_rows = r["models"]["cnn"]["per_fold"]
    assert [row["training"] for row in cnn_rows] == [
        row["training"]["final"]["cnn"] for row in r["models"]["ensemble"]["per_fold"]]


def test_results_hold_per_subject_trial_vote_accuracy():
    trials = _modelled_cohort(4)
    factories = default_model_factories()
    r = evaluate(trials, {"csp_lda": factories["csp_lda"]}, protocol="loso", n_folds=2, window=125,
                 step=125, tsne_max_points=0, log=lambda m: None)
    entry = r["models"]["csp_lda"]
    assert set(entry["per_subject_trial"]) == set(r["subjects"])
    n = {s: int(np.sum(trials.subjects == s)) for s in r["subjects"]}
    pooled = sum(entry["per_subject_trial"][s] * n[s] for s in n) / sum(n.values())
    assert abs(pooled - entry["trial_accuracy"]) < 1e-9


def test_members_outside_the_ensemble_are_not_read_off_it():
    from brave_sim.decode.evaluation.evaluate import shared_members

    factories = default_model_factories()
    assert shared_members(factories, {"ensemble": {"members": ["cnn", "rf", "ts"]}}) == {"cnn", "rf"}
    assert shared_members(factories, {}) == {"lstm", "cnn", "rf"}
