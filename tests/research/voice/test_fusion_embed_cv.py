"""fusion_embed_cv's embed-alone rule: the top class unless unknown, silence or stopped by the VAD."""
import numpy as np
import pytest

from brave_sim.voice.dataset import SILENCE, UNKNOWN
from research.voice.fusion_embed_cv import top_word_rule

CLASSES = ["go", "no", "yes", UNKNOWN, SILENCE]


def test_top_word_rule_rejects_unknown_silence_and_vad_stopped():
    p = np.array([[0.1, 0.1, 0.6, 0.1, 0.1], [0.1, 0.1, 0.1, 0.6, 0.1], [0.6, 0.1, 0.1, 0.1, 0.1]])
    words, conf = top_word_rule(p, [True, True, False], CLASSES)
    assert words == ["yes", None, None] and conf[0] == pytest.approx(0.6) and conf[2] == 0.0
