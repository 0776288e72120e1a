"""Enrolment (issue 16): espeak-ng clips made here with `espeak-ng -w`, enrolled through the
`brave voice-enroll` command, then a held-out voice recognised; and every kind of bad input."""
import argparse
import shutil
import subprocess

import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.errors import BraveError
from brave_sim.voice._audio import read_wav, write_wav
from brave_sim.voice.recognizers.enrolled import route
from brave_sim.voice.profile import load_profile

pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng")

VOICES_A = ("en-us", "en-gb", "en-gb-scotland")
VOICE_B = "en-us+m3"
WORDS = ("elbow", "pinch")


def say(tmp_path, word, voice, speed=150):
    """espeak-ng -w at its own rate (22.05 kHz), as a file."""
    raw = tmp_path / f"raw_{word}_{voice.replace('+', '_')}_{speed}.wav"
    subprocess.run(["espeak-ng", "-v", voice, "-s", str(speed), "-w", str(raw), word], check=True,
                   capture_output=True)
    return raw


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    """DIR/<word>/*.wav at 16 kHz from voices A, and a voice-B clip of each word."""
    tmp = tmp_path_factory.mktemp("enrol")
    folder, held_out = tmp / "clips", {}
    for word in WORDS:
        (folder / word).mkdir(parents=True)
        for i, voice in enumerate(VOICES_A):
            write_wav(folder / word / f"{i}.wav", read_wav(say(tmp, word, voice, 140 + 15 * i)))
        held_out[word] = read_wav(say(tmp, word, VOICE_B))
    return tmp, folder, held_out


@pytest.fixture(scope="module")
def profile(clips):
    tmp, folder, _ = clips
    path = tmp / "profile"
    assert main(["voice-enroll", "--words", ",".join(WORDS), "--from", str(folder), "--profile", str(path)]) == 0
    return path


def test_enrolled_words_are_heard_from_a_held_out_voice(clips, profile):
    from brave_sim.voice.recognizer import CommandRecognizer

    _, _, held_out = clips
    recognizer = CommandRecognizer(profile=profile)
    for word in WORDS:
        command = recognizer.recognize(held_out[word])
        assert command is not None and command.word == word
    assert recognizer.recognize(held_out["elbow"]).value == "elbow"   # mode elbow, from the vocabulary
    assert recognizer.recognize(np.zeros(16000, np.int16)) is None


def test_profile_round_trip(profile):
    p = load_profile(profile)
    assert p.words == list(WORDS) and p.clip_words.count("elbow") == 3
    assert p.windows.shape[0] == 6 and p.meanings["pinch"] == ("pose", "pinch")


