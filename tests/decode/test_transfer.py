"""Transfer calibration: adapt() on a deliberately shifted wearer, and its refusals."""
import numpy as np
import pytest

from brave_sim.decode import BraveEnsemble
from brave_sim.decode.transfer import (METHODS, MIN_TRIALS_PER_CLASS, adapt, check_calibration,
                                       refit_meta)
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from tests.decode.conftest import make_mi_windows


def _shifted(X, seed=5):
    """The wearer's EEG seen through other electrode gains and a 3x larger amplitude."""
    gains = np.exp(np.random.default_rng(seed).uniform(-1.2, 1.2, X.shape[1]))
    return (3.0 * gains[None, :, None] * X).astype(np.float32)


@pytest.fixture(scope="module")
def cohort(tiny_params):
    parts = [make_mi_windows(10, 2, erd=0.8, seed=s) for s in (1, 2, 3, 4)]
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    groups = np.concatenate([p[2] + 1000 * i for i, p in enumerate(parts)])
    subjects = np.concatenate([np.full(len(p[1]), f"S{i}") for i, p in enumerate(parts)])
    return BraveEnsemble(members=("rf", "ts"), align="euclidean", ch_names=CYTON_DAISY_CHANNELS,
                         stack_cv="subject", **tiny_params).fit(X, y, groups=groups, subject_ids=subjects)


@pytest.fixture(scope="module")
def wearer():
    Xc, yc, gc = make_mi_windows(8, 2, erd=0.8, seed=21)
    Xt, yt, _ = make_mi_windows(15, 2, erd=0.8, seed=22)
    return _shifted(Xc), yc, gc, _shifted(Xt), yt


def test_recentring_on_the_wearer_undoes_a_gain_shift(cohort, wearer):
    Xc, yc, gc, Xt, yt = wearer
    acc = {m: np.mean(adapt(cohort, Xc, yc, m, groups=gc).predict(Xt) == yt) for m in METHODS}
    assert acc["none"] <= 0.75             # the cohort model is half lost on the shifted wearer
    assert acc["recentre"] >= acc["none"] + 0.15
    assert min(acc["recentre_meta"], acc["recentre_finetune"]) >= 0.8


def test_adapt_leaves_the_cohort_model_alone(cohort, wearer):
    Xc, yc, gc, Xt, _ = wearer
    before = cohort.predict_proba(Xt[:4])
    adapted = adapt(cohort, Xc, yc, "recentre_meta", groups=gc)
    np.testing.assert_array_equal(cohort.predict_proba(Xt[:4]), before)
    assert adapted.align_predict == "fitted" and adapted.adaptation_["method"] == "recentre_meta"
    assert not np.allclose(adapted.alignment_matrix_, cohort.alignment_matrix_)


def test_finetune_trains_only_the_heads(tiny_params, wearer):
    X, y, g = make_mi_windows(8, 2, seed=1)
    model = BraveEnsemble(members=("cnn",), align="euclidean", **tiny_params).fit(X, y, groups=g)
    Xc, yc, gc, _, _ = wearer
    adapted = adapt(model, Xc, yc, "recentre_finetune", groups=gc)
    old, new = model.members_["cnn"].module_, adapted.members_["cnn"].module_
    assert not np.allclose(old.head.weight.detach(), new.head.weight.detach())
    np.testing.assert_array_equal(old.spatial.weight.detach(), new.spatial.weight.detach())


def test_refit_meta_moves_towards_the_calibration_labels():
    from sklearn.linear_model import LogisticRegression

    rng = np.random.default_rng(0)
    p = rng.uniform(size=60)
    P = np.c_[p, 1 - p]   # one member's class probabilities
    y = np.where(p > 0.5, "left", "right")
    cohort_meta = LogisticRegression().fit(P, np.where(p > 0.5, "right", "left"))  # the wrong way
    new = refit_meta(cohort_meta, P, y, prior=1.0)
    assert np.mean(new.predict(P) == y) > 0.9 > 0.1 > np.mean(cohort_meta.predict(P) == y)
    # a strong prior (in trials) keeps the cohort's weights against 60 calibration trials
    assert np.mean(refit_meta(cohort_meta, P, y, prior=1000.0).predict(P) == y) < 0.1


def test_a_short_calibration_session_is_refused(cohort, wearer):
    Xc, yc, gc, _, _ = wearer
    keep = np.isin(gc, np.unique(gc)[:2 * (MIN_TRIALS_PER_CLASS - 1)])
    with pytest.raises(BraveError, match="too short to adapt on"):
        adapt(cohort, Xc[keep], yc[keep], "recentre", groups=gc[keep])
    with pytest.raises(BraveError, match="classes \\(idle\\)"):
        check_calibration(np.r_[yc, ["idle"]], ["left", "right"])
    with pytest.raises(BraveError, match="unknown"):
        adapt(cohort, Xc, yc, "magic", groups=gc)


def test_recentring_needs_an_aligned_model(tiny_params, wearer):
    X, y, g = make_mi_windows(6, 2, seed=1)
    model = BraveEnsemble(members=("rf",), **tiny_params).fit(X, y, groups=g)
    Xc, yc, gc, _, _ = wearer
    with pytest.raises(BraveError, match="align='euclidean'"):
        adapt(model, Xc, yc, "recentre", groups=gc)


def test_the_choice_by_cross_validation_picks_recentring_for_a_shifted_wearer(cohort, wearer):
    """The shifted wearer: the cohort model is half lost, any re-centring wins in the wearer's own
    folds, so the choice is an adaptation, never 'none'; every method is scored on every trial."""
    from brave_sim.decode.transfer import choose_method

    Xc, yc, gc, Xt, yt = wearer
    pick, scores = choose_method(cohort, Xc, yc, groups=gc)
    assert pick != "none" and scores[pick]["accuracy"] > scores["none"]["accuracy"]
    assert {s["n_trials"] for s in scores.values()} == {len(np.unique(gc))}


def test_the_choice_keeps_the_cohort_model_when_adapting_does_not_help(cohort):
    """A wearer just like the cohort: ties go to 'none', the first method, so an adaptation is
    chosen only when it does better in the wearer's own folds."""
    from brave_sim.decode.transfer import choose_method

    Xc, yc, gc = make_mi_windows(8, 2, erd=0.8, seed=31)
    pick, scores = choose_method(cohort, Xc, yc, groups=gc)
    assert scores[pick]["accuracy"] == max(s["accuracy"] for s in scores.values())
    tied = [m for m in scores if scores[m]["accuracy"] == scores[pick]["accuracy"]]
    assert pick == tied[0]                               # the earliest of the tied, "none" first


def test_folds_test_every_class_and_keep_trials_whole():
    from brave_sim.decode.transfer import selection_folds

    y = np.repeat(["left", "right"] * 7, 3)            # 14 trials of 3 windows, 7 a class
    groups = np.repeat(np.arange(14), 3)
    fold = selection_folds(y, groups, folds=3, seed=0)
    for g in range(14):
        assert len(set(fold[groups == g])) == 1
    for k in range(3):
        assert set(y[fold == k]) == {"left", "right"}


def test_a_session_too_short_to_cross_validate_is_refused():
    from brave_sim.decode.transfer import check_selectable

    y = np.array(["left"] * 5 + ["right"] * 5)          # enough to adapt on, not to choose
    check_calibration(y, ("left", "right"))
    with pytest.raises(BraveError, match="too short to choose its adaptation by 3-fold cross-validation"):
        check_selectable(y, ("left", "right"))
    check_selectable(np.array(["left"] * 6 + ["right"] * 6), ("left", "right"))
