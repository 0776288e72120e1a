"""Back-end `fusion-sc-dev` (issue 16, round 10): embed-sc-dev + the kws fold nets under
fusion-embed's ranker/verifier. No training here: the shipped model files are checked."""
import json
import shutil

import pytest

from brave_sim.errors import BraveError
from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR, NETS_FILE
from research.voice.fusion_sc_dev import FUSION_SC_DEV_DIR, META_FILE, NETS_PATH, ScDevKwsFusion


@pytest.fixture(scope="module")
def backend():
    return ScDevKwsFusion()


def test_model_is_plain_json_naming_fusion_embeds_nets_and_checks_both_hashes(tmp_path):
    meta = json.loads((FUSION_SC_DEV_DIR / META_FILE).read_text())
    assert meta["network"] == NETS_PATH and set(meta["sha256"]) == {NETS_PATH, "embed_head"}
    assert sum(p.stat().st_size for p in FUSION_SC_DEV_DIR.iterdir()) < 10_000_000
    (tmp_path / "m").mkdir()
    (tmp_path / "fusion_embed").mkdir()
    shutil.copy(FUSION_SC_DEV_DIR / META_FILE, tmp_path / "m")
    shutil.copy(FUSION_EMBED_DIR / NETS_FILE, tmp_path / "fusion_embed")
    ScDevKwsFusion(model_dir=tmp_path / "m")                       # a faithful copy loads
    (tmp_path / "fusion_embed" / NETS_FILE).write_bytes(b"not the nets")
    with pytest.raises(BraveError, match="hash"):
        ScDevKwsFusion(model_dir=tmp_path / "m")
    shutil.copy(FUSION_EMBED_DIR / NETS_FILE, tmp_path / "fusion_embed")
    with pytest.raises(BraveError, match="the embed head fusion-sc-dev was trained beside .* was altered"):
        ScDevKwsFusion(model_dir=tmp_path / "m", embed_dir=FUSION_EMBED_DIR.parent / "embed")
    with pytest.raises(BraveError, match="no fusion-sc-dev model"):
        ScDevKwsFusion(model_dir=tmp_path)


def test_decides_as_the_research_pipeline_on_real_clips(backend, data_dir):
    """The decisions the export recorded (research/voice/fusion_sc_dev_cv.py: batched embeddings,
    cached VAD trims, the four nets' rows averaged) on speech_train validation clips no part of the
    back-end heard, reproduced through the run-time path (VAD, one clip at a time)."""
    from brave_sim.voice.vad import SileroVAD
    from research.voice.sc_clips import read_opus

    refs = backend.meta["reference_decisions"]
    assert len(refs) >= 12 and {r["heard"] is None for r in refs} == {True, False}
    vad = SileroVAD()
    for r in refs:
        speech = vad.trim(read_opus(data_dir / "speech_train" / r["path"]))
        word, p = backend.decide(speech)
        assert word == r["best_word"], r["path"]
        assert p == pytest.approx(r["p"], abs=0.02), r["path"]
        assert backend.transcribe(speech)[0] == r["heard"], r["path"]


def test_split_leaves_out_every_speaker_a_part_heard(backend):
    """voice-eval must leave out the 85 development speakers (the kws nets heard them all) and keep the 29."""
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.dataset import load_split
    from research.voice.backends import EMBED_SC_DEV_DIR

    assert backend.split_path == EMBED_SC_DEV_DIR / "embed_sc_split.json"
    kws = load_split(KWS_SPLIT)["speakers"]
    seen = load_split(backend.split_path)["speakers"]
    seen = set(seen["train"]) | set(seen["val"])
    assert set(kws["train"]) | set(kws["val"]) <= seen and not seen & set(kws["test"])


def test_noise_rejected_and_words_outside_the_vocabulary_ignored(speech_dir):
    import numpy as np

    from brave_sim.voice import CommandRecognizer
    from brave_sim.voice._audio import read_wav
    rec = CommandRecognizer("fusion-sc-dev")
    noise = sorted((speech_dir / "_silence_").glob("*.wav"))[:4]
    assert all(rec.recognize(read_wav(p)) is None for p in noise)
    assert rec.recognize(np.zeros(16000, np.int16)) is None
    only_stop = ScDevKwsFusion(words=["stop"])
    assert only_stop.decide(np.random.default_rng(0).integers(-3000, 3000, 16000).astype(np.int16))[0] == "stop"
