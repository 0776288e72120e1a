"""evaluate() hands each model its windows' subject ids (never labels), for per-subject
re-centring and for stacking folds of whole subjects."""
import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from brave_sim.decode.evaluation.evaluate import evaluate


class _SubjectProbe(ClassifierMixin, BaseEstimator):
    """Records the subject ids it is given; predicts the training majority."""

    seen: list = []

    def fit(self, X, y, groups=None, subject_ids=None):
        self.classes_ = np.unique(y)
        _SubjectProbe.seen.append(("fit", None if subject_ids is None else set(subject_ids)))
        return self

    def predict_proba(self, X, subject_ids=None):
        _SubjectProbe.seen.append(("predict", None if subject_ids is None else set(subject_ids)))
        P = np.zeros((len(X), len(self.classes_)))
        P[:, 0] = 1.0
        return P


def test_loso_folds_pass_train_and_test_subjects_apart(two_subject_trials):
    _SubjectProbe.seen = []
    evaluate(two_subject_trials, {"probe": lambda sfreq, ch, seed: _SubjectProbe()}, protocol="loso",
             n_folds=None, step=75, tsne_max_points=0, log=lambda m: None)
    subjects = set(map(str, two_subject_trials.subjects))
    fits = [s for kind, s in _SubjectProbe.seen if kind == "fit"]
    predicts = [s for kind, s in _SubjectProbe.seen if kind == "predict" and s is not None]
    assert len(fits) == len(subjects) and all(s is not None and len(s) == len(subjects) - 1 for s in fits)
    # the first prediction of each fold is the held-out batch: exactly the one unseen subject
    held = [s for s in predicts if len(s) == 1]
    assert {next(iter(s)) for s in held} == subjects
    for fit_subjects, test in zip(fits, held):
        assert not fit_subjects & test


def test_subject_stacked_ensemble_runs_in_evaluate(two_subject_trials):
    from brave_sim.decode.evaluation.evaluate import default_model_factories

    factories = default_model_factories()
    res = evaluate(two_subject_trials, {"ensemble": factories["ensemble"], "ts_lr": factories["ts_lr"]},
                   protocol="loso", n_folds=None, step=75, tsne_max_points=0, log=lambda m: None,
                   model_params={"ensemble": {"members": ("ts", "csp"), "stack_cv": "subject", "cv": 2}})
    entry = res["models"]["ensemble"]
    assert 0.0 <= entry["accuracy"] <= 1.0 and 0.0 <= entry["trial_accuracy"] <= 1.0
    assert set(entry["per_subject"]) == set(map(str, two_subject_trials.subjects))
