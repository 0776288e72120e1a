"""Round 10: research rows embedded one clip at a time equal what the back-ends compute at run time
(openwakeword's melspectrogram model scales by its whole input batch, so batched rows do not)."""
import numpy as np

from brave_sim.voice.speech_embedding import SpeechEmbedding, fit_to_length
from research.voice.sc_features import embed_each, one_clip_embeddings


def _clips():
    rng = np.random.default_rng(0)
    t = np.arange(8000) / 16000
    loud = (8000 * np.sin(2 * np.pi * 440 * t)).astype(np.int16)
    quiet = (rng.normal(0, 60, 6000)).astype(np.int16)
    return [loud, quiet]


def test_each_row_is_the_run_time_embedding_of_that_clip_alone(tmp_path):
    emb = SpeechEmbedding()
    clips = _clips()
    got = one_clip_embeddings(clips, tmp_path, "t")
    for c, row in zip(clips, got):
        alone = emb.embed(fit_to_length(c)[None])[0]
        assert np.allclose(row.astype(np.float32), alone, rtol=2e-3, atol=0.05)
    assert np.array_equal(one_clip_embeddings(clips, tmp_path, "t"), got)       # read back from the cache
    assert embed_each([fit_to_length(c) for c in clips]).dtype == np.float16
