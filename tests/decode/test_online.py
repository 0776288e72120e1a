"""OnlineDecoder: decision rate, threshold + hysteresis, faults -> idle, bundles, adaptation."""
import numpy as np
import pytest

from brave_sim.decode.online import OnlineDecoder
from brave_sim.interfaces import Chunk
from tests.decode.conftest import make_mi_windows

FS = 125.0


def _stream(n_seconds=3, seed=5):
    X, y, _ = make_mi_windows(4, 1, seed=seed)
    data = np.concatenate(list(X), axis=1)[:, : int(n_seconds * FS)]
    return data


def _feed(decoder, data, chunk=5, t0=0.0, faults_at=()):
    out = []
    for i in range(0, data.shape[1], chunk):
        block = data[:, i:i + chunk]
        ts = t0 + (i + np.arange(block.shape[1])) / FS
        decoder.push(Chunk(block, ts, {"nan": 1} if i in faults_at else {}))
        d = decoder.decide(ts[-1])
        if d is not None:
            out.append(d)
    return out


def test_nothing_before_a_full_window_then_fifteen_per_second(fitted_tiny):
    dec = OnlineDecoder(fitted_tiny)
    data = _stream(3)
    first = _feed(dec, data[:, :145])
    assert first == []
    rest = _feed(dec, data[:, 145:], t0=145 / FS)
    seconds = (data.shape[1] - 145) / FS
    assert abs(len(rest) / seconds - 15) <= 1.5
    assert all(d.label in ("left", "right", "idle") and d.latency_s > 0 for d in rest)
    assert all(abs(sum(d.probabilities.values()) - 1) < 1e-6 for d in rest)


def test_one_decision_per_sample_when_asked(fitted_tiny):
    dec = OnlineDecoder(fitted_tiny, decision_rate_hz=None)
    decisions = _feed(dec, _stream(2), chunk=1)
    assert len(decisions) == 2 * int(FS) - 150 + 1


def test_hysteresis_stops_chatter(fitted_tiny):
    noisy = [0.45, 0.56, 0.48, 0.57, 0.44, 0.55, 0.52, 0.47]
    plain = OnlineDecoder(fitted_tiny, threshold=0.5, hysteresis=0.0)
    sticky = OnlineDecoder(fitted_tiny, threshold=0.5, hysteresis=0.1)

    def labels(dec, ps):
        return [dec._choose(np.array([p, 1 - p])) for p in ps]  # p = P(left)

    def switches(seq):
        return sum(a != b for a, b in zip(seq, seq[1:]))

    assert switches(labels(plain, noisy)) >= 4
    assert labels(sticky, noisy) == ["idle"] * len(noisy)  # never clears threshold + h
    # enter above threshold + h, hold down to threshold - h, leave below it
    dec = OnlineDecoder(fitted_tiny, threshold=0.7, hysteresis=0.1)
    assert labels(dec, [0.75, 0.85, 0.65, 0.61, 0.55, 0.75]) == \
        ["idle", "left", "left", "left", "idle", "idle"]


def test_faulty_chunk_makes_output_idle_until_a_clean_window(fitted_tiny):
    dec = OnlineDecoder(fitted_tiny, decision_rate_hz=None, threshold=0.5, hysteresis=0.0)
    data = _stream(5)
    data[:, 200] = np.nan
    decisions = _feed(dec, data, chunk=1, faults_at=(250,))
    times = np.array([d.t for d in decisions])
    idle_zone = (times >= 200 / FS) & (times < (250 + 150) / FS)
    assert all(d.action == 0 and d.confidence == 0 for d, z in zip(decisions, idle_zone) if z)
    after = [d for d, t in zip(decisions, times) if t >= (250 + 150) / FS]
    assert after and all(d.probabilities for d in after)


def test_ica_matrix_is_applied_per_chunk(fitted_tiny):
    M = np.eye(16)
    M[0] = 0.0  # drop Fp1
    dec = OnlineDecoder(fitted_tiny, ica_matrix=M)
    data = _stream(2)
    _feed(dec, data[:, :150], chunk=150)
    np.testing.assert_allclose(dec._buffer, (M @ data[:, :150]).astype(np.float32), atol=1e-4)


def test_bundle_decoder_onnx_and_python_agree(tiny_bundle):
    onnx_dec = OnlineDecoder.from_bundle(tiny_bundle, engine="onnx")
    py_dec = OnlineDecoder.from_bundle(tiny_bundle, engine="python")
    assert onnx_dec.engine is not None and py_dec.engine is None
    data = _stream(2)
    a, b = _feed(onnx_dec, data), _feed(py_dec, data)
    assert len(a) == len(b) > 0
    for x, y in zip(a, b):
        assert x.label == y.label
        assert abs(x.probabilities["left"] - y.probabilities["left"]) < 1e-5


def test_meta_adaptation_moves_towards_the_corrected_label(fitted_tiny):
    dec = OnlineDecoder(fitted_tiny, adaptation="meta", meta_learning_rate=0.5)
    window = make_mi_windows(1, 1, seed=9)[0][0]
    before = dec._probabilities(window[None])[0][0]
    for _ in range(10):
        assert dec.adapt(window, "left")
    assert dec._probabilities(window[None])[0][0] > before
    assert not OnlineDecoder(fitted_tiny).adapt(window, "left")  # switched off by default


def test_recentre_adaptation_runs_and_needs_an_aligned_model(fitted_tiny, mi_windows, tiny_params):
    from brave_sim.decode import BraveEnsemble

    dec = OnlineDecoder(fitted_tiny, adaptation="recentre")
    assert _feed(dec, _stream(2) * 3.0)  # a gain change: the running alignment absorbs it
    assert not np.allclose(dec._recentre, fitted_tiny.alignment_matrix_)
    X, y, _ = mi_windows
    plain = BraveEnsemble(members=("rf",), n_estimators=5).fit(X, y)
    with pytest.raises(ValueError, match="align"):
        OnlineDecoder(plain, adaptation="recentre")


@pytest.mark.parametrize("engine", ["onnx", "python"])
def test_batch_probabilities_are_the_per_decision_ones(tiny_bundle, engine):
    dec = OnlineDecoder.from_bundle(tiny_bundle, engine=engine)
    X, _, _ = make_mi_windows(2, 2, seed=9)
    batch = dec.probabilities_of(X)
    one_by_one = np.vstack([dec._probabilities(x[None])[0] for x in X])
    assert batch.shape == (len(X), len(dec.classes))
    # a batch of 8 and a batch of 1 may take different float32 GEMM kernels (ONNX Runtime's
    # and torch's choice depends on the CPU): equal to 1e-5, as the ONNX export is checked
    assert np.allclose(batch, one_by_one, atol=1e-5)