def bad_enrolment(tmp_path, clips, profile, capsys, make_clip, words="elbow,pinch"):
    """Copy the good clips, spoil one with make_clip(path), enrol into a copy of the good profile:
    exit 2 with one sentence, the clip still there, the old profile still loading."""
    _, folder, _ = clips
    work = tmp_path / "clips"
    shutil.copytree(folder, work)
    spoiled = make_clip(work)
    old = tmp_path / "profile"
    shutil.copytree(profile, old)
    before = load_profile(old)
    rc = main(["voice-enroll", "--words", words, "--from", str(work), "--profile", str(old)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("brave: ") and "\n" not in err and "Traceback" not in err
    if spoiled is not None:
        assert spoiled.is_file()
    after = load_profile(old)
    assert after.words == before.words and np.array_equal(after.windows, before.windows)
    return err


def test_silent_clip(tmp_path, clips, profile, capsys):
    def spoil(work):
        path = work / "elbow" / "9.wav"
        write_wav(path, np.zeros(16000, np.int16))
        return path
    assert "no speech" in bad_enrolment(tmp_path, clips, profile, capsys, spoil)


def test_clipped_clip(tmp_path, clips, profile, capsys):
    def spoil(work):
        path = work / "elbow" / "0.wav"
        loud = np.clip(read_wav(path).astype(np.int32) * 40, -32768, 32767).astype(np.int16)
        write_wav(path, loud)
        return path
    assert "clipped" in bad_enrolment(tmp_path, clips, profile, capsys, spoil)


def test_too_short_clip(tmp_path, clips, profile, capsys):
    def spoil(work):
        path = work / "pinch" / "0.wav"
        write_wav(path, read_wav(path)[:1600])
        return path
    assert "too short" in bad_enrolment(tmp_path, clips, profile, capsys, spoil)


def test_clip_at_another_rate(tmp_path, clips, profile, capsys):
    def spoil(work):
        path = work / "pinch" / "3.wav"
        shutil.copy(say(tmp_path, "pinch", "en-us"), path)   # espeak-ng's own 22.05 kHz
        return path
    assert "22050 Hz" in bad_enrolment(tmp_path, clips, profile, capsys, spoil)


def test_fewer_clips_than_needed(tmp_path, clips, profile, capsys):
    def spoil(work):
        (work / "pinch" / "0.wav").unlink()
        return None
    assert "at least 3" in bad_enrolment(tmp_path, clips, profile, capsys, spoil)


@pytest.mark.parametrize("words, says", [("elbow,yes", "already recognised"), ("elbow,elbow", "twice"),
                                         ("elbow,wobble", "not a vocabulary word")])
def test_words_that_cannot_be_enrolled(tmp_path, clips, profile, capsys, words, says):
    assert says in bad_enrolment(tmp_path, clips, profile, capsys, lambda work: None, words)


def test_a_new_word_takes_a_vocabulary_words_meaning(tmp_path, clips):
    _, folder, _ = clips
    work = tmp_path / "clips"
    shutil.copytree(folder / "pinch", work / "nip")
    assert main(["voice-enroll", "--words", "nip=pinch", "--from", str(work), "--profile", str(tmp_path / "p")]) == 0
    assert load_profile(tmp_path / "p").meanings == {"nip": ("pose", "pinch")}
    from brave_sim.voice.channel import SpeechVoiceChannel
    recognizer = SpeechVoiceChannel(profile=tmp_path / "p", clip_source="espeak").recognizer
    command = recognizer.recognize(clips[2]["pinch"])
    assert (command.word, command.kind, command.value) == ("nip", "pose", "pinch")


def test_scenario_names_a_missing_profile(tmp_path):
    from brave_sim.scenario import check_files, scenario_from_dict

    scenario = scenario_from_dict({"voice": {"kind": "speech", "profile": "nowhere"}, "base_dir": str(tmp_path)}, "t")
    with pytest.raises(BraveError, match="voice.profile"):
        check_files(scenario, "t")


@pytest.mark.parametrize("damage", ["embeddings", "json"])
def test_damaged_profile(tmp_path, profile, capsys, damage):
    bad = tmp_path / "profile"
    shutil.copytree(profile, bad)
    if damage == "embeddings":
        f = next(bad.glob("embeddings-*.safetensors"))
        f.write_bytes(f.read_bytes()[:-7] + b"damaged")
    else:
        (bad / "profile.json").write_text('{"format": "brave-voice-profile/1", "meanings": ')
    with pytest.raises(BraveError, match="damaged"):
        load_profile(bad)
    assert main(["listen", "--script", "0.5:elbow", "--profile", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "damaged" in err and "\n" not in err


def test_recorded_clips_are_kept_when_enrolment_fails(tmp_path, clips):
    """--mic writes each take before using it: a silent take fails the enrolment, every take stays."""
    from brave_sim.voice.enrol_cli import voice_enroll

    _, folder, _ = clips
    takes = [read_wav(p) for p in sorted((folder / "elbow").glob("*.wav"))] + [np.zeros(24000, np.int16)] * 3
    feed = iter(takes)
    args = argparse.Namespace(words="elbow,pinch", mic=True, from_dir=None, profile=tmp_path / "p", takes=3,
                              seconds=1.5, device=None)
    with pytest.raises(BraveError, match="no speech"):
        voice_enroll(args, recorder=lambda seconds: next(feed))
    kept = sorted((tmp_path / "p" / "clips").glob("*/*.wav"))
    assert len(kept) == 6
    assert not (tmp_path / "p" / "profile.json").exists()


def test_routing_rule():
    assert route("elbow", 0.9, None, 0.0)[2] == "profile"
    assert route(None, 0.2, "stop", 0.95)[2] == "default"
    assert route("elbow", 0.6, "stop", 0.95)[:2] == ("stop", 0.95)
    assert route("elbow", 0.97, "stop", 0.95)[0] == "elbow"
    assert route(None, 0.2, None, 0.3)[0] is None


def test_one_utterance_is_embedded_once_with_a_profile(clips, profile, monkeypatch):
    """The enrolled words and the default back-end read the same utterance's embedding: it is
    computed once, and the decision is the one two separate embeddings gave."""
    from brave_sim.voice.recognizer import CommandRecognizer
    from brave_sim.voice.speech_embedding import SpeechEmbedding

    _, _, held_out = clips
    recognizer = CommandRecognizer(profile=profile)
    calls = []
    real = SpeechEmbedding.embed
    monkeypatch.setattr(SpeechEmbedding, "embed", lambda self, x, *a, **k: calls.append(len(x)) or real(self, x, *a, **k))
    for word in WORDS:
        calls.clear()
        command = recognizer.recognize(held_out[word])
        assert command is not None and command.word == word
        assert calls == [1], calls
