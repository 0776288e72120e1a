"""The bcresnet back-end: shipped small and hash-checked, registered by name, hears real command
words of speakers it never trained on and rejects noise.

The clips are the development folder's kws_split "val" speakers (threshold tuning only, never
trained on) and validation noise files, so the tests take no look at the test speakers."""
import json
import shutil

import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import CommandRecognizer, read_wav
from brave_sim.voice.dataset import SILENCE, UNKNOWN, noise_part, speaker_of
from brave_sim.voice.recognizers import BACKENDS, KWS_SPLIT
from brave_sim.voice.recognizers.bcresnet import BCRESNET_DIR, META_FILE, NET_FILE, BCResNetSpotter
from brave_sim.voice.vocabulary import DEFAULT

SENTENCE = "was altered: it does not match the hash it was recorded with"


@pytest.fixture(scope="module")
def recognizer():
    return CommandRecognizer("bcresnet")


@pytest.fixture(scope="module")
def val_clips(speech_dir):
    val = set(json.loads(KWS_SPLIT.read_text())["speakers"]["val"])

    def pick(folder: str, n: int):
        files = sorted((speech_dir / folder).glob("*.wav"))
        if folder == SILENCE:
            return [f for f in files if noise_part(f, 0) == "val"][:n]
        return [f for f in files if speaker_of(f) in val][:n]
    return pick


def test_shipped_model_is_small_onnx_with_every_vocabulary_word():
    meta = json.loads((BCRESNET_DIR / META_FILE).read_text())
    assert (BCRESNET_DIR / NET_FILE).stat().st_size < 1_000_000
    assert meta["classes"] == sorted(DEFAULT.words) + [UNKNOWN, SILENCE]
    assert 0.0 < meta["threshold"] < 1.0
    assert not [p for p in BCRESNET_DIR.iterdir() if p.suffix in (".pkl", ".pickle", ".pt")]
    assert "bcresnet" in BACKENDS


def test_a_changed_network_is_refused_in_one_sentence(tmp_path):
    bad = tmp_path / "bcresnet"
    shutil.copytree(BCRESNET_DIR, bad)
    (bad / NET_FILE).write_bytes((bad / NET_FILE).read_bytes()[:-1] + b"\1")
    with pytest.raises(BraveError, match=SENTENCE) as err:
        BCResNetSpotter(model_dir=bad)
    assert str(err.value).count(". ") == 0 and str(err.value).endswith(".")
    with pytest.raises(BraveError, match="no bcresnet model"):
        BCResNetSpotter(model_dir=tmp_path / "nowhere")


def test_real_command_words_of_unheard_speakers_are_heard(recognizer, val_clips):
    words = ("stop", "go", "yes", "no", "left", "right")
    heard = [(w, recognizer.recognize(read_wav(p))) for w in words for p in val_clips(w, 2)]
    assert len(heard) == 12
    # the shipped threshold hears ~70-75 % of the calibration speakers' words (bcresnet.json); a broken net ~0
    assert sum(c is not None and c.word == w for w, c in heard) >= 8


def test_noise_and_silence_are_rejected(recognizer, val_clips):
    noise = [recognizer.recognize(read_wav(p)[:16000]) for p in val_clips(SILENCE, 4)]
    assert len(noise) == 4 and all(c is None for c in noise)
    assert recognizer.recognize(np.zeros(16000, np.int16)) is None
    rng = np.random.default_rng(0)
    assert recognizer.recognize((rng.standard_normal(16000) * 300).astype(np.int16)) is None


def test_words_outside_the_vocabulary_are_never_answered(val_clips):
    b = BCResNetSpotter(words=["yes", "no"])
    assert set(b.words) - b._ignore == {"yes", "no"}
    for p in val_clips("stop", 2):
        word, _ = b.transcribe(read_wav(p))
        assert word in (None, "yes", "no")


def test_its_look_is_a_rates_file_a_measured_voice_can_name():
    """docs/results/voice/bcresnet_test2/voice_eval.json (the shipped network's look) read as `voice.kind = "measured"`
    reads it: the eight real words at their measured rows, each row a distribution."""
    from pathlib import Path

    from brave_sim.sim.voice_model import load_voice_rates

    path = Path(__file__).resolve().parents[2] / "docs/results/voice/bcresnet_test2/voice_eval.json"
    assert json.loads(path.read_text())["backend"] == "bcresnet"
    rates = load_voice_rates(path)
    assert set(rates.measured) == {"down", "go", "left", "no", "right", "stop", "up", "yes"}
    for word in DEFAULT.words:
        words, p = rates.outcomes[word]
        assert abs(sum(p) - 1.0) < 1e-9 and len(words) == len(p)
