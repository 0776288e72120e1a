"""espeak-ng renders from the *train* voice variants, grouped by voice, for the verifier's pool.

Why (round 7): fusion-whisper's verifier learned only from the eight Speech Commands words; the
other ten vocabulary words (arm, elbow, grip, ...) exist only as espeak-ng speech. This pool lets
the out-of-fold classifier see them, each render tagged with its voice variant so that the CV
folds keep a voice on one side. Caveat, measured and stated: the embed head and the kws nets were
trained on renders of these same train variants, so their evidence here is in-sample (too
confident); only Whisper's is truly out of sample. The test variants are never used.
"""
from __future__ import annotations

import numpy as np

from brave_sim.voice.dataset import UNKNOWN
from brave_sim.voice.vocabulary import DEFAULT


def render_train_voices(per_word: int = 8, other_words: int = 42, seed: int = 7) -> dict:
    """{"audio", "folder" (word or _unknown_), "voice" (variant), "source"} of train-variant renders:
    `per_word` of every vocabulary word and one of each of the first `other_words` non-command words."""
    from brave_sim.voice._audio import espeak
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.dataset import load_split
    from research.voice.train_kws import ESPEAK_OTHER_WORDS, voice_name

    split = load_split(KWS_SPLIT)
    variants, accents = split["espeak_variants"]["train"], split["espeak_accents"]
    rng = np.random.default_rng(seed)
    out = {"audio": [], "folder": [], "voice": [], "source": []}
    items = [(w, w) for w in DEFAULT.words for _ in range(per_word)]
    items += [(w, UNKNOWN) for w in ESPEAK_OTHER_WORDS[:other_words]]
    for word, folder in items:
        accent = accents[rng.integers(len(accents))]
        variant = variants[rng.integers(len(variants))]
        speed, pitch = int(rng.integers(120, 200)), int(rng.integers(25, 75))
        out["audio"].append(espeak(word, voice_name(accent, variant), speed, pitch))
        out["folder"].append(folder)
        out["voice"].append(variant)
        out["source"].append(f"espeak:{word}:{voice_name(accent, variant)}:s{speed}:p{pitch}")
    return out


def voice_folds(voices, n_folds: int = 5) -> np.ndarray:
    """Each render's CV fold: its voice variant's place in the sorted list of variants, mod n_folds."""
    order = {v: i % n_folds for i, v in enumerate(sorted(set(voices)))}
    return np.array([order[v] for v in voices])
