"""The research back-end `embed`: the shipped embed head alone, as a spotter."""
import pytest

from brave_sim.voice import CommandRecognizer, read_wav


@pytest.fixture(scope="module")
def embed_recognizer():
    return CommandRecognizer("embed")   # registered by the conftest


def test_recognises_stop_and_left_of_unheard_speakers(embed_recognizer, heldout_clips):
    right = []
    for word in ("stop", "left"):
        for path in heldout_clips(word, 6):
            command = embed_recognizer.recognize(read_wav(path))
            right.append(command is not None and command.word == word)
            if command is not None:
                assert 0.0 <= command.confidence <= 1.0 and command.latency_s > 0
    assert len(right) == 12 and sum(right) >= 9   # the same 75 % bar as the kws test


def test_rejects_noise_and_most_other_speech(embed_recognizer, heldout_clips):
    noise = heldout_clips("_silence_", 8)
    assert all(embed_recognizer.recognize(read_wav(p)) is None for p in noise)
    others = heldout_clips("_unknown_", 6) + heldout_clips("on", 3) + heldout_clips("off", 3)
    assert sum(embed_recognizer.recognize(read_wav(p)) is not None for p in others) <= 3


def test_voice_eval_leaves_out_the_speakers_it_was_tuned_on(embed_recognizer):
    from brave_sim.voice.dataset import load_split
    from brave_sim.voice.evaluate import seen_speakers
    split = load_split(embed_recognizer.backend.split_path)["speakers"]
    assert seen_speakers(embed_recognizer) == set(split["train"]) | set(split["val"])
