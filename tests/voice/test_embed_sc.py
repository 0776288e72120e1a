"""Back-end `embed-sc`: the embed head trained on speech_train's speakers (issue 16, round 8)."""
import json
import shutil

import pytest

from brave_sim.errors import BraveError
from brave_sim.voice._audio import read_wav
from brave_sim.voice.dataset import list_clips
from brave_sim.voice.embed import EMBED_SC_DIR, META_FILE, WEIGHTS_FILE, EmbedHead


@pytest.fixture(scope="module")
def sc_recognizer():
    from brave_sim.voice import CommandRecognizer
    return CommandRecognizer("embed-sc")


def test_model_is_small_names_its_split_and_checks_every_hash(tmp_path):
    meta = json.loads((EMBED_SC_DIR / META_FILE).read_text())
    assert (EMBED_SC_DIR / WEIGHTS_FILE).stat().st_size < 10_000_000
    assert set(meta["sha256"]) == {WEIGHTS_FILE, meta["split_file"]}
    for name in (WEIGHTS_FILE, META_FILE, meta["split_file"]):
        shutil.copy(EMBED_SC_DIR / name, tmp_path)
    EmbedHead(tmp_path)                                  # a faithful copy loads
    (tmp_path / meta["split_file"]).write_text("{}")     # a damaged split file does not
    with pytest.raises(BraveError, match="hash"):
        EmbedHead(tmp_path)


def test_no_test_folder_speaker_was_trained_or_tuned_on(sc_recognizer, speech_dir):
    """The split names speech_train's speakers only: voice-eval keeps every test-folder speaker."""
    from brave_sim.voice.evaluate import seen_speakers
    seen = seen_speakers(sc_recognizer)
    assert len(seen) > 2000
    assert not seen & {c.speaker for c in list_clips(speech_dir) if c.speaker}


def test_recognises_test_speakers_and_rejects_noise(sc_recognizer, speech_dir):
    right = []
    for word in ("stop", "left", "yes"):
        for path in sorted((speech_dir / word).glob("*.wav"))[:6]:
            command = sc_recognizer.recognize(read_wav(path))
            right.append(command is not None and command.word == word)
    assert len(right) == 18 and sum(right) >= 14          # the 75 % bar of the other back-ends' tests
    noise = sorted((speech_dir / "_silence_").glob("*.wav"))[:8]
    assert all(sc_recognizer.recognize(read_wav(p)) is None for p in noise)
