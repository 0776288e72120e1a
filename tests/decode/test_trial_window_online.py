"""A whole-trial model (4 s = 500-sample windows) runs in the online decoder at 15 Hz."""
import numpy as np

from brave_sim.decode import BraveEnsemble, save_bundle
from brave_sim.decode.online import OnlineDecoder
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, Chunk
from tests.decode.conftest import make_mi_windows


def test_500_sample_bundle_decides_at_15_hz_over_a_sliding_window(tmp_path, tiny_params):
    X, y, groups = make_mi_windows(n_trials_per_class=6, windows_per_trial=1, n_samples=500, seed=4)
    model = BraveEnsemble(ch_names=CYTON_DAISY_CHANNELS, **tiny_params).fit(X, y, groups=groups)
    save_bundle(model, tmp_path / "trial")
    decoder = OnlineDecoder.from_bundle(tmp_path / "trial", engine="onnx")
    assert decoder.window == 500
    stream = np.concatenate(list(X[:3]), axis=1)  # 12 s of modelled EEG
    decisions = []
    for s in range(0, stream.shape[1], 5):
        t = (s + 5) / 125.0
        decoder.push(Chunk(stream[:, s:s + 5], np.arange(s, s + 5) / 125.0, {}))
        d = decoder.decide(t)
        if d is not None:
            decisions.append(d)
    # none before the 4 s window is full, then 15 per second of stream
    assert decisions[0].t >= 4.0 - 1e-9
    span = decisions[-1].t - decisions[0].t
    assert abs(len(decisions) - (15 * span + 1)) <= 2
    # onnxruntime on the live window gives the Python path's probabilities
    window = stream[:, -500:][None]
    p_onnx = decoder.engine.predict_proba(window)
    np.testing.assert_allclose(p_onnx, model.predict_proba(window), atol=1e-5)
