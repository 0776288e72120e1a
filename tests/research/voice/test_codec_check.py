"""codec_check's Opus round trip: speech_train's codec applied to a WAV clip keeps its length and
its sound, and the measure counts a change of answer (development `val` speakers only)."""
import json

import numpy as np
import pytest

from brave_sim.voice import CommandRecognizer, read_wav
from brave_sim.voice.dataset import list_clips, speaker_of
from brave_sim.voice.recognizers import KWS_SPLIT
from research.voice.codec_check import measure, opus_round_trip


@pytest.fixture(scope="module")
def val_clips(speech_dir):
    val = set(json.loads(KWS_SPLIT.read_text())["speakers"]["val"])
    return [c for c in list_clips(speech_dir) if c.word and speaker_of(c.path) in val]


def test_the_opus_round_trip_keeps_length_and_sound_but_is_lossy(val_clips):
    x = read_wav(next(c for c in val_clips if c.folder == "stop").path)
    y = opus_round_trip(x)
    assert y.dtype == np.int16 and abs(len(y) - len(x)) <= 160          # within 10 ms
    n = min(len(x), len(y))
    err = x[:n].astype(float) - y[:n].astype(float)
    snr = 10 * np.log10(np.sum(x[:n].astype(float) ** 2) / np.sum(err ** 2))
    assert 5.0 < snr < 60.0                                             # the same sound, not the same samples


def test_measure_counts_both_codecs_on_the_same_clips(val_clips):
    clips = [c for c in val_clips if c.folder == "yes"][:3] + [c for c in val_clips if c.folder == "off"][:3]
    res = measure(CommandRecognizer("bcresnet"), [(c, read_wav(c.path)) for c in clips])
    assert res["clips"] == 6
    assert res["wav"]["command_words"] + res["wav"]["other_speech"] == 6
    assert res["wav"]["command_words"] == res["opus"]["command_words"] == 3
    # the shipped network hears real `yes` of these speakers through either codec, and no `off`
    assert res["wav"]["right"] >= 2 and res["opus"]["right"] >= 2
    assert res["wav"]["false_accepts"] + res["opus"]["false_accepts"] <= 1
