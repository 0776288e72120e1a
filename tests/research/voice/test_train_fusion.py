"""The fusion's training: the shared-weight classifier and its false-accept threshold rule."""
import numpy as np

from brave_sim.voice.dataset import SILENCE
from research.voice.fusion import FEATURE_NAMES
from research.voice.train_fusion import decisions, figures, fit_classifier, fused_best, pick_threshold


def test_classifier_learns_to_rank_and_reject_on_separable_evidence():
    """Two words; the spoken one has the higher first feature; other speech has both low."""
    rng = np.random.default_rng(3)
    n_w, rows, ys, folders = 2, [], [], []
    for i in range(300):
        kind = i % 3  # 0: word 0 said, 1: word 1 said, 2: other speech
        f = rng.normal(size=(n_w, len(FEATURE_NAMES))) * 0.3
        if kind < 2:
            f[kind, 0] += 3.0
        rows.append(f)
        ys.extend(float(kind == w) for w in range(n_w))
        folders.append(["a", "b", "_unknown_"][kind])
    X, y = np.concatenate(rows), np.asarray(ys)
    m = fit_classifier(X, y, n_w)
    best, p = fused_best(m, X, n_w)
    said = np.array([f != "_unknown_" for f in folders])
    assert np.mean((best % n_w)[said] == np.array([0 if f == "a" else 1 for f in folders])[said]) > 0.95
    assert p[said].min() > p[~said].max() - 0.2 and p[said].mean() > p[~said].mean() + 0.5


def test_threshold_rule_holds_false_accepts_and_is_the_lowest():
    rng = np.random.default_rng(2)
    folders = list(rng.choice(["yes", "no", "_unknown_", "on", SILENCE], size=500))
    words = ["yes", "no"]
    best_rows = np.arange(500) * 2 + rng.integers(0, 2, size=500)
    clip = np.repeat(np.arange(500), 2)
    best_word, best_p = decisions(best_rows, rng.random(500), clip, words, 500)
    assert best_word[0] == words[best_rows[0] % 2]
    th = pick_threshold(best_word, best_p, folders, 0.02)
    f = figures(best_word, best_p, folders, th)
    assert f["fa_unknown"] <= 0.02 and f["fa_silence"] <= 0.02
    lower = figures(best_word, best_p, folders, th - 0.005)
    assert lower["fa_unknown"] > 0.02 or lower["fa_silence"] > 0.02
