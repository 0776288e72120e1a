"""The shipped BC-ResNet's penultimate layer as an enrolment space (research.voice.bcresnet_space):
fixed-size finite features of real clips, deterministic, the classifier's very input, the
back-end's softmax unchanged by the added output, and the shipped file untouched.

Clips: the development folder's kws_split "val" speakers (never trained on by bcresnet)."""
import json

import numpy as np
import pytest

from brave_sim.hashing import file_sha256
from brave_sim.voice import read_wav
from brave_sim.voice.dataset import speaker_of
from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.recognizers.bcresnet import BCRESNET_DIR, META_FILE, NET_FILE, BCResNetSpotter
from brave_sim.voice.vad import SileroVAD
from research.voice.bcresnet_space import PENULTIMATE, BCResNetFeatures


@pytest.fixture(scope="module")
def features():
    return BCResNetFeatures()


@pytest.fixture(scope="module")
def clips(speech_dir):
    """word -> VAD-trimmed int16 speech of the first n clips of the kws_split val speakers."""
    val = set(json.loads(KWS_SPLIT.read_text())["speakers"]["val"])
    vad = SileroVAD()

    def pick(word: str, n: int):
        files = [f for f in sorted((speech_dir / word).glob("*.wav")) if speaker_of(f) in val]
        out = [vad.trim(read_wav(f)) for f in files]
        return [s for s in out if s is not None and len(s)][:n]
    return pick


def test_features_are_fixed_size_finite_and_deterministic(features, clips):
    for s in clips("yes", 2) + clips("stop", 2):
        f = features(s)
        assert f.shape == (48,) and f.dtype == np.float32 and np.isfinite(f).all()
        assert (f >= 0).all() and f.max() > 0        # a mean of ReLU outputs, not all dead
        np.testing.assert_array_equal(f, features(s.copy()))
    a, b = features(clips("yes", 1)[0]), features(clips("stop", 1)[0])
    assert not np.allclose(a, b)


def test_takes_of_one_word_lie_closer_than_two_words(features, clips):
    unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)
    a = unit(np.array([features(s) for s in clips("yes", 3)]))
    b = unit(np.array([features(s) for s in clips("stop", 3)]))
    within = np.mean([x[i] @ x[j] for x in (a, b) for i in range(3) for j in range(i + 1, 3)])
    between = float(np.mean(a @ b.T))
    assert within > between + 0.1       # ~0.90 against ~0.48 on these clips


def test_the_added_output_leaves_the_softmax_as_the_back_end_gives_it(features, clips):
    spotter = BCResNetSpotter()
    assert features.classes == spotter.classes
    for s in clips("go", 2) + clips("no", 2):
        probs, _ = features.both(s)
        np.testing.assert_allclose(probs, spotter.probabilities(s), rtol=0, atol=1e-7)


def test_the_tensor_is_the_classifiers_input(features, clips):
    import onnx
    from onnx import numpy_helper

    model = onnx.load(str(BCRESNET_DIR / NET_FILE))
    init = {t.name: numpy_helper.to_array(t) for t in model.graph.initializer}
    conv = next(n for n in model.graph.node if n.op_type == "Conv" and n.input[1] == "net.classifier.weight")
    producer = {o: n for n in model.graph.node for o in n.output}
    x = conv.input[0]
    while producer[x].op_type == "Unsqueeze":   # (B, 48) -> (B, 48, 1, 1) before the 1 x 1 conv
        x = producer[x].input[0]
    assert x == PENULTIMATE and producer[x].op_type == "ReduceMean"
    w, bias = init["net.classifier.weight"][:, :, 0, 0], init["net.classifier.bias"]
    for s in clips("left", 2):
        probs, f = features.both(s)
        z = w @ f + bias
        np.testing.assert_allclose(np.exp(z - z.max()) / np.exp(z - z.max()).sum(), probs, atol=1e-5)


def test_the_shipped_network_file_is_not_changed(features):
    meta = json.loads((BCRESNET_DIR / META_FILE).read_text())
    assert file_sha256(BCRESNET_DIR / NET_FILE) == meta["sha256"][NET_FILE]
    assert [o.name for o in __import__("onnx").load(str(BCRESNET_DIR / NET_FILE)).graph.output] == ["probs"]


def test_enrol_eval_caches_the_bcresnet_space_apart(tmp_path, monkeypatch, clips):
    from research.voice import enrol_eval

    monkeypatch.setattr(enrol_eval, "CACHE", tmp_path / "embedding")
    monkeypatch.setattr(enrol_eval, "CACHE_BCRESNET", tmp_path / "bcresnet")
    items = [("yes", "a", clips("yes", 1)[0]), ("_noise_", "", np.zeros(16000, np.int16))]
    ev = enrol_eval.evidence(items, "t", with_default=False, space="bcresnet")
    assert ev["windows"].shape == (2, 1, 48) and ev["length"][0] > 0 and ev["length"][1] == 0
    assert list((tmp_path / "bcresnet").glob("t_*.npz")) and not (tmp_path / "embedding").exists()
    np.testing.assert_allclose(ev["windows"][0, 0], BCResNetFeatures()(SileroVAD().trim(items[0][2])), atol=1e-6)
