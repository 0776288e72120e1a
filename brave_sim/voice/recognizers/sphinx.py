"""Back-end `pocketsphinx`: CMU pocketsphinx's bundled US-English model held to a JSGF grammar
of the command words plus common English "garbage" words, so other speech is rejected."""
from __future__ import annotations

import os

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice.recognizers._base import KWS_SPLIT


class PocketSphinx:
    """CMU pocketsphinx with its bundled US-English model, held to a JSGF grammar of the words.

    Rejection: the grammar also holds `garbage` words (a few hundred common English words, none a
    command), so other speech lands on one of those instead of being forced onto the nearest
    command; `min_posterior` can further reject hypotheses whose lattice posterior is low (0: off,
    as chosen on the validation speakers). `garbage=False` is the plain vocabulary-constrained
    decoder, which never rejects speech.
    """

    name = "pocketsphinx"
    #: its settings (garbage words, posterior 0) were chosen on the development clips' train/val speakers
    split_path = KWS_SPLIT
    GARBAGE = ("a the and to of it is that was for you with as at be this have from or one had "
               "by but not what all were we when can said there use an each which she do how "
               "if will way about many then them would like so these her make thing see him "
               "two has look more day could come did my sound number people first water been "
               "call who oil now find get made may part over new take only little work know "
               "place year live me back give most very after our just name good man think say "
               "great where help through much before line too mean old any same tell boy "
               "follow came want show also around form three small set put end does another "
               "well large must big even such because turn here why ask went men read need "
               "land home us move try kind again change play air away animal house page "
               "letter mother answer found study still learn should world high every near add "
               "food between own below country plant last school father keep tree never start "
               "city earth eye light thought head under story saw few while along might close "
               "something seem next hard begin life always those both paper together got group "
               "often run until side feet car mile night walk white sea began grow took river "
               "four carry state once book hear without second later miss idea enough eat face "
               "watch far real almost let above girl sometimes young talk soon list song being "
               "leave family zero five six seven eight nine bed bird cat dog happy marvin "
               "sheila wow backward forward visual learn off on").split()

    def __init__(self, words, garbage: bool = True, min_posterior: float = 0.0):
        import pocketsphinx

        model = pocketsphinx.get_model_path()
        config = pocketsphinx.Config(hmm=os.path.join(model, "en-us", "en-us"),
                                     dict=os.path.join(model, "en-us", "cmudict-en-us.dict"),
                                     lm=None, loglevel="FATAL", bestpath=True)
        self._decoder = pocketsphinx.Decoder(config)
        known = [w for w in dict.fromkeys(words) if self._decoder.lookup_word(w)]
        missing = sorted(set(words) - set(known))
        if missing:
            raise BraveError(f"pocketsphinx's dictionary lacks {', '.join(missing)}.")
        self._words = tuple(known)
        fillers = [g for g in dict.fromkeys(self.GARBAGE)
                   if garbage and g not in self._words and self._decoder.lookup_word(g)]
        self.min_posterior = min_posterior
        rule = " | ".join(list(self._words) + fillers)
        self._decoder.add_jsgf_string("commands", f"#JSGF V1.0;\ngrammar commands;\npublic <c> = {rule};\n")
        self._decoder.activate_search("commands")

    @property
    def words(self) -> tuple[str, ...]:
        return self._words

    def _decode(self, samples: np.ndarray) -> tuple[str, float]:
        d = self._decoder
        d.start_utt()
        d.process_raw(np.asarray(samples, np.int16).tobytes(), full_utt=True)
        d.end_utt()
        hyp = d.hyp()
        return (hyp.hypstr.strip() if hyp else ""), (float(hyp.prob) if hyp else 0.0)

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        word, posterior = self._decode(samples)
        if word not in self._words or posterior < self.min_posterior:
            return None, posterior
        return word, posterior
