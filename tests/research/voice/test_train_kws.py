"""The keyword spotter's training: the rejection threshold holds the false-accept limit."""
import numpy as np


def test_threshold_tuning_keeps_false_accepts_on_other_speech_under_the_limit():
    from research.voice.train_kws import tune_threshold

    classes = ["yes", "no", "_unknown_", "_silence_"]
    rng = np.random.default_rng(0)
    proba = rng.dirichlet(np.ones(4), size=400)
    y = rng.integers(0, 4, size=400)
    th = tune_threshold(proba, y, classes, max_fa=0.02)
    accepted = (proba.max(1) >= th) & (proba.argmax(1) < 2)
    negative = y == 2
    assert (accepted & negative).sum() <= 0.02 * negative.sum()
    if th > 0.30:  # and it is the lowest such threshold
        lower = (proba.max(1) >= th - 0.01) & (proba.argmax(1) < 2)
        assert (lower & negative).sum() > 0.02 * negative.sum()
