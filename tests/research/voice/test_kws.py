"""The research keyword spotter `kws` on real clips of speakers never trained or tuned on."""
import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import CommandRecognizer, read_wav

WORDS = ("stop", "go", "up", "down", "left", "right", "yes", "no")


def test_kws_recognises_command_words_of_unheard_speakers(kws_recognizer, heldout_clips):
    results = []
    for word in WORDS:
        for path in heldout_clips(word, 3):
            command = kws_recognizer.recognize(read_wav(path))
            results.append(command is not None and command.word == word)
            if command is not None:
                assert 0.0 <= command.confidence <= 1.0 and command.latency_s > 0
    assert len(results) == 3 * len(WORDS)
    assert np.mean(results) >= 0.75


def test_kws_rejects_other_words_and_noise(kws_recognizer, heldout_clips):
    others = heldout_clips("_unknown_", 8) + heldout_clips("on", 4) + heldout_clips("off", 4)
    noise = heldout_clips("_silence_", 12)
    accepted_speech = sum(kws_recognizer.recognize(read_wav(p)) is not None for p in others)
    accepted_noise = sum(kws_recognizer.recognize(read_wav(p)) is not None for p in noise)
    assert accepted_speech <= 3
    assert accepted_noise == 0


def test_espeak_words_outside_the_real_set(kws_recognizer):
    """Words no recording holds, said by espeak-ng voice variants the network never heard."""
    from brave_sim.voice.channel import ClipPicker
    picker = ClipPicker("espeak", seed=1)
    words = ("elbow", "fingers", "grip", "pinch", "open", "point")
    hits = [(c := kws_recognizer.recognize(picker.audio(w)[0])) is not None and c.word == w for w in words]
    assert sum(hits) >= 4


def test_kws_without_a_model_is_a_clear_error(kws_recognizer, tmp_path):
    with pytest.raises(BraveError, match="no keyword-spotting model"):
        CommandRecognizer("kws", model_dir=tmp_path)


def test_vocabulary_without_a_word_gives_no_command(kws_recognizer, heldout_clips):
    from brave_sim.voice import Vocabulary
    from brave_sim.voice.vocabulary import DEFAULT_VOCABULARY
    vocab = Vocabulary({w: v for w, v in DEFAULT_VOCABULARY.items() if w != "yes"})
    rec = CommandRecognizer("kws", vocabulary=vocab)
    assert all(rec.recognize(read_wav(p)) is None or rec.last_word != "yes"
               for p in heldout_clips("yes", 4))
