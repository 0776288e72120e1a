"""The online filters: chunking never changes the output, and the response is as designed."""
import numpy as np
import pytest
from scipy import signal

from brave_sim.eeg.filters import StreamingFilter


def test_chunked_equals_one_pass():
    rng = np.random.default_rng(0)
    x = rng.normal(0, 20, (16, 3000)) + 200  # a DC offset, as electrodes have
    one = StreamingFilter(125, 16).process(x)
    f = StreamingFilter(125, 16)
    cuts = np.unique(np.r_[0, rng.integers(0, 3000, 40), 3000])
    parts = np.concatenate([f.process(x[:, a:b]) for a, b in zip(cuts, cuts[1:])], 1)
    assert np.max(np.abs(one - parts)) < 1e-9


def _gain_db(f, freq, n=125 * 60):
    t = np.arange(n) / 125
    y = f.process(np.sin(2 * np.pi * freq * t)[None])[0]
    tail = y[n // 2:]
    return 20 * np.log10(np.sqrt(2) * tail.std())


@pytest.mark.parametrize("edge", [0.5, 45.0])
def test_minus_3db_points(edge):
    f = StreamingFilter(125, 1, notch=None)
    assert abs(20 * np.log10(f.frequency_response([edge])[0]) + 3.01) < 0.05
    assert abs(_gain_db(StreamingFilter(125, 1, notch=None), edge) + 3.0) < 0.3
    assert abs(_gain_db(StreamingFilter(125, 1, notch=None), 10.0)) < 0.1


@pytest.mark.parametrize("mains", [50.0, 60.0])
def test_notch_depth(mains):
    f = StreamingFilter(125, 1, notch=mains, band=(0.5, 45.0) if mains == 50 else (0.5, 58.0))
    assert _gain_db(f, mains) < -40
    assert abs(_gain_db(StreamingFilter(125, 1, notch=mains), 20.0)) < 0.2


def test_nan_does_not_poison_state():
    f = StreamingFilter(125, 2)
    x = np.random.default_rng(1).normal(size=(2, 500))
    x[0, 100] = np.nan
    y = f.process(x)
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(f.process(x[:, :10] * 0 + 1)))


def test_is_a_sixth_order_butterworth():
    f = StreamingFilter(125, 1, notch=None)
    z, p, k = signal.sos2zpk(f.sos)
    assert len(p) == 12  # 6 poles per band edge (scipy's order convention)


def test_every_chunk_is_bit_identical_to_scipy_sosfilt_with_carried_zi():
    """The filter calls sosfilt's C routine with its state kept in that routine's layout: each
    chunk's output and the state must equal the public sosfilt's exactly (the reference episodes
    depend on it), NaN chunks and empty chunks included."""
    rng = np.random.default_rng(3)
    filt = StreamingFilter(125.0, 16)
    zi = np.zeros((filt.sos.shape[0], 16, 2))
    for k in range(200):
        x = (rng.normal(size=(16, int(rng.integers(0, 20)))) * 30).astype(np.float32)
        if k == 40 and x.size:
            x[3, 0] = np.nan
        y = filt.process(x)
        if x.shape[1]:
            want, zi = signal.sosfilt(filt.sos, np.nan_to_num(x.astype(float), nan=0.0), axis=1, zi=zi)
            assert y.dtype == want.dtype and np.array_equal(y, want)
    assert np.array_equal(filt._zi, zi)
