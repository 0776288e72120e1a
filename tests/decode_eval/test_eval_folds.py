"""No trial (and, leaving subjects out, no subject) is ever on both sides of a split."""
import numpy as np
import pytest
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from brave_sim.decode.models.baselines import align_per_subject
from brave_sim.decode.evaluation.datasets import TrialSet, window_set
from brave_sim.decode.evaluation.evaluate import evaluate, make_folds
from brave_sim.errors import BraveError


def _check_folds(trials, folds, by_subject):
    ws = window_set(trials, 150, 25)
    tested = np.concatenate([f.test for f in folds])
    assert sorted(tested.tolist()) == list(range(len(trials)))  # every trial tested exactly once
    for fold in folds:
        train = np.isin(ws.trial_ids, fold.train)
        test = np.isin(ws.trial_ids, fold.test)
        assert not np.any(train & test)
        assert not set(ws.trial_ids[train]) & set(ws.trial_ids[test])
        if by_subject:
            assert not set(ws.subject_ids[train]) & set(ws.subject_ids[test])
        else:  # within: train and test come from the same one subject
            assert set(ws.subject_ids[train]) == set(ws.subject_ids[test]) and len(set(ws.subject_ids[test])) == 1


def test_within_folds_group_by_trial(two_subject_trials):
    folds = make_folds(two_subject_trials, "within", 5, seed=3)
    assert len(folds) == 15
    _check_folds(two_subject_trials, folds, by_subject=False)


@pytest.mark.parametrize("n_folds", [None, 2])
def test_loso_folds_group_by_subject(two_subject_trials, n_folds):
    folds = make_folds(two_subject_trials, "loso", n_folds, seed=1)
    assert len(folds) == (3 if n_folds is None else 2)
    _check_folds(two_subject_trials, folds, by_subject=True)


def test_loso_needs_two_subjects(two_subject_trials):
    t = two_subject_trials
    one = TrialSet(t.data[:10], t.labels[:10], t.subjects[:10], t.sources[:10], t.ch_names, t.sfreq, t.classes)
    with pytest.raises(BraveError):
        make_folds(one, "loso")


def _one_nearest_neighbour(sfreq, ch_names, seed):
    """Memorises windows by their channel log-variances, which overlapping windows of one trial
    share: it scores high only if windows of a test trial were trained on."""
    return make_pipeline(FunctionTransformer(lambda X: np.log(np.var(X, axis=2) + 1e-6)), KNeighborsClassifier(1))


def test_a_memoriser_is_at_chance_on_random_trial_labels(two_subject_trials):
    """Give every trial a random label: windows carry no class information, only trial identity.
    A 1-NN memoriser scores far above chance if windows of a test trial leaked into training
    (neighbouring windows share most of their samples); grouped folds keep it at chance."""
    t = two_subject_trials
    rng = np.random.default_rng(0)
    shuffled = TrialSet(t.data, rng.permutation(t.labels), t.subjects, t.sources, t.ch_names, t.sfreq, t.classes)
    res = evaluate(shuffled, {"memoriser": _one_nearest_neighbour}, protocol="within", n_folds=3, step=10,
                   tsne_max_points=0, log=lambda m: None)
    assert res["models"]["memoriser"]["accuracy"] < 0.65
    # ...while the same memoriser with windows split at random (the leak) scores far higher:
    ws = window_set(shuffled, 150, 10)
    rows = rng.permutation(len(ws.y))
    half = len(rows) // 2
    model = _one_nearest_neighbour(0, 0, 0).fit(ws.X[rows[:half]], ws.y[rows[:half]])
    assert model.score(ws.X[rows[half:]], ws.y[rows[half:]]) > 0.8


def test_alignment_is_per_subject_and_whitens(two_subject_trials):
    t = two_subject_trials
    X = t.data.astype(np.float64)
    aligned = align_per_subject(X, t.subjects, "euclidean")
    for s in set(t.subjects):
        rows = t.subjects == s
        covs = np.einsum("nct,ndt->ncd", aligned[rows], aligned[rows]) / X.shape[2]
        np.testing.assert_allclose(covs.mean(0), np.eye(X.shape[1]), atol=0.05)
    # a subject's aligned data does not depend on any other subject's data
    other = X.copy()
    other[t.subjects == "S003"] *= 7.0
    again = align_per_subject(other, t.subjects, "euclidean")
    rows = t.subjects == "S002"
    np.testing.assert_allclose(again[rows], aligned[rows], rtol=1e-6, atol=1e-9)


def test_a_member_read_off_the_ensemble_is_the_member_fitted_alone(two_subject_trials):
    """evaluate() scores lstm/cnn/rf from the fitted ensemble's members_; that must be the very
    model BraveEnsemble(members=(name,)) fits with the same settings and seed."""
    from brave_sim.decode import BraveEnsemble

    ws = window_set(two_subject_trials, 150, 75)
    train, test = ws.subject_ids != "S004", ws.subject_ids == "S004"
    settings = dict(n_estimators=10, epochs=1, cv=2, random_state=4)
    ensemble = BraveEnsemble(members=("lstm", "rf"), **settings).fit(ws.X[train], ws.y[train],
                                                                   groups=ws.trial_ids[train])
    for name in ("lstm", "rf"):
        alone = BraveEnsemble(members=(name,), **settings).fit(ws.X[train], ws.y[train])
        np.testing.assert_allclose(ensemble.members_[name].predict_proba(ws.X[test]),
                                   alone.predict_proba(ws.X[test]), atol=1e-6)
