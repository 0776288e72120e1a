"""Session adaptation from yes/no corrections: it must fix a biased decoder, stay per episode,
and refuse labels that are not classes. The decoder only ever gets the verdict on its own
output (the test's user knows the truth, the decoder does not)."""
import copy

import numpy as np
import pytest

from brave_sim.decode.adaptation import SessionAdapter, band_power_features
from brave_sim.decode.models.ensemble import mirror_permutation
from brave_sim.decode.online import OnlineDecoder
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, Chunk
from tests.decode.conftest import make_mi_windows

FS = 125.0


def _mirrored_session():
    """A user whose hemispheres come out swapped for this model: every decision biased.
    (Trials 13-24 of the training set's generator: same mixing, new trials.)"""
    X, y, _ = make_mi_windows(24, 4, seed=0)
    X, y = X[96:], y[96:]
    return X[:, mirror_permutation(CYTON_DAISY_CHANNELS)], y


def _decide(dec, x, t):
    dec.push(Chunk(x, t + np.arange(x.shape[1]) / FS, {}))
    return dec.decide(t + 10.0)


def _session(dec, X, y, label_until):
    """Stream windows one decision each; the user says yes / no on the first `label_until`."""
    right = []
    for i, (x, truth) in enumerate(zip(X, y)):
        d = _decide(dec, x, 20.0 * i)
        if i < label_until:
            dec.adapt(x, d.label, accepted=d.label == truth)
        else:
            right.append(d.label == truth)
    return float(np.mean(right))


@pytest.fixture()
def make(fitted_tiny):
    def build(adaptation="session", **options):
        return OnlineDecoder(fitted_tiny, threshold=0.5, hysteresis=0.0, adaptation=adaptation,
                             session_options=options or None)
    return build


def test_corrections_fix_a_biased_decoder(make):
    X, y = _mirrored_session()
    order = np.random.default_rng(0).permutation(len(y))
    X, y = X[order], y[order]
    plain = _session(make(None), X, y, label_until=48)
    adapted = _session(make("session", warmup=10), X, y, label_until=48)
    assert plain < 0.4  # the bias is real: the model reads left as right
    assert adapted > plain + 0.3


def test_a_rejection_lowers_the_rejected_class_only(make):
    dec = make("session", warmup=0, min_labels=1, min_each=0)
    X, _ = _mirrored_session()
    for x in X[:5]:
        _decide(dec, x, 0.0)
    x = X[0]
    p = dec._probabilities(x[None])[0]
    before = dec.session.adjust(p, dec.session.features_of(x, p))
    assert dec.adapt(x, "left", accepted=False)
    after = dec.session.adjust(p, dec.session.features_of(x, p))
    assert after[dec.classes.index("left")] < before[dec.classes.index("left")]


def test_meta_rule_reads_a_rejection_as_not_this_class(fitted_tiny):
    dec = OnlineDecoder(fitted_tiny, adaptation="meta", meta_learning_rate=0.5)
    x = make_mi_windows(1, 1, seed=9)[0][0]
    k = dec.classes.index("left")
    before = dec._probabilities(x[None])[0][k]
    for _ in range(5):
        assert dec.adapt(x, "left", accepted=False)
    assert dec._probabilities(x[None])[0][k] < before


def test_state_is_per_episode(make, tiny_bundle):
    from brave_sim.loop import parts

    X, y = _mirrored_session()
    loaded = make("session", warmup=5)
    first = copy.copy(loaded)
    first.reset()
    _session(first, X, y, label_until=30)
    assert first.session.n_labels == 30 and first.session.W is not None
    second = copy.copy(loaded)
    second.reset()
    assert second.session is not first.session and second.session.n_labels == 0
    assert loaded.session.n_labels == 0
    first.reset()
    assert first.session.n_labels == 0 and first.session.W is None
    # the loop's own copy of a cached bundle decoder starts clean each episode
    a = parts._fresh_decoder(OnlineDecoder, tiny_bundle, {"adaptation": "session"})
    a.session.add(np.full(3, 1 / 3), np.zeros(16), "left", True)
    b = parts._fresh_decoder(OnlineDecoder, tiny_bundle, {"adaptation": "session"})
    assert b.session is not a.session and b.session.n_labels == 0


