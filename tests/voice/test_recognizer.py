"""The shipped recognisers on real clips of speakers never trained or tuned on."""
import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import CommandRecognizer, read_wav


def test_command_carries_kind_value_word(default_recognizer, heldout_clips):
    for path in heldout_clips("stop", 5):
        command = default_recognizer.recognize(read_wav(path))
        if command is not None and command.word == "stop":
            assert command.kind == "stop" and command.value is None
            break
    else:
        pytest.fail("no held-out 'stop' clip was recognised")


def test_silence_never_reaches_the_backend(default_recognizer):
    assert default_recognizer.recognize(np.zeros(16000, np.int16)) is None
    assert default_recognizer.last_word is None and default_recognizer.last_timing["asr_s"] < 1e-3


def test_recognizer_rejects_wrong_sample_format(default_recognizer):
    with pytest.raises(BraveError):
        default_recognizer.recognize(np.zeros(16000, np.float32))


def test_vocabulary_without_a_word_gives_no_command(default_recognizer, heldout_clips):
    from brave_sim.voice import Vocabulary
    from brave_sim.voice.vocabulary import DEFAULT_VOCABULARY
    vocab = Vocabulary({w: v for w, v in DEFAULT_VOCABULARY.items() if w != "yes"})
    rec = CommandRecognizer(vocabulary=vocab, vad=default_recognizer.vad)
    assert all(rec.recognize(read_wav(p)) is None or rec.last_word != "yes"
               for p in heldout_clips("yes", 4))
    assert any(default_recognizer.recognize(read_wav(p)) is not None and default_recognizer.last_word == "yes"
               for p in heldout_clips("yes", 4))   # the same clips give "yes" with the full vocabulary


def test_pocketsphinx_recognises_clear_words(heldout_clips):
    rec = CommandRecognizer("pocketsphinx")
    hits = [(c := rec.recognize(read_wav(p))) is not None and c.word == w
            for w in ("yes", "right") for p in heldout_clips(w, 4)]
    assert sum(hits) >= 5


def test_unknown_backend_and_missing_whisper_model_are_clear_errors(tmp_path):
    with pytest.raises(BraveError, match="unknown voice back-end"):
        CommandRecognizer("nope")
    with pytest.raises(BraveError, match="local faster-whisper model"):
        CommandRecognizer("whisper", model_dir=tmp_path / "absent")
    with pytest.raises(BraveError, match="fusion-embed"):   # the error names the shipped choices
        CommandRecognizer("kws")
