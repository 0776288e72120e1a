"""The speech recognisers behind one registry: each turns one speech utterance into a word or a
rejection.

A back-end answers `transcribe(samples) -> (word, confidence)` with `word=None` when what was
said is not one of its words (out of vocabulary, noise, or too unsure), and knows its `words`.
Mapping words to commands is the vocabulary's job, not the back-end's. `BACKENDS` names the
shipped ones; research code may `register` more (they never become a `brave` choice).

Modules are imported when their back-end is made, so choosing pocketsphinx never loads
onnxruntime and the other way round.
"""
from __future__ import annotations

from typing import Callable

from brave_sim.errors import BraveError
from brave_sim.voice.recognizers._base import KWS_SPLIT, MODELS_DIR, top_word

#: the back-end a recogniser uses unless another is named (docs/voice.md tells why)
DEFAULT_BACKEND = "fusion-embed"


def _bcresnet(words, model_dir):
    from brave_sim.voice.recognizers.bcresnet import BCResNetSpotter
    return BCResNetSpotter(words, model_dir)


def _fusion_embed(words, model_dir):
    from brave_sim.voice.recognizers.fusion_embed import EmbedKwsFusion
    return EmbedKwsFusion(words, model_dir)


def _fusion_whisper(words, model_dir):
    from brave_sim.voice.recognizers.fusion_whisper import WhisperFusion
    return WhisperFusion(words, model_dir)


def _pocketsphinx(words, model_dir):
    from brave_sim.voice.recognizers.sphinx import PocketSphinx
    return PocketSphinx(words)


def _whisper(words, model_dir):
    from brave_sim.voice.recognizers.whisper import Whisper
    return Whisper(words, model_dir)


#: name -> factory(words, model_dir) of every shipped back-end
_SHIPPED: dict[str, Callable] = {"fusion-embed": _fusion_embed, "fusion-whisper": _fusion_whisper,
                                 "pocketsphinx": _pocketsphinx, "whisper": _whisper, "bcresnet": _bcresnet}
#: the shipped back-ends' names (the `--backend` choices)
BACKENDS = tuple(_SHIPPED)
_REGISTERED: dict[str, Callable] = {}


def register(name: str, factory: Callable) -> None:
    """Make `factory(words, model_dir)` known as back-end `name` in this process (research code);
    a shipped name cannot be replaced."""
    if name in _SHIPPED:
        raise BraveError(f"{name!r} is a shipped voice back-end; register another name.")
    _REGISTERED[name] = factory


def names() -> tuple[str, ...]:
    """Every back-end `make_backend` knows in this process: the shipped ones, then any registered."""
    return BACKENDS + tuple(n for n in _REGISTERED if n not in _SHIPPED)


def make_backend(name: str, words, model_dir=None):
    """The back-end called `name`, knowing `words`, or a BraveError naming the choices."""
    factory = _SHIPPED.get(name) or _REGISTERED.get(name)
    if factory is None:
        raise BraveError(f"unknown voice back-end {name!r}; choose one of {', '.join(names())}.")
    return factory(words, model_dir)


__all__ = ["BACKENDS", "DEFAULT_BACKEND", "KWS_SPLIT", "MODELS_DIR", "make_backend", "names", "register",
           "top_word"]
