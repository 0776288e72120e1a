"""Back-end `fusion-whisper`: fusion-embed's evidence (embed head + kws fold nets) plus Whisper
tiny.en's, weighed by the same logistic ranker + verifier, trained out of fold on non-test
speakers (research/voice/fusion_whisper_margin_cv.py). Whisper, trained on far more English than
the command networks, hears a confidently misheard other word as the word it is, so its
evidence helps most with rejection; its errors are independent of the two networks'.

Evidence per candidate word: fusion_embed's FEATURE_NAMES and Whisper's (WHISPER_FEATURE_NAMES):
the transcript log-probability of the word and its margin over the best rival word, the
first-token log-probability, top flag, whether the greedy transcript is the word, another word or
nothing, no-speech probability, average log-probability. Two optional features
(EXTRA_FEATURE_NAMES) are used when the model's JSON names them: `wh_says_known_other` (Whisper's
transcript is a known word -- a vocabulary word or KNOWN_OTHER_WORDS -- meaning something else
than the candidate) and `speech_s` (seconds of speech the VAD kept); a model without them loads
and decides on the base features alone. The embed head, the kws fold nets (read from
models/fusion_embed/) and Whisper's model.bin are hash-checked against the ones the classifier
was trained beside. Plain numbers in JSON, no pickle.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.hashing import check_sha256, file_sha256
from brave_sim.voice._onnx import cpu_session
from brave_sim.voice.recognizers._base import KWS_SPLIT, MODELS_DIR, FusedWordDecision, FusionModel
from brave_sim.voice.recognizers.embed_head import EMBED_DIR, WEIGHTS_FILE, EmbedSpotter
from brave_sim.voice.recognizers.fusion_embed import (FEATURE_NAMES, FUSION_EMBED_DIR, NETS_FILE,
                                                      candidate_features, fold_net_probabilities)
from brave_sim.voice.recognizers.whisper_scores import WhisperEvidence, WhisperScorer, whisper_model_dir

FUSION_WHISPER_DIR = MODELS_DIR / "fusion_whisper"
META_FILE = "fusion_whisper.json"
#: log-probabilities are clipped to this floor (a word Whisper never considered)
LOGP_FLOOR = -30.0
WHISPER_FEATURE_NAMES = ("wh_logp", "wh_margin", "wh_first_logp", "wh_is_top", "wh_says_word", "wh_says_other",
                         "wh_says_nothing", "wh_no_speech", "wh_avg_logprob")
EXTRA_FEATURE_NAMES = ("wh_says_known_other", "speech_s")
#: words of the development set that are not commands: a transcript naming one is a known other word
KNOWN_OTHER_WORDS = ("on", "off")
SAMPLE_RATE = 16000


def input_files(whisper_dir=None) -> list[tuple[Path, str, str]]:
    """(path, hash key, what) of every file fusion-whisper runs beside: written by the exports,
    checked at load, so a swapped network or Whisper model is one clear sentence."""
    whisper_dir = Path(whisper_dir) if whisper_dir else whisper_model_dir()
    return [(FUSION_EMBED_DIR / NETS_FILE, NETS_FILE, "kws fold nets"),
            (EMBED_DIR / WEIGHTS_FILE, "embed_head", "embed head"),
            (whisper_dir / "model.bin", "whisper_model_bin", "Whisper model")]


def input_hashes() -> dict[str, str]:
    """sha256 of each input file, by hash key (the model JSON's `sha256`)."""
    return {key: file_sha256(path) for path, key, _ in input_files()}


def filled_word_logp(ev: WhisperEvidence) -> np.ndarray:
    """Transcript log-probability of every word; a word not scored exactly (outside the top-k by
    first token) gets its first-token log-probability (an upper bound), capped at the lowest
    scored word's, so it never outranks a word that was scored."""
    lp = np.asarray(ev.word_logp, np.float64).copy()
    scored = ~np.isnan(lp)
    if not scored.all():
        cap = lp[scored].min() if scored.any() else 0.0
        lp[~scored] = np.minimum(np.asarray(ev.first_logp)[~scored], cap)
    return np.maximum(lp, LOGP_FLOOR)


def whisper_candidate_features(ev: WhisperEvidence, words) -> np.ndarray:
    """(n_words, len(WHISPER_FEATURE_NAMES)) Whisper's evidence for each word of `words` in turn."""
    index = {w: i for i, w in enumerate(ev.words)}
    lp_all = filled_word_logp(ev)
    lp = lp_all[[index[w] for w in words]]
    first = np.maximum(np.asarray(ev.first_logp, np.float64)[[index[w] for w in words]], LOGP_FLOOR)
    top = int(np.argmax(lp))
    says_other = float(ev.transcript != "" and ev.transcript not in index)
    rows = []
    for j, w in enumerate(words):
        rival = np.max(np.delete(lp, j)) if len(lp) > 1 else LOGP_FLOOR
        rows.append([lp[j], lp[j] - rival, first[j], float(j == top), float(ev.transcript == w), says_other,
                     float(ev.transcript == ""), ev.no_speech_prob, max(ev.avg_logprob, LOGP_FLOOR)])
    return np.asarray(rows, np.float64)


def extra_candidate_features(ev: WhisperEvidence, words, n_samples: int, vocabulary=None) -> np.ndarray:
    """(n_words, len(EXTRA_FEATURE_NAMES)): transcript is a known word meaning something else than
    the candidate; seconds of speech the VAD kept."""
    from brave_sim.voice.vocabulary import DEFAULT

    vocab = vocabulary or DEFAULT
    said = ev.transcript
    meaning = (lambda w: (vocab.command(w).kind, vocab.command(w).value) if w in vocab else ("other", w))
    known = said in vocab or said in KNOWN_OTHER_WORDS
    rows = [[float(known and meaning(said) != meaning(w)), n_samples / SAMPLE_RATE] for w in words]
    return np.asarray(rows, np.float64)


def all_candidate_features(ev: WhisperEvidence, words, n_samples: int) -> np.ndarray:
    """Whisper's base and extra features side by side (ALL_WHISPER_FEATURE_NAMES)."""
    return np.column_stack([whisper_candidate_features(ev, words), extra_candidate_features(ev, words, n_samples)])


ALL_WHISPER_FEATURE_NAMES = WHISPER_FEATURE_NAMES + EXTRA_FEATURE_NAMES


class WhisperFusion(FusedWordDecision):
    """Back-end `fusion-whisper`: embed head + kws fold nets (ONNX) + Whisper tiny.en + the classifier."""

    name = "fusion-whisper"
    split_path = KWS_SPLIT

    def __init__(self, words=None, model_dir: str | os.PathLike | None = None, threshold: float | None = None,
                 whisper_dir: str | os.PathLike | None = None):
        model_dir = Path(model_dir) if model_dir else FUSION_WHISPER_DIR
        meta_path = model_dir / META_FILE
        if not meta_path.is_file():
            raise BraveError(f"no fusion-whisper model in {model_dir} "
                             "(train one: python -m research.voice.fusion_whisper_margin_cv --export known_other).")
        self.meta = json.loads(meta_path.read_text())
        names = tuple(self.meta["classifier"]["feature_names"])
        known = tuple(FEATURE_NAMES) + ALL_WHISPER_FEATURE_NAMES
        n_base = len(FEATURE_NAMES) + len(WHISPER_FEATURE_NAMES)
        extra = names[n_base:]
        if names[:n_base] != known[:n_base] or not set(extra) <= set(EXTRA_FEATURE_NAMES) \
                or len(set(extra)) != len(extra):
            raise BraveError("the fusion-whisper model was trained on other features; retrain it.")
        self._columns = [known.index(n) for n in names]
        want = self.meta["sha256"]
        for path, key, what in input_files(whisper_dir):
            check_sha256(path, want.get(key), f"the {what} fusion-whisper was trained beside")
        self.classes: list[str] = list(self.meta["classes"])
        self.model = FusionModel.from_dict(self.meta["classifier"], names)
        self.threshold = self.model.threshold if threshold is None else float(threshold)
        self.embed = EmbedSpotter(EMBED_DIR)
        if list(self.embed.classes) != self.classes:
            raise BraveError("the embed head's classes differ from fusion-whisper's; retrain fusion-whisper.")
        self._nets = cpu_session(FUSION_EMBED_DIR / NETS_FILE)
        w = self.meta["whisper"]
        self.whisper = WhisperScorer(self.words, n_frames=w["n_frames"], top_k=w["top_k"], model_dir=whisper_dir,
                                     max_tokens=w["max_tokens"])
        self._ignore = set(self.words) - set(words) if words is not None else set()

    def candidates(self, samples: np.ndarray) -> tuple[list[str], np.ndarray]:
        """(words, (n_words, features)): every source's evidence for each command word."""
        words, f = candidate_features(self.embed.probabilities(samples),
                                      fold_net_probabilities(self._nets, samples), self.classes)
        ev = self.whisper.score(samples)
        return words, np.column_stack([f, all_candidate_features(ev, words, len(samples))])[:, self._columns]

