import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice import DEFAULT, as_int16_mono, read_wav
from brave_sim.voice._audio import segments_of
from brave_sim.voice.dataset import list_clips, speaker_of, split_speakers
from brave_sim.voice.features import CLIP_SAMPLES, N_FRAMES, N_MELS, fit_to_clip, log_mel


def test_vocabulary_maps_synonyms_and_rejects_other_words():
    assert DEFAULT.command("arm").value == DEFAULT.command("base").value == "base"
    assert DEFAULT.command("hand").value == "fingers"
    assert DEFAULT.command("STOP").kind == "stop"
    assert DEFAULT.command("no").kind == "reject"
    assert DEFAULT.command("left").value == -1 and DEFAULT.command("right").value == +1
    assert DEFAULT.command("banana") is None
    extended = DEFAULT.extended({"wrist": ("mode", "wrist")})
    assert extended.command("wrist").value == "wrist" and "wrist" not in DEFAULT


def test_audio_is_normalised_to_16k_mono_int16(speech_dir):
    clip = read_wav(next((speech_dir / "stop").glob("*.wav")))
    assert clip.dtype == np.int16 and clip.ndim == 1 and len(clip) == 16000
    stereo_48k = np.stack([np.sin(np.arange(48000) / 10.0)] * 2, axis=1) * 0.5
    mono = as_int16_mono(stereo_48k, 48000)
    assert mono.dtype == np.int16 and len(mono) == 16000
    assert len(segments_of(np.zeros(35000, np.int16))) == 2
    with pytest.raises(BraveError):
        read_wav(speech_dir / "no-such-file.wav")


def test_features_and_centring():
    x = np.zeros(4000, np.int16) + 1000
    clip = fit_to_clip(x)
    assert len(clip) == CLIP_SAMPLES and clip[CLIP_SAMPLES // 2] == 1000 and clip[0] == 0
    long = np.zeros(30000, np.int16)
    long[20000:22000] = 5000
    assert (fit_to_clip(long) == 5000).sum() == 2000  # cropped around the loud part
    assert log_mel(np.stack([clip, clip])).shape == (2, N_MELS, N_FRAMES)


def test_speaker_split_keeps_each_speaker_on_one_side(speech_dir):
    clips = list_clips(speech_dir)
    assert speaker_of(clips[0].path) is not None or clips[0].folder == "_silence_"
    unknown = [c for c in clips if c.folder == "_unknown_"]
    assert all(c.word and c.word != "_unknown_" for c in unknown)
    split = split_speakers([c.speaker for c in clips if c.speaker])
    parts = [set(v) for v in split.values()]
    assert not (parts[0] & parts[1]) and not (parts[0] & parts[2]) and not (parts[1] & parts[2])
    assert split == split_speakers([c.speaker for c in clips if c.speaker])  # fixed seed


def test_shipped_split_has_no_test_speaker_in_training():
    import json

    from brave_sim.voice.recognizers import KWS_SPLIT
    split = json.loads((KWS_SPLIT).read_text())
    s = split["speakers"]
    assert s["test"] and not set(s["test"]) & (set(s["train"]) | set(s["val"]))
    v = split["espeak_variants"]
    assert v["test"] and not set(v["test"]) & set(v["train"])


