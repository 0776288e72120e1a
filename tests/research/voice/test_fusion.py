"""The fusion back-end: pocketsphinx evidence, the shared-weight classifier, the shipped files."""
import json
import shutil

import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import CommandRecognizer, read_wav
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR
from research.voice.fusion import FEATURE_NAMES, FUSION_DIR, FusionModel, LogisticModel, candidate_features
from research.voice.sphinx_scores import SphinxEvidence

CLASSES = ["go", "no", "yes", UNKNOWN, SILENCE]


def _evidence(best="yes", garbage_best="yes", scores=None):
    return SphinxEvidence(n_frames=50, vocab_best=best, vocab_score=-30.0, vocab_posterior=0.9,
                          word_scores=scores if scores is not None else {"yes": -30.0, "no": -38.0},
                          garbage_best=garbage_best, garbage_score=-31.0, garbage_posterior=0.8)


@pytest.fixture(scope="module")
def fusion_recognizer():
    return CommandRecognizer("fusion")


def test_candidate_features_describe_each_word_in_turn():
    p = np.array([0.1, 0.1, 0.7, 0.05, 0.05])
    words, f = candidate_features(p, CLASSES, _evidence())
    assert words == ["go", "no", "yes"] and f.shape == (3, len(FEATURE_NAMES))
    col = {n: i for i, n in enumerate(FEATURE_NAMES)}
    assert f[2, col["kws_is_top"]] == 1 and f[:2, col["kws_is_top"]].sum() == 0
    assert f[2, col["ps_rel_score"]] == 0 and f[1, col["ps_rel_score"]] == -8.0
    assert f[0, col["ps_missing"]] == 1 and f[2, col["ps_missing"]] == 0
    assert f[2, col["ps_garbage_says_word"]] == 1 and f[0, col["ps_garbage_wins"]] == 0
    np.testing.assert_allclose(f[2, col["kws_logp_rival"]], np.log(0.1))
    # another English word winning the garbage grammar is visible on every candidate
    _, g = candidate_features(p, CLASSES, _evidence(garbage_best="table"))
    assert (g[:, col["ps_garbage_wins"]] == 1).all()


def test_fusion_model_round_trips_through_json_and_refuses_other_features():
    rng = np.random.default_rng(0)
    n = len(FEATURE_NAMES)

    def logistic(k):
        return LogisticModel(rng.normal(size=k), rng.random(k) + 0.5, rng.normal(size=k), 0.3)

    m = FusionModel(logistic(n), logistic(n + 1), threshold=0.7, feature_names=FEATURE_NAMES)
    x = rng.normal(size=(5, n))
    back = FusionModel.from_dict(json.loads(json.dumps(m.to_dict())), FEATURE_NAMES)
    assert back.best(x) == pytest.approx(m.best(x))
    j, p = m.best(x)
    assert j == int(np.argmax(m.ranker.probability(x))) and 0.0 <= p <= 1.0
    assert back.threshold == 0.7
    bad = m.to_dict()
    bad["feature_names"] = bad["feature_names"][:-1]
    with pytest.raises(BraveError, match="other features"):
        FusionModel.from_dict(bad, FEATURE_NAMES)


def test_fusion_recognises_unheard_speakers_and_rejects_other_speech(fusion_recognizer, heldout_clips):
    words = ("stop", "go", "up", "down", "left", "right", "yes", "no")
    hits = [(c := fusion_recognizer.recognize(read_wav(p))) is not None and c.word == w
            for w in words for p in heldout_clips(w, 2)]
    assert np.mean(hits) >= 0.75
    others = heldout_clips("_unknown_", 6) + heldout_clips("on", 3) + heldout_clips("off", 3)
    assert sum(fusion_recognizer.recognize(read_wav(p)) is not None for p in others) <= 2
    assert all(fusion_recognizer.recognize(read_wav(p)) is None for p in heldout_clips(SILENCE, 4))


def test_fusion_confidence_is_the_verified_probability(fusion_recognizer, heldout_clips):
    x = read_wav(heldout_clips("yes", 1)[0])
    command = fusion_recognizer.recognize(x)
    word, p = fusion_recognizer.backend.decide(fusion_recognizer.vad.trim(x))
    assert word in fusion_recognizer.backend.words and 0.0 <= p <= 1.0
    # pocketsphinx's running cepstral mean carries over from the previous utterance: close, not equal
    if command is not None:
        assert command.word == word and command.confidence == pytest.approx(p, abs=0.02)


def test_fusion_files_are_hash_checked(tmp_path):
    bad = tmp_path / "fusion"
    shutil.copytree(FUSION_DIR, bad)
    meta = json.loads((bad / "fusion.json").read_text())
    # the network is fusion-embed's fold nets, named relative to the fusion folder
    shutil.copytree(FUSION_EMBED_DIR, tmp_path / "fusion_embed")
    net = bad / meta["network"]
    net.write_bytes(net.read_bytes() + b"\0")
    with pytest.raises(BraveError, match="was altered: it does not match the hash"):
        CommandRecognizer("fusion", model_dir=bad)
    with pytest.raises(BraveError, match="no fusion model"):
        CommandRecognizer("fusion", model_dir=tmp_path / "absent")
