"""Acoustic evidence from pocketsphinx's speaker-independent US-English model, as numbers.

The keyword spotter learned from ~70 speakers; pocketsphinx's acoustic model from many more. Here
one utterance is decoded two ways with the same decoder and acoustic model, and the scores are
kept instead of only the words, so a small classifier (research/voice/fusion.py) can weigh them:

- `vocab`: a JSGF grammar of the command words only; the n-best list gives each word's best path
  score (how well the audio fits that word), the best word and its lattice posterior;
- `garbage`: the same words plus a few hundred common English words (`PocketSphinx.GARBAGE`),
  whose best hypothesis says whether other speech fits better than any command;
- `phones` (only with `phone_loop=True`): the all-phone loop (`en-us-phone.lm.bin`), the usual
  normaliser of a word's score into a confidence. Off: in speaker-grouped cross-validation the
  fusion did as well or better without it (72.8 % vs 67.2 % at 2 % false accepts, two folds) and
  it is the slowest of the three searches.

Scores are pocketsphinx's integer log scores (`logmath.log`), divided by the number of frames.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from brave_sim.errors import BraveError

#: score given to a word the n-best list never reached, per frame, below the best (a floor)
MISSING_GAP = 2000.0
N_BEST = 40


@dataclass
class SphinxEvidence:
    """pocketsphinx's view of one utterance (scores per frame, higher is better)."""
    n_frames: int
    vocab_best: str | None          # best command word under the vocabulary grammar
    vocab_score: float              # its path score
    vocab_posterior: float          # its lattice posterior (0..1)
    word_scores: dict               # word -> best n-best path score containing it (missing: absent)
    garbage_best: str | None        # best word once garbage words may win (a command or not)
    garbage_score: float
    garbage_posterior: float
    phone_score: float = float("nan")  # all-phone loop path score (phone_loop=True only)
    n_phones: int = 0                   # phones (not silence or noise) on that path


class SphinxScorer:
    """Decode an utterance with three searches of one pocketsphinx decoder and keep the scores."""

    def __init__(self, words, garbage_words=None, phone_loop: bool = False):
        import pocketsphinx

        from brave_sim.voice.recognizers.sphinx import PocketSphinx

        model = pocketsphinx.get_model_path()
        config = pocketsphinx.Config(hmm=os.path.join(model, "en-us", "en-us"),
                                     dict=os.path.join(model, "en-us", "cmudict-en-us.dict"),
                                     lm=None, loglevel="FATAL", bestpath=True)
        d = self._decoder = pocketsphinx.Decoder(config)
        self.words = tuple(w for w in dict.fromkeys(words) if d.lookup_word(w))
        missing = sorted(set(words) - set(self.words))
        if missing:
            raise BraveError(f"pocketsphinx's dictionary lacks {', '.join(missing)}.")
        garbage = PocketSphinx.GARBAGE if garbage_words is None else garbage_words
        fillers = [g for g in dict.fromkeys(garbage) if g not in self.words and d.lookup_word(g)]
        grammar = "#JSGF V1.0;\ngrammar {name};\npublic <c> = {rule};\n"
        d.add_jsgf_string("vocab", grammar.format(name="vocab", rule=" | ".join(self.words)))
        d.add_jsgf_string("garbage", grammar.format(name="garbage", rule=" | ".join(self.words + tuple(fillers))))
        self.phone_loop = phone_loop
        if phone_loop:
            d.add_allphone_file("phones", os.path.join(model, "en-us", "en-us-phone.lm.bin"))
        self._log = d.logmath.log

    def _run(self, search: str, pcm: bytes):
        d = self._decoder
        d.activate_search(search)
        d.start_utt()
        d.process_raw(pcm, full_utt=True)
        d.end_utt()
        return d.hyp()

    def score(self, samples: np.ndarray) -> SphinxEvidence:
        pcm = np.asarray(samples, np.int16).tobytes()
        d, log = self._decoder, self._log
        hyp = self._run("vocab", pcm)
        n = max(1, d.n_frames())
        word_scores: dict[str, float] = {}
        if hyp is not None:
            for h, _ in zip(d.nbest() or (), range(N_BEST)):
                if h is None:
                    continue
                w = h.hypstr.strip()
                if w in self.words:
                    s = log(h.score) / n
                    word_scores[w] = max(word_scores.get(w, -np.inf), s)
        vocab_best = hyp.hypstr.strip() if hyp is not None and hyp.hypstr.strip() in self.words else None
        vocab_score = log(hyp.best_score) / n if hyp is not None else -np.inf
        if vocab_best is not None:
            word_scores[vocab_best] = max(word_scores.get(vocab_best, -np.inf), vocab_score)
        vocab_post = float(hyp.prob) if hyp is not None else 0.0
        g = self._run("garbage", pcm)
        garbage_best = g.hypstr.strip() if g is not None and g.hypstr.strip() else None
        garbage_score = log(g.best_score) / n if g is not None else -np.inf
        garbage_post = float(g.prob) if g is not None else 0.0
        phone_score, n_phones = float("nan"), 0
        if self.phone_loop:
            p = self._run("phones", pcm)
            phones = p.hypstr.split() if p is not None else []
            phone_score = log(p.best_score) / n if p is not None else -np.inf
            n_phones = sum(1 for ph in phones if ph not in ("SIL", "+SPN+", "+NSN+"))
        return SphinxEvidence(n, vocab_best, vocab_score, vocab_post, word_scores, garbage_best,
                              garbage_score, garbage_post, phone_score, n_phones)
