"""Back-end `embed-sc-dev`: embed-sc's recipe + the test folder's 85 non-test speakers (issue 16, round 9)."""
import json
import shutil

import pytest

from brave_sim.errors import BraveError
from brave_sim.voice._audio import read_wav
from brave_sim.voice.backends import MODELS_DIR
from brave_sim.voice.dataset import list_clips, load_split
from brave_sim.voice.embed import EMBED_SC_DEV_DIR, META_FILE, WEIGHTS_FILE, EmbedHead


@pytest.fixture(scope="module")
def dev_recognizer():
    from brave_sim.voice import CommandRecognizer
    return CommandRecognizer("embed-sc-dev")


def test_model_is_small_and_checks_every_hash(tmp_path):
    meta = json.loads((EMBED_SC_DEV_DIR / META_FILE).read_text())
    assert (EMBED_SC_DEV_DIR / WEIGHTS_FILE).stat().st_size < 10_000_000
    assert set(meta["sha256"]) == {WEIGHTS_FILE, meta["split_file"]}
    for name in (WEIGHTS_FILE, META_FILE, meta["split_file"]):
        shutil.copy(EMBED_SC_DEV_DIR / name, tmp_path)
    EmbedHead(tmp_path)
    (tmp_path / WEIGHTS_FILE).write_bytes((tmp_path / WEIGHTS_FILE).read_bytes()[:-8] + b"\0" * 8)
    with pytest.raises(BraveError, match="hash"):
        EmbedHead(tmp_path)


def test_split_names_every_non_test_speaker_and_no_test_speaker(dev_recognizer, speech_dir):
    """voice-eval must leave out the 85 speakers the head learnt from or was tuned on, and keep the 29."""
    from brave_sim.voice.evaluate import seen_speakers
    kws = load_split(MODELS_DIR / "kws_split.json")["speakers"]
    seen = seen_speakers(dev_recognizer)
    assert set(kws["train"]) | set(kws["val"]) <= seen
    assert not seen & set(kws["test"])
    assert {c.speaker for c in list_clips(speech_dir) if c.speaker} - seen == set(kws["test"])


def test_recognises_validation_speakers_and_rejects_noise(dev_recognizer, speech_dir):
    """A functional check on the 17 validation speakers (tuned on, never fitted on), not a measure."""
    val = set(load_split(MODELS_DIR / "kws_split.json")["speakers"]["val"])
    right = []
    for word in ("stop", "no", "yes"):
        paths = [c.path for c in list_clips(speech_dir) if c.folder == word and c.speaker in val][:6]
        for path in paths:
            command = dev_recognizer.recognize(read_wav(path))
            right.append(command is not None and command.word == word)
    assert len(right) == 18 and sum(right) >= 13          # ~the validation figure (81 %) less a margin
    noise = sorted((speech_dir / "_silence_").glob("*.wav"))[:8]
    assert all(dev_recognizer.recognize(read_wav(p)) is None for p in noise)
