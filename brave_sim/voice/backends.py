"""Speech-recognition back-ends: each turns one speech utterance into a word or a rejection.

A back-end answers `transcribe(samples) -> (word, confidence)` with `word=None` when what was
said is not one of its words (out of vocabulary, noise, or too unsure). Mapping words to
commands is the vocabulary's job, not the back-end's.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice._onnx import cpu_session
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.features import fit_to_clip, log_mel

MODELS_DIR = Path(__file__).resolve().parent / "models"



def top_word(classes, p: np.ndarray, threshold: float) -> tuple[str | None, float]:
    """The spotters' rejection rule: the top class, unless it is `_unknown_`/`_silence_` or under
    the threshold (then None), with its probability."""
    best = int(p.argmax())
    word = classes[best]
    if word in (UNKNOWN, SILENCE) or p[best] < threshold:
        return None, float(p[best])
    return word, float(p[best])

class KeywordSpotter:
    """The small trained network (ONNX, run by onnxruntime on one thread) over log-mel frames.

    Rejects when its top class is `_unknown_` / `_silence_` or its softmax confidence is under
    the threshold tuned on validation speakers (kws.json). Knows the words it was trained on.
    """

    name = "kws"

    def __init__(self, model_dir: str | os.PathLike | None = None, threshold: float | None = None):
        model_dir = Path(model_dir) if model_dir else MODELS_DIR
        onnx_path, meta_path = model_dir / "kws.onnx", model_dir / "kws.json"
        if not onnx_path.is_file() or not meta_path.is_file():
            raise BraveError(f"no keyword-spotting model in {model_dir} "
                             "(train one: python -m research.voice.train_kws).")
        self.meta = json.loads(meta_path.read_text())
        self.classes: list[str] = list(self.meta["classes"])
        self.threshold = float(self.meta["threshold"] if threshold is None else threshold)
        self.split_path = model_dir / "kws_split.json"
        self._session = cpu_session(onnx_path)

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(c for c in self.classes if c not in (UNKNOWN, SILENCE))

    def probabilities(self, samples: np.ndarray) -> np.ndarray:
        out = self._session.run(None, {"logmel": log_mel(fit_to_clip(samples)[None])})[0][0]
        if self.meta.get("output") == "probs":  # an ensemble exports its mean softmax
            return out
        e = np.exp(out - out.max())
        return e / e.sum()

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        return top_word(self.classes, self.probabilities(samples), self.threshold)


class PocketSphinx:
    """CMU pocketsphinx with its bundled US-English model, held to a JSGF grammar of the words.

    Rejection: the grammar also holds `garbage` words (a few hundred common English words, none a
    command), so other speech lands on one of those instead of being forced onto the nearest
    command; `min_posterior` can further reject hypotheses whose lattice posterior is low (on the
    validation speakers it cost more right words than it saved false accepts, so it is 0).
    `garbage=False` is the plain vocabulary-constrained decoder, which never rejects speech.
    """

    name = "pocketsphinx"
    #: its settings (garbage words, posterior 0) were chosen on the keyword spotter's train/val speakers
    split_path = MODELS_DIR / "kws_split.json"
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


class Whisper:
    """faster-whisper (CTranslate2) from a local model folder; optional, imported only here.

    The transcript counts only when it is exactly one of the words (punctuation and case aside),
    so a sentence or an unknown word is a rejection, not the nearest command.
    """

    name = "whisper"

    def __init__(self, words, model_dir: str | os.PathLike | None = None, min_logprob: float = -1.0):
        model_dir = model_dir or os.environ.get("BRAVE_WHISPER_MODEL")
        if not model_dir or not Path(model_dir).is_dir():
            raise BraveError("the whisper back-end needs a local faster-whisper model folder "
                             "(--model-dir DIR or $BRAVE_WHISPER_MODEL); nothing is downloaded.")
        try:
            from faster_whisper import WhisperModel
        except ImportError:
            raise BraveError("the whisper back-end needs faster-whisper (pip install faster-whisper).") from None
        self._words = tuple(words)
        self.min_logprob = min_logprob
        self._model = WhisperModel(str(model_dir), device="cpu", compute_type="int8",
                                   cpu_threads=1, local_files_only=True)

    @property
    def words(self) -> tuple[str, ...]:
        return self._words

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        audio = np.asarray(samples, np.float32) / 32768.0
        segments, _ = self._model.transcribe(audio, language="en", beam_size=1, vad_filter=False,
                                             initial_prompt=", ".join(self._words))
        segments = list(segments)
        text = "".join(s.text for s in segments).lower()
        word = "".join(ch for ch in text if ch.isalpha() or ch == " ").strip()
        if not segments or word not in self._words:
            return None, 0.0
        logprob = float(np.mean([s.avg_logprob for s in segments]))
        if logprob < self.min_logprob:
            return None, float(np.exp(logprob))
        return word, float(np.exp(logprob))


BACKENDS = ("kws", "embed", "embed-sc", "embed-sc-dev", "fusion", "fusion-embed", "fusion-sc-dev", "fusion-whisper",
            "pocketsphinx",
            "pocketsphinx-plain", "whisper")


def make_backend(name: str, words, model_dir=None):
    """The back-end called `name`, knowing `words`, or a BraveError naming the choices."""
    if name == "kws":
        return KeywordSpotter(model_dir)
    if name == "embed":
        from brave_sim.voice.embed import EmbedSpotter
        return EmbedSpotter(model_dir)
    if name in ("embed-sc", "embed-sc-dev"):
        from brave_sim.voice.embed import EMBED_SC_DEV_DIR, EMBED_SC_DIR, EmbedSpotter
        spotter = EmbedSpotter(model_dir or (EMBED_SC_DIR if name == "embed-sc" else EMBED_SC_DEV_DIR))
        spotter.name = name
        return spotter
    if name == "fusion":
        from brave_sim.voice.fusion import FusionRecognizer
        return FusionRecognizer(words, model_dir)
    if name == "fusion-embed":
        from brave_sim.voice.fusion_embed import EmbedKwsFusion
        return EmbedKwsFusion(words, model_dir)
    if name == "fusion-sc-dev":
        from brave_sim.voice.fusion_sc_dev import ScDevKwsFusion
        return ScDevKwsFusion(words, model_dir)
    if name == "fusion-whisper":
        from brave_sim.voice.fusion_whisper import WhisperFusion
        return WhisperFusion(words, model_dir)
    if name == "pocketsphinx":
        return PocketSphinx(words)
    if name == "pocketsphinx-plain":
        return PocketSphinx(words, garbage=False)
    if name == "whisper":
        return Whisper(words, model_dir)
    raise BraveError(f"unknown voice back-end {name!r}; choose one of {', '.join(BACKENDS)}.")
