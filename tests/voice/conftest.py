"""Small sets of real clips for the voice tests: a few per word, from held-out speakers only."""
import json
from pathlib import Path

import pytest

from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.dataset import speaker_of


@pytest.fixture(scope="session")
def speech_dir(data_dir):
    return data_dir / "speech"


@pytest.fixture(scope="session")
def heldout_speakers():
    return set(json.loads(KWS_SPLIT.read_text())["speakers"]["test"])


@pytest.fixture(scope="session")
def heldout_clips(speech_dir, heldout_speakers):
    """folder -> the first few clips of held-out speakers (silence: the first few files)."""
    def pick(folder: str, n: int) -> list[Path]:
        files = sorted((speech_dir / folder).glob("*.wav"))
        if folder != "_silence_":
            files = [f for f in files if speaker_of(f) in heldout_speakers]
        return files[:n]
    return pick


@pytest.fixture(scope="session")
def default_recognizer():
    """The shipped default back-end behind the VAD (one per test session: it loads three networks)."""
    from brave_sim.voice import CommandRecognizer
    return CommandRecognizer()
