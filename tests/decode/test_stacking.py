"""Stacking grouped by subject, and the baseline members inside the ensemble."""
import numpy as np
import pytest

from brave_sim.decode import BraveEnsemble
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from tests.decode.conftest import make_mi_windows


@pytest.fixture(scope="module")
def three_subjects():
    parts = [make_mi_windows(6, 3, seed=s) for s in (5, 6, 7)]
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    groups = np.concatenate([p[2] + 1000 * k for k, p in enumerate(parts)])
    subjects = np.repeat(["s5", "s6", "s7"], [len(p[1]) for p in parts])
    return X, y, groups, subjects


def test_subject_stacking_folds_hold_whole_subjects(three_subjects):
    X, y, groups, subjects = three_subjects
    ens = BraveEnsemble(members=("ts", "csp"), cv=3, stack_cv="subject").fit(
        X, y, groups=groups, subject_ids=subjects)
    assert ens.stack_groups_ == "subject"
    for s in np.unique(subjects):  # every subject's windows are out-of-fold together
        assert len(set(ens.stack_fold_[subjects == s])) == 1
    assert len(set(ens.stack_fold_)) == 3


def test_trial_stacking_stays_the_default(three_subjects):
    X, y, groups, subjects = three_subjects
    ens = BraveEnsemble(members=("ts", "csp"), cv=3).fit(X, y, groups=groups, subject_ids=subjects)
    assert ens.stack_groups_ == "trial"
    assert any(len(set(ens.stack_fold_[subjects == s])) > 1 for s in np.unique(subjects))
    for g in np.unique(groups):
        assert len(set(ens.stack_fold_[groups == g])) == 1


def test_subject_stacking_without_subjects_falls_back_to_trials(three_subjects):
    X, y, groups, _ = three_subjects
    ens = BraveEnsemble(members=("ts", "rf"), cv=3, n_estimators=10, stack_cv="subject").fit(
        X, y, groups=groups)
    assert ens.stack_groups_ == "trial"


def test_baseline_members_stack_with_the_paper_members(three_subjects, tiny_params):
    X, y, groups, subjects = three_subjects
    ens = BraveEnsemble(ch_names=CYTON_DAISY_CHANNELS, members=("cnn", "rf", "ts", "csp"),
                        stack_cv="subject", **tiny_params).fit(X, y, groups=groups, subject_ids=subjects)
    P = ens.predict_proba(X[:12])
    assert P.shape == (12, 2) and np.allclose(P.sum(axis=1), 1)
    assert ens.oof_probabilities_.shape == (len(y), 8)
    assert set(ens.member_features(X[:5])) == {"cnn", "rf", "ts", "csp"}
    assert ens.score(X, y) > 0.8


def test_bad_stack_cv_is_refused(three_subjects):
    X, y, groups, _ = three_subjects
    with pytest.raises(ValueError, match="stack_cv"):
        BraveEnsemble(members=("ts", "csp"), stack_cv="window").fit(X, y, groups=groups)


def test_bundles_refuse_members_they_cannot_hold(three_subjects, tmp_path):
    from brave_sim.decode.bundle import save_bundle

    X, y, groups, _ = three_subjects
    ens = BraveEnsemble(members=("csp", "rf"), n_estimators=5, cv=2).fit(X, y, groups=groups)
    save_bundle(ens, tmp_path / "ok")  # every registered member is bundled now, csp included
    ens.members_["svm"] = ens.members_.pop("csp")  # a member no bundle knows how to hold
    with pytest.raises(BraveError, match="cannot be saved in a bundle"):
        save_bundle(ens, tmp_path / "b")
    assert not (tmp_path / "b").exists()
