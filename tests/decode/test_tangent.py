"""The tangent-space member: the TS+LR baseline inside the ensemble, with per-subject re-centring."""
import numpy as np
import pytest

from brave_sim.decode.models.baselines import make_ts_lr
from brave_sim.decode.models.tangent import FILTER_BANK, TangentSpaceClassifier, band_covariances
from brave_sim.interfaces import CYTON_DAISY_SFREQ
from tests.decode.conftest import make_mi_windows


def test_broadband_member_is_the_ts_lr_baseline(mi_windows):
    X, y, _ = mi_windows
    member = TangentSpaceClassifier().fit(X, y)
    baseline = make_ts_lr().fit(X.astype(np.float64), y)
    # Two float paths to the same features (einsum re-centring vs pyriemann's TangentSpace),
    # then two lbfgs fits that stop at sklearn's tol=1e-4: on another CPU the rounding may stop
    # them an iteration apart, so probabilities agree to 1e-4, not to the last digits; another
    # feature map or reference would move them by 1e-2 or more.
    np.testing.assert_allclose(member.predict_proba(X), baseline.predict_proba(X.astype(np.float64)),
                               atol=1e-4)
    assert member.score(X, y) > 0.8


def test_subject_recentring_ignores_a_subjects_gain():
    """Re-centred per subject, a subject recorded 10x louder gets the same decisions; without
    re-centring the cohort reference sees a different subject."""
    Xa, ya, _ = make_mi_windows(8, 3, seed=2)
    Xb, yb, _ = make_mi_windows(8, 3, seed=3)
    X, y = np.concatenate([Xa, Xb]), np.concatenate([ya, yb])
    subjects = np.repeat(["a", "b"], [len(ya), len(yb)])
    Xt, _, _ = make_mi_windows(4, 3, seed=4)
    sub_t = np.full(len(Xt), "t")
    for recentre, same in (("subject", True), (None, False)):
        model = TangentSpaceClassifier(recentre=recentre).fit(X, y, subject_ids=subjects)
        quiet = model.predict_proba(Xt, subject_ids=sub_t)
        loud = model.predict_proba(10.0 * Xt, subject_ids=sub_t)
        assert np.allclose(quiet, loud, atol=1e-6) == same


def test_fitted_reference_decides_single_windows(mi_windows):
    X, y, _ = mi_windows
    model = TangentSpaceClassifier(recentre="subject", recentre_predict="fitted").fit(X, y)
    one = np.vstack([model.predict_proba(X[i:i + 1]) for i in range(6)])
    np.testing.assert_allclose(one, model.predict_proba(X[:6]), atol=1e-9)
    assert model.score(X, y) > 0.8


def test_band_covariances_put_a_rhythm_in_its_band():
    t = np.arange(150) / CYTON_DAISY_SFREQ
    X = np.zeros((1, 16, 150))
    X[0, 3] = np.sin(2 * np.pi * 10 * t)
    X[0, 5] = np.sin(2 * np.pi * 25 * t)
    C = band_covariances(X, CYTON_DAISY_SFREQ, FILTER_BANK, shrinkage=0.0)[0]
    power = np.diagonal(C, axis1=1, axis2=2)  # (band, channel)
    assert power[1, 3] > 100 * power[1, 5]   # 8-13 Hz holds the 10 Hz channel
    assert power[3, 5] > 100 * power[3, 3]   # 20-30 Hz holds the 25 Hz channel
    assert power[0, 3] > 0 and power[0, 5] > 0


def test_filter_bank_member_learns(mi_windows):
    X, y, _ = mi_windows
    model = TangentSpaceClassifier(bands=FILTER_BANK).fit(X, y)
    assert model.transform(X).shape == (len(X), len(FILTER_BANK) * 16 * 17 // 2)
    assert model.score(X, y) > 0.8


def test_bad_recentre_is_refused(mi_windows):
    X, y, _ = mi_windows
    with pytest.raises(ValueError, match="recentre"):
        TangentSpaceClassifier(recentre="cohort").fit(X, y)
