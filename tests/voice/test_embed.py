"""Google's speech embedding (openwakeword's ONNX files) and the trained head fusion-embed reads."""
import json
import shutil

import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import read_wav
from brave_sim.voice.recognizers.embed_head import EMBED_DIR, META_FILE, WEIGHTS_FILE, EmbedHead
from brave_sim.voice.speech_embedding import (UTTERANCE_SAMPLES, SpeechEmbedding, fit_to_length,
                                              n_embeddings, openwakeword_models_dir)


@pytest.fixture(scope="module")
def embedding():
    return SpeechEmbedding()


def test_embedding_shapes_and_determinism(embedding, heldout_clips):
    clip = fit_to_length(read_wav(heldout_clips("stop", 1)[0]))
    assert clip.shape == (UTTERANCE_SAMPLES,) and clip.dtype == np.int16
    mel = embedding.melspectrogram(clip[None])
    assert mel.shape == (1, int(np.ceil(UTTERANCE_SAMPLES / 160 - 3)), 32)
    one = embedding.embed(clip[None])
    assert one.shape == (1, n_embeddings(UTTERANCE_SAMPLES), 96) == (1, 9, 96)
    noise = (np.random.default_rng(0).normal(0, 300, UTTERANCE_SAMPLES)).astype(np.int16)
    both = embedding.embed(np.stack([noise, clip]))
    np.testing.assert_allclose(both[1], one[0], rtol=1e-4, atol=1e-4)   # batching changes nothing
    np.testing.assert_array_equal(embedding.embed(clip[None]), one)   # deterministic
    assert np.abs(both[0] - both[1]).mean() > 0.1                     # and it does depend on the audio


def test_fit_to_length_centres_and_crops():
    short = np.full(8000, 1000, np.int16)
    out = fit_to_length(short)
    assert out.shape == (UTTERANCE_SAMPLES,) and np.flatnonzero(out)[[0, -1]].tolist() == [8000, 15999]
    long = np.zeros(40000, np.int16)
    long[30000:31000] = 5000
    cropped = fit_to_length(long)
    assert len(cropped) == UTTERANCE_SAMPLES and np.count_nonzero(cropped) == 1000


def test_embedding_takes_int16_only(embedding):
    with pytest.raises(BraveError):
        embedding.melspectrogram(np.zeros((1, 16000), np.float32))


def test_missing_model_file_is_one_sentence(tmp_path):
    shutil.copy(openwakeword_models_dir() / "melspectrogram.onnx", tmp_path)
    with pytest.raises(BraveError) as err:
        SpeechEmbedding(tmp_path)
    msg = str(err.value)
    assert "embedding_model.onnx" in msg and "openwakeword" in msg and "\n" not in msg
    with pytest.raises(BraveError, match="no embed head"):
        EmbedHead(tmp_path)


def test_missing_package_is_one_sentence(monkeypatch):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "openwakeword" else real(name, *a))
    with pytest.raises(BraveError, match="openwakeword==0.5.1"):
        openwakeword_models_dir()


def test_shipped_head_loads_without_pickle_and_checks_its_hash(tmp_path):
    from safetensors.numpy import load_file
    state = load_file(str(EMBED_DIR / WEIGHTS_FILE))         # plain arrays, no pickle
    meta = json.loads((EMBED_DIR / META_FILE).read_text())
    assert (EMBED_DIR / WEIGHTS_FILE).stat().st_size < 2_000_000
    assert state["mean"].shape == (9, 96) and meta["classes"][-2:] == ["_unknown_", "_silence_"]
    head = EmbedHead()
    p = head.probabilities(np.zeros((2, 9, 96), np.float32))
    assert p.shape == (2, len(head.classes)) and np.allclose(p.sum(1), 1.0)
    shutil.copy(EMBED_DIR / META_FILE, tmp_path)
    state["mean"] = state["mean"] + 1.0
    from safetensors.numpy import save_file
    save_file(state, str(tmp_path / WEIGHTS_FILE))
    with pytest.raises(BraveError, match="hash"):
        EmbedHead(tmp_path)
