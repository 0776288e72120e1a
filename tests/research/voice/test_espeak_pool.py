"""The espeak train-voice pool: train variants only, every voice on one side of the folds."""
import numpy as np

from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.dataset import load_split
from brave_sim.voice.vocabulary import DEFAULT
from research.voice.espeak_pool import render_train_voices, voice_folds


def test_renders_use_train_variants_only_and_label_other_words_unknown():
    split = load_split(KWS_SPLIT)["espeak_variants"]
    pool = render_train_voices(per_word=1, other_words=2)
    assert len(pool["audio"]) == len(DEFAULT.words) + 2
    assert set(pool["voice"]) <= set(split["train"]) and not set(pool["voice"]) & set(split["test"])
    assert pool["folder"][-2:] == ["_unknown_", "_unknown_"] and pool["folder"][0] in DEFAULT.words
    assert all(a.dtype == np.int16 and len(a) > 1600 for a in pool["audio"])


def test_a_voice_sits_in_one_fold():
    voices = ["m1", "f2", "m1", "", "klatt", "f2", "x", "y"]
    folds = voice_folds(voices, 3)
    for v in set(voices):
        assert len({int(f) for f, w in zip(folds, voices) if w == v}) == 1
    assert set(folds.tolist()) == {0, 1, 2}
