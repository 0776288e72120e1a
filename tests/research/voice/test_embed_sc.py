"""Back-ends `embed-sc` (the embed head trained on speech_train's speakers; issue 16, round 8) and
`embed-sc-dev` (the same + the test folder's 85 non-test speakers; round 9)."""
import json
import shutil

import pytest

from brave_sim.errors import BraveError
from brave_sim.voice._audio import read_wav
from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.dataset import list_clips, load_split
from brave_sim.voice.recognizers.embed_head import META_FILE, WEIGHTS_FILE, EmbedHead
from research.voice.backends import EMBED_SC_DEV_DIR, EMBED_SC_DIR


@pytest.fixture(scope="module")
def sc_recognizer():
    from brave_sim.voice import CommandRecognizer
    return CommandRecognizer("embed-sc")


@pytest.fixture(scope="module")
def dev_recognizer():
    from brave_sim.voice import CommandRecognizer
    return CommandRecognizer("embed-sc-dev")


@pytest.mark.parametrize("model_dir", [EMBED_SC_DIR, EMBED_SC_DEV_DIR], ids=["embed-sc", "embed-sc-dev"])
def test_model_is_small_names_its_split_and_checks_every_hash(tmp_path, model_dir):
    meta = json.loads((model_dir / META_FILE).read_text())
    assert (model_dir / WEIGHTS_FILE).stat().st_size < 10_000_000
    assert set(meta["sha256"]) == {WEIGHTS_FILE, meta["split_file"]}
    for name in (WEIGHTS_FILE, META_FILE, meta["split_file"]):
        shutil.copy(model_dir / name, tmp_path)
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


def test_dev_split_names_every_non_test_speaker_and_no_test_speaker(dev_recognizer, speech_dir):
    """voice-eval must leave out the 85 speakers embed-sc-dev learnt from or was tuned on, and keep the 29."""
    from brave_sim.voice.evaluate import seen_speakers
    kws = load_split(KWS_SPLIT)["speakers"]
    seen = seen_speakers(dev_recognizer)
    assert set(kws["train"]) | set(kws["val"]) <= seen
    assert not seen & set(kws["test"])
    assert {c.speaker for c in list_clips(speech_dir) if c.speaker} - seen == set(kws["test"])


def test_dev_recognises_validation_speakers_and_rejects_noise(dev_recognizer, speech_dir):
    """A functional check on the 17 validation speakers (tuned on, never fitted on), not a measure."""
    val = set(load_split(KWS_SPLIT)["speakers"]["val"])
    clips = list_clips(speech_dir)
    right = []
    for word in ("stop", "no", "yes"):
        for path in [c.path for c in clips if c.folder == word and c.speaker in val][:6]:
            command = dev_recognizer.recognize(read_wav(path))
            right.append(command is not None and command.word == word)
    assert len(right) == 18 and sum(right) >= 13          # ~the validation figure (81 %) less a margin
    noise = sorted((speech_dir / "_silence_").glob("*.wav"))[:8]
    assert all(dev_recognizer.recognize(read_wav(p)) is None for p in noise)
