"""The voice tests' real-clip fixtures, for the research voice tests too; the research back-ends,
known to the registry only while a research test module runs (the shipped tests see none)."""
from contextlib import contextmanager

import pytest

from tests.voice.conftest import heldout_clips, heldout_speakers, speech_dir  # noqa: F401


@contextmanager
def research_registered():
    """research.voice.backends.register() for the duration of the block; the registry as it was after."""
    from brave_sim.voice import recognizers
    from research.voice.backends import register

    saved = dict(recognizers._REGISTERED)
    register()
    try:
        yield
    finally:
        recognizers._REGISTERED.clear()
        recognizers._REGISTERED.update(saved)


@pytest.fixture(scope="module", autouse=True)
def research_backends():
    with research_registered():
        yield


@pytest.fixture(scope="session")
def kws_recognizer():
    """The research keyword spotter (`kws`)."""
    from brave_sim.voice import CommandRecognizer

    with research_registered():
        return CommandRecognizer("kws")
