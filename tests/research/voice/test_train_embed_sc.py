"""The embed-sc recipe on tiny data: which clips it may read, the split rule, the threshold rule,
and a whole out-of-fold run + export on separable synthetic embeddings (no model trained in CI
beyond a few seconds of a tiny head)."""
import json

import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from research.voice.sc_clips import RESERVED, TrainClip, list_train_clips, speech_commands_split
from research.voice.train_embed_sc import CLASSES, accepted_word, figures, pick_threshold


def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")


def test_lists_commands_and_bed_cat_but_never_a_reserved_word(tmp_path):
    for name in ("yes/0a0b0c0d_nohash_0.opus", "up/0a0b0c0d_nohash_1.opus", "on/0a0b0c0d_nohash_0.opus",
                 "_unknown_/0a0b0c0d_nohash_0_bed.opus", "_unknown_/0a0b0c0d_nohash_0_cat.opus",
                 "_unknown_/0a0b0c0d_nohash_0_happy.opus", "_unknown_/0a0b0c0d_nohash_0_marvin.opus",
                 "_unknown_/0a0b0c0d_nohash_0_wow.opus", "yes/README.txt"):
        _touch(tmp_path / name)
    clips = list_train_clips(tmp_path, {"yes", "up", "no"})
    got = sorted((c.label, c.word) for c in clips)
    assert got == [(UNKNOWN, "bed"), (UNKNOWN, "cat"), ("up", "up"), ("yes", "yes")]
    assert {"happy", "marvin"} <= RESERVED
    assert all(c.speaker == "0a0b0c0d" for c in clips)


def test_no_usable_clip_is_one_sentence(tmp_path):
    with pytest.raises(BraveError):
        list_train_clips(tmp_path / "missing", {"yes"})
    (tmp_path / "yes").mkdir()
    with pytest.raises(BraveError):
        list_train_clips(tmp_path, {"yes"})


def test_split_rule_is_speech_commands_own():
    # the data set's which_set: about 10 % of speakers each in validation and testing, stable
    speakers = [f"{i:08x}" for i in range(4000)]
    parts = [speech_commands_split(s) for s in speakers]
    assert parts == [speech_commands_split(s) for s in speakers]
    assert 0.08 < parts.count("validation") / len(parts) < 0.12
    assert 0.08 < parts.count("testing") / len(parts) < 0.12


def _proba(word: str, p: float) -> np.ndarray:
    row = np.full(len(CLASSES), (1 - p) / (len(CLASSES) - 1), np.float32)
    row[CLASSES.index(word)] = p
    return row


def test_accepts_only_confident_command_words_the_vad_passed():
    proba = np.stack([_proba("up", 0.9), _proba("up", 0.4), _proba(UNKNOWN, 0.9), _proba("up", 0.9)])
    passed = np.array([True, True, True, False])
    got = accepted_word(proba, passed, 0.5)
    assert list(got) == [CLASSES.index("up"), -1, -1, -1]


def test_threshold_is_the_lowest_with_at_most_one_percent_in_every_pool():
    neg = np.stack([_proba("no", 0.355)] * 3 + [_proba(UNKNOWN, 0.9)] * 197)    # 1.5 % at th 0.30
    noise = np.stack([_proba("go", 0.6)] + [_proba(SILENCE, 0.9)] * 99)          # 1 % at any th <= 0.6
    ok1, ok2 = np.ones(len(neg), bool), np.ones(len(noise), bool)
    assert pick_threshold([(neg, ok1), (noise, ok2)]) == 0.36
    loud = np.stack([_proba("go", 0.97)] * 5 + [_proba(SILENCE, 0.9)] * 95)
    assert pick_threshold([(loud, ok2)]) == 0.98


def test_figures_count_right_words_and_false_accepts_per_word():
    proba = np.stack([_proba("up", 0.9), _proba("no", 0.9), _proba("no", 0.9), _proba(UNKNOWN, 0.9)])
    labels = np.array([CLASSES.index("up"), CLASSES.index("up"), CLASSES.index(UNKNOWN), CLASSES.index(UNKNOWN)])
    f = figures(proba, np.ones(4, bool), labels, np.array(["up", "up", "bed", "cat"]), 0.5)
    assert f["accuracy"] == 0.5 and f["fa_bed"] == 1.0 and f["fa_cat"] == 0.0 and f["fa_other"] == 0.5


