"""Round 9's score rules for enrolled words (research only, not shipped): cohort normalisation and
leave-one-out agreement, on unit vectors made here; the shipped settings keep the plain cosine."""
import numpy as np

from brave_sim.voice.recognizers.enrolled import EnrolledWords, cohort_norm, leave_one_out, method_settings


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_cohort_norm_leaves_out_the_word_itself_and_the_excluded():
    centroids = _unit([[1.0, 0.0], [0.0, 1.0]])
    cohort = _unit([[1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    words = np.array(["a", "a", "c", "b"])
    mu, sd = cohort_norm(centroids, ["a", "b"], cohort, words)
    # "a" sees only c and b: cosines 0.707 and 0
    assert np.isclose(mu[0], np.sqrt(0.5) / 2) and np.isclose(sd[0], np.sqrt(0.5) / 2)
    mu, _ = cohort_norm(centroids, ["a", "b"], cohort, words, exclude=("c",))
    assert np.isclose(mu[0], 0.0) and np.isclose(mu[1], 0.0)   # b: only the two "a" rows, at cosine 0


def test_leave_one_out_is_high_for_agreeing_takes():
    tight = _unit([[1.0, 0.05], [1.0, -0.05], [1.0, 0.0]])
    spread = _unit([[1.0, 1.0], [1.0, -1.0], [1.0, 0.0]])
    got = leave_one_out(np.concatenate([tight, spread]), np.array(["t"] * 3 + ["s"] * 3), ["t", "s", "x"])
    assert got[0] > 0.99 > got[1] and got[2] == 1.0


def test_shipped_method_is_the_plain_cosine():
    settings = method_settings()
    assert settings.get("score", "cosine") == "cosine"
    rng = np.random.default_rng(0)
    windows = rng.normal(0, 1, (6, 9, 96)).astype(np.float32)
    m = EnrolledWords(["p", "q"], windows, ["p"] * 3 + ["q"] * 3)
    assert np.allclose(m.mu, 0.0) and np.allclose(m.sd, 1.0)
    assert np.all(np.abs(m.scores(windows[0])) <= 1.0 + 1e-6)
