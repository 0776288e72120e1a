"""The grown keyword-spotting ensemble: files agree with each other, threshold rule holds."""
import json

import numpy as np

from research.voice.backends import RESEARCH_MODELS_DIR as MODELS_DIR
from research.voice.grow_kws import tune_threshold_on


def test_shipped_onnx_is_the_mean_of_the_nets_in_safetensors():
    import torch

    from research.voice.kws import KeywordSpotter
    from brave_sim.voice.features import N_FRAMES, N_MELS
    from research.voice._kws_net import KeywordEnsemble
    from research.voice.grow_kws import load_ensemble

    nets, meta = load_ensemble(MODELS_DIR)
    assert len(nets) == meta["n_nets"] == json.loads((MODELS_DIR / "kws.json").read_text())["n_nets"]
    x = np.random.default_rng(0).normal(-6, 2, size=(2, N_MELS, N_FRAMES)).astype(np.float32)
    with torch.no_grad():
        want = KeywordEnsemble(nets).eval()(torch.from_numpy(x)).numpy()
    got = KeywordSpotter()._session.run(None, {"logmel": x})[0]
    np.testing.assert_allclose(got, want, atol=1e-4)


def test_threshold_keeps_false_accepts_on_other_speech_and_noise_under_the_limit():
    classes = ["yes", "no", "_unknown_", "_silence_"]
    rng = np.random.default_rng(1)
    proba = rng.dirichlet(np.ones(4), size=600).astype(np.float32)
    folders = list(rng.choice(["yes", "no", "_unknown_", "on", "_silence_"], size=600))
    passed = rng.random(600) > 0.1
    th = tune_threshold_on(proba, folders, passed, classes, max_fa=0.02)
    accepted = (proba.max(1) >= th) & (proba.argmax(1) < 2) & passed
    for mask in (np.isin(folders, ["_unknown_", "on"]), np.asarray(folders) == "_silence_"):
        assert accepted[mask].sum() <= 0.02 * mask.sum()
    lower = (proba.max(1) >= th - 0.01) & (proba.argmax(1) < 2) & passed
    if th > 0.30:  # the lowest such threshold: one step lower breaks the limit somewhere
        assert any(lower[m].sum() > 0.02 * m.sum()
                   for m in (np.isin(folders, ["_unknown_", "on"]), np.asarray(folders) == "_silence_"))