def test_out_of_fold_run_and_export_on_separable_embeddings(tmp_path, monkeypatch):
    """Each class its own direction in embedding space: the run picks a threshold, the heads score
    their held-out speakers, the export loads in EmbedHead with its hashes and split file."""
    from brave_sim.voice.recognizers.embed_head import EmbedHead
    from research.voice import train_embed_sc as rec

    monkeypatch.setitem(rec.VARIANTS, "tiny", (32, 80, 0.0, 1e-2, 2.0))
    rng = np.random.default_rng(0)
    labels = ["up", "down", "yes", UNKNOWN]
    centres = {c: rng.normal(0, 1, (9, 96)) for c in CLASSES}
    clips, x, y = [], [], []
    for i in range(160):
        label = labels[i % 4]
        word = ("bed", "cat")[(i // 4) % 2] if label == UNKNOWN else label
        split = "validation" if i % 5 == 0 else "training"
        clips.append(TrainClip(tmp_path / f"{i}.opus", label, word, f"{i % 40:08x}", split))
        x.append(centres[label] * 3 + rng.normal(0, 1, (9, 96)))
        y.append(CLASSES.index(label))
    x = np.asarray(x, np.float16)[None]
    y = np.asarray(y)
    ex = np.asarray([centres[SILENCE] * 3 + rng.normal(0, 1, (9, 96)) for _ in range(20)], np.float16)[None]
    ey = np.full(20, CLASSES.index(SILENCE))
    nx = np.asarray([centres[SILENCE] * 3 + rng.normal(0, 1, (9, 96)) for _ in range(10)], np.float32)
    res, head = rec.run_variant("tiny", x, y, clips, np.ones(160, bool), ex, ey, nx, np.ones(10, bool), 2, 0,
                                lambda m: None)
    assert res["n"]["unheard_word_clips"] > 0
    assert res["out_of_fold"]["accuracy"] > 0.9 and res["validation"]["accuracy"] > 0.9
    assert res["out_of_fold_unheard_word_fa"] <= 0.01 and res["noise_pool_fa"] <= 0.01
    rec.export(tmp_path / "model", *head, res, clips)
    loaded = EmbedHead(tmp_path / "model")
    assert loaded.classes == CLASSES and loaded.meta["threshold"] == res["threshold"]
    split = json.loads((tmp_path / "model" / rec.SPLIT_FILE).read_text())
    assert set(split["speakers"]["val"]) == {c.speaker for c in clips if c.split == "validation"}
    (tmp_path / "model" / rec.SPLIT_FILE).write_text("{}")
    with pytest.raises(BraveError, match="hash"):
        EmbedHead(tmp_path / "model")


def test_development_rows_add_a_pool_and_augmented_rows_are_never_scored(tmp_path, monkeypatch):
    """Round 9: rows marked dev get their own out-of-fold and validation figures and pool; rows of
    split AUG_SPLIT are fitted on but counted nowhere."""
    from research.voice import train_embed_sc as rec
    from research.voice.dev_clips import AUG_SPLIT

    monkeypatch.setitem(rec.VARIANTS, "tiny", (32, 40, 0.0, 1e-2, 2.0))
    rng = np.random.default_rng(1)
    centres = {c: rng.normal(0, 1, (9, 96)) for c in CLASSES}
    clips, x, y, dev = [], [], [], []
    for i in range(200):
        label = ("up", "down", UNKNOWN, UNKNOWN)[i % 4]
        is_dev = i >= 120
        word = ("off" if is_dev else ("bed", "cat")[(i // 4) % 2]) if label == UNKNOWN else label
        split = AUG_SPLIT if i >= 180 else ("validation" if i % 5 == 0 else "training")
        clips.append(TrainClip(tmp_path / f"{i}.wav", label, word, f"{i % 50:08x}", split))
        x.append(centres[label] * 3 + rng.normal(0, 1, (9, 96)))
        y.append(CLASSES.index(label))
        dev.append(is_dev)
    x, y = np.asarray(x, np.float16)[None], np.asarray(y)
    ex = np.asarray([centres[SILENCE] * 3 + rng.normal(0, 1, (9, 96)) for _ in range(20)], np.float16)[None]
    ey = np.full(20, CLASSES.index(SILENCE))
    nx = np.asarray([centres[SILENCE] * 3 + rng.normal(0, 1, (9, 96)) for _ in range(5)], np.float32)
    res, _ = rec.run_variant("tiny", x, y, clips, np.ones(200, bool), ex, ey, nx, np.ones(5, bool), 2, 0,
                             lambda m: None, dev=np.array(dev))
    n_dev_tr = sum(d and c.split == "training" for d, c in zip(dev, clips))
    assert res["n"]["dev_training_clips"] == n_dev_tr and res["n"]["dev_augmented_rows"] == 20
    assert res["n"]["training_clips"] == sum(c.split == "training" for c in clips)
    assert res["dev_out_of_fold"]["accuracy"] > 0.9 and res["dev_out_of_fold"]["fa_off"] <= 0.05
    assert "fa_off" in res["dev_validation"]
