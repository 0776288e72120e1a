"""The fusion-embed back-end: candidate features, files loaded without pickle and hash-checked,
a real held-out `stop` recognised, noise rejected."""
import json
import shutil

import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import CommandRecognizer, read_wav
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.recognizers.fusion_embed import (FEATURE_NAMES, FUSION_EMBED_DIR, META_FILE, NETS_FILE, EmbedKwsFusion,
                                          candidate_features, network_candidate_features)

CLASSES = ["go", "no", "yes", UNKNOWN, SILENCE]


@pytest.fixture(scope="module")
def recognizer():
    return CommandRecognizer("fusion-embed")


def test_candidate_features_put_each_network_beside_the_other():
    emb = np.array([0.05, 0.05, 0.8, 0.05, 0.05])
    kws = np.array([[0.6, 0.1, 0.1, 0.1, 0.1], [0.2, 0.1, 0.5, 0.1, 0.1]])
    words, f = candidate_features(emb, kws, CLASSES)
    assert words == ["go", "no", "yes"] and f.shape == (3, len(FEATURE_NAMES))
    col = {n: i for i, n in enumerate(FEATURE_NAMES)}
    assert f[2, col["emb_is_top"]] == 1 and f[:2, col["emb_is_top"]].sum() == 0
    # the kws evidence is the mean of the nets' feature rows: "go" is top for one net of two
    assert f[0, col["kws_is_top"]] == 0.5 and f[2, col["kws_is_top"]] == 0.5
    np.testing.assert_allclose(f[0, col["kws_logp"]], (np.log(0.6) + np.log(0.2)) / 2)
    one = network_candidate_features(kws[0], CLASSES, entropy=False)
    _, f1 = candidate_features(emb, kws[:1], CLASSES)
    np.testing.assert_allclose(f1[:, len(FEATURE_NAMES) - 5:], one)
    # entropy is the same for every candidate and grows when the head is unsure
    _, flat = candidate_features(np.full(5, 0.2), kws, CLASSES)
    assert flat[0, col["emb_entropy"]] > f[0, col["emb_entropy"]] == f[1, col["emb_entropy"]]


def test_model_files_are_plain_numbers_and_hash_checked(tmp_path):
    meta = json.loads((FUSION_EMBED_DIR / META_FILE).read_text())
    assert tuple(meta["classifier"]["feature_names"]) == FEATURE_NAMES
    assert 0.0 < meta["classifier"]["threshold"] < 1.0
    assert not list(FUSION_EMBED_DIR.glob("*.pkl")) and not list(FUSION_EMBED_DIR.glob("*.pickle"))
    bad = tmp_path / "m"
    shutil.copytree(FUSION_EMBED_DIR, bad)
    (bad / NETS_FILE).write_bytes((bad / NETS_FILE).read_bytes()[:-1] + b"\0")
    with pytest.raises(BraveError, match="hash"):
        EmbedKwsFusion(model_dir=bad)
    with pytest.raises(BraveError, match="no fusion-embed model"):
        EmbedKwsFusion(model_dir=tmp_path / "nowhere")


def test_heldout_stop_recognised_and_noise_rejected(recognizer, heldout_clips):
    stops = [recognizer.recognize(read_wav(p)) for p in heldout_clips("stop", 3)]
    assert sum(c is not None and c.word == "stop" for c in stops) >= 2
    noise = [recognizer.recognize(read_wav(p)[:16000]) for p in heldout_clips("_silence_", 3)]
    assert all(c is None for c in noise)
    assert recognizer.recognize(np.zeros(16000, np.int16)) is None


def test_fusion_embed_ignores_words_outside_the_vocabulary():
    b = EmbedKwsFusion(words=["yes", "no"])
    assert set(b.words) - b._ignore == {"yes", "no"}