def test_bad_labels_and_windows_are_refused(make):
    dec = make("session")
    x = make_mi_windows(1, 1, seed=3)[0][0]
    with pytest.raises(ValueError, match="not one of"):
        dec.adapt(x, "up")
    with pytest.raises(ValueError, match="shaped"):
        dec.adapt(x[:, :100], "left")
    bad = x.copy()
    bad[0, 5] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        dec.adapt(bad, "left")
    with pytest.raises(ValueError, match="features"):
        SessionAdapter(["left", "right"], features="colour")
    with pytest.raises(ValueError, match="adaptation"):
        make("sometimes")


def test_no_labels_leave_the_bundle_output_unchanged(make):
    X, _ = _mirrored_session()
    plain, adapted = make(None), make("session", balance=False)
    for i, x in enumerate(X[:20]):
        a, b = _decide(plain, x, 20.0 * i), _decide(adapted, x, 20.0 * i)
        assert a.label == b.label
        assert abs(a.probabilities["left"] - b.probabilities["left"]) < 1e-9


def test_one_kind_of_verdict_alone_changes_nothing(make):
    X, y = _mirrored_session()
    dec = make("session", warmup=0, balance=False)
    for i, x in enumerate(X[:30]):
        d = _decide(dec, x, 20.0 * i)
        assert not dec.adapt(x, d.label, accepted=False)  # only "no": no refit (min_each)
    assert dec.session.W is None and dec.session.n_labels == 30


def test_balance_undoes_a_bias_without_labels(make):
    """A session the model reads as almost always "right" (C4 three times as strong as in
    training: no ERD there, so never "left"): re-centring its output on the session's own mean
    gives "left" back; no label is used."""
    from tests.decode.conftest import C4

    X, y, _ = make_mi_windows(24, 4, seed=0)
    X, y = X[96:].copy(), y[96:]
    X[:, C4] *= 3.0
    order = np.random.default_rng(1).permutation(len(y))
    X, y = X[order], y[order]
    plain = _session(make(None), X, y, label_until=0)
    balanced = _session(make("session", warmup=10), X, y, label_until=0)
    assert plain < 0.6
    assert balanced > plain + 0.15


def test_band_power_features_are_log_variances():
    x = np.random.default_rng(0).standard_normal((16, 150)) * np.arange(1, 17)[:, None]
    f = band_power_features(x)
    assert f.shape == (16,) and np.all(np.diff(f) > 0)


def test_biased_session_figures(make):
    """The numbers behind test_corrections_fix_a_biased_decoder, checked both ways round."""
    X, y = _mirrored_session()
    X_plain, y_plain = make_mi_windows(24, 4, seed=0)[0][96:], make_mi_windows(24, 4, seed=0)[1][96:]
    assert _session(make(None), X_plain, y_plain, label_until=0) > 0.7  # unbiased: it decodes
    assert _session(make(None), X, y, label_until=0) < 0.3               # mirrored: it inverts


def test_gate_rule_holds_still_where_the_user_keeps_saying_no(make):
    X, y = _mirrored_session()
    dec = make("session", rule="gate", warmup=5, min_labels=5)
    for i, (x, truth) in enumerate(zip(X[:40], y[:40])):
        d = _decide(dec, x, 20.0 * i)
        if d.label != "idle":
            dec.adapt(x, d.label, accepted=d.label == truth)
    later = [_decide(dec, x, 20.0 * (40 + i)).label for i, x in enumerate(X[40:])]
    assert later.count("idle") > len(later) / 2  # mirrored: most movements it would make are wrong
