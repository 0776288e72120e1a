"""The voice tests' real-clip fixtures, for the research voice tests too."""
from tests.voice.conftest import heldout_clips, heldout_speakers, speech_dir  # noqa: F401
