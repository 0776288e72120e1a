"""Early stopping of the deep members on held-out training subjects (issue 3, round 3)."""
import numpy as np
import pytest
import torch

from brave_sim.decode import BraveEnsemble, CNNClassifier
from brave_sim.decode.models.nets import _train, validation_split
from tests.decode.conftest import make_mi_windows


@pytest.fixture(scope="module")
def six_subjects():
    """Six modelled subjects (different seeds), 8 trials x 2 windows each."""
    parts = [make_mi_windows(n_trials_per_class=4, windows_per_trial=2, seed=s) for s in range(6)]
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    groups = np.concatenate([p[2] + 100 * s for s, p in enumerate(parts)])
    subjects = np.concatenate([np.full(len(p[1]), f"S{s}") for s, p in enumerate(parts)])
    return X, y, groups, subjects


def test_validation_split_holds_out_whole_subjects(six_subjects):
    _, y, groups, subjects = six_subjects
    val, by, held = validation_split(y, groups, subjects, 0.2, seed=3)
    assert by == "subject" and len(held) == 1
    assert set(subjects[val]) == set(held)
    assert not set(subjects[val]) & set(subjects[~val])


def test_validation_split_falls_back_to_whole_trials(six_subjects):
    _, y, groups, _ = six_subjects
    val, by, held = validation_split(y, groups, None, 0.2, seed=0)
    assert by == "trial"
    assert not set(groups[val]) & set(groups[~val])
    assert set(y[val]) == set(y) == set(y[~val])


@pytest.fixture(autouse=True)
def _one_thread():
    """_train called directly (not via a classifier) must not spread over every core."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _toy_module():
    torch.manual_seed(0)
    return CNNClassifier(n_filters=4, kernel=7, pool=20, stride=5)._build(16, 150, 2)


def test_best_epoch_weights_are_the_ones_kept(six_subjects):
    X, y, groups, subjects = six_subjects
    y_idx = np.unique(y, return_inverse=True)[1]
    val, _, _ = validation_split(y_idx, groups, subjects, 0.34, seed=0)
    Xs = X / X.std()
    module, curve = _train(_toy_module(), Xs[~val], y_idx[~val], 6, 16, 5e-3, 1e-3, 0,
                           val=(Xs[val], y_idx[val]), patience=None, val_metric="loss")
    assert len(curve) == 6
    best = int(np.argmin([c["loss"] for c in curve]))
    from brave_sim.decode.models.nets import _validate
    again = _validate(module, Xs[val], y_idx[val], torch.nn.CrossEntropyLoss(
        weight=torch.ones(2)))
    # the restored weights reproduce the best epoch's validation loss (balanced weights = 1)
    assert again["loss"] == pytest.approx(curve[best]["loss"], rel=1e-5)


def test_patience_stops_training_early(six_subjects):
    X, y, groups, subjects = six_subjects
    y_idx = np.unique(y, return_inverse=True)[1]
    val, _, _ = validation_split(y_idx, groups, subjects, 0.34, seed=0)
    # a huge learning rate makes the validation loss worsen after the first epochs
    _, curve = _train(_toy_module(), X[~val] / X.std(), y_idx[~val], 40, 16, 1.0, 0.0, 0,
                      val=(X[val] / X.std(), y_idx[val]), patience=2)
    best = int(np.argmin([c["loss"] for c in curve])) + 1
    assert len(curve) == best + 2 < 40


def test_member_reports_chosen_epoch_and_validation_subjects(six_subjects):
    X, y, groups, subjects = six_subjects
    cnn = CNNClassifier(n_filters=4, epochs=5, val_fraction=0.2, patience=3).fit(
        X, y, groups=groups, subject_ids=subjects)
    rep = cnn.training_report()
    assert rep["val_by"] == "subject" and len(rep["val_units"]) == 1
    assert 1 <= rep["best_epoch"] <= rep["epochs_run"] <= 5


def test_default_training_is_unchanged(six_subjects):
    """val_fraction=0 (the default) trains exactly as before: ids are ignored, weights equal."""
    X, y, groups, subjects = six_subjects
    a = CNNClassifier(n_filters=4, epochs=2).fit(X, y)
    b = CNNClassifier(n_filters=4, epochs=2).fit(X, y, groups=groups, subject_ids=subjects)
    np.testing.assert_array_equal(a.predict_proba(X[:8]), b.predict_proba(X[:8]))
    assert a.training_report() == {"best_epoch": 2, "epochs_run": 2, "max_epochs": 2}


def test_ensemble_early_stops_every_deep_fit_on_its_own_training_subjects(six_subjects):
    X, y, groups, subjects = six_subjects
    model = BraveEnsemble(members=("cnn", "rf"), epochs=4, cv=3, n_estimators=10, cnn_filters=4,
                          stack_cv="subject", val_fraction=0.2, patience=2).fit(
        X, y, groups=groups, subject_ids=subjects)
    final = model.fit_report_["final"]["cnn"]
    assert final["val_by"] == "subject" and set(final["val_units"]) <= set(subjects)
    oof = model.fit_report_["out_of_fold"]["cnn"]
    assert len(oof) == 3 and all(1 <= r["best_epoch"] <= r["epochs_run"] <= 4 for r in oof)
    assert "rf" not in model.fit_report_["final"]


def test_bad_early_stopping_settings_are_refused(six_subjects):
    X, y, groups, subjects = six_subjects
    with pytest.raises(ValueError, match="val_metric"):
        CNNClassifier(epochs=1, val_fraction=0.2, val_metric="auc").fit(X, y)
    with pytest.raises(ValueError, match="val_fraction"):
        CNNClassifier(epochs=1, val_fraction=1.5).fit(X, y)


def test_jitter_augmentation_is_seeded_and_off_by_default(six_subjects):
    X, y, _, _ = six_subjects
    plain = CNNClassifier(n_filters=4, epochs=2).fit(X, y).predict_proba(X[:8])
    off = CNNClassifier(n_filters=4, epochs=2, jitter_scale=0.0, jitter_noise=0.0).fit(X, y)
    np.testing.assert_array_equal(off.predict_proba(X[:8]), plain)
    a = CNNClassifier(n_filters=4, epochs=2, jitter_scale=0.2, jitter_noise=0.1).fit(X, y)
    b = CNNClassifier(n_filters=4, epochs=2, jitter_scale=0.2, jitter_noise=0.1).fit(X, y)
    np.testing.assert_array_equal(a.predict_proba(X[:8]), b.predict_proba(X[:8]))
    assert not np.allclose(a.predict_proba(X[:8]), plain)
    ens = BraveEnsemble(members=("cnn",), jitter_scale=0.2, jitter_noise=0.1)
    assert ens.make_member("cnn").jitter_noise == 0.1
