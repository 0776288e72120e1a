"""The research back-ends (the options that lost, kept so their figures reproduce), registered
into brave_sim's recogniser registry for this process by `register()`.

`brave voice-eval --backend` offers only the shipped back-ends; research scripts, benchmarks and
tests call `register()` and then name these like any other (`CommandRecognizer("embed-sc")`).

    python -m research.voice.backends voice-eval DIR --backend kws [--out OUT]   # brave, research back-ends known
"""
from __future__ import annotations

from pathlib import Path

RESEARCH_MODELS_DIR = Path(__file__).resolve().parent / "models"
#: the head trained on speech_train's speakers (research/voice/train_embed_sc.py)
EMBED_SC_DIR = RESEARCH_MODELS_DIR / "embed_sc"
#: the same recipe + the test folder's non-test speakers' on/off/other words
EMBED_SC_DEV_DIR = RESEARCH_MODELS_DIR / "embed_sc_dev"


def _kws(words, model_dir):
    from research.voice.kws import KeywordSpotter
    return KeywordSpotter(model_dir)


def _embed(name: str, default_dir):
    def make(words, model_dir):
        from brave_sim.voice.recognizers.embed_head import EmbedSpotter
        spotter = EmbedSpotter(model_dir or default_dir)
        spotter.name = name
        return spotter
    return make


def _fusion(words, model_dir):
    from research.voice.fusion import FusionRecognizer
    return FusionRecognizer(words, model_dir)


def _fusion_sc_dev(words, model_dir):
    from research.voice.fusion_sc_dev import ScDevKwsFusion
    return ScDevKwsFusion(words, model_dir)


def _pocketsphinx_plain(words, model_dir):
    from brave_sim.voice.recognizers.sphinx import PocketSphinx
    return PocketSphinx(words, garbage=False)


def factories() -> dict:
    """name -> factory(words, model_dir) of every research back-end."""
    return {"kws": _kws, "embed": _embed("embed", None), "embed-sc": _embed("embed-sc", EMBED_SC_DIR),
            "embed-sc-dev": _embed("embed-sc-dev", EMBED_SC_DEV_DIR), "fusion": _fusion,
            "fusion-sc-dev": _fusion_sc_dev, "pocketsphinx-plain": _pocketsphinx_plain}


def register() -> tuple[str, ...]:
    """Make the research back-ends known to brave_sim.voice.recognizers.make_backend; their names."""
    from brave_sim.voice import recognizers

    for name, factory in factories().items():
        recognizers.register(name, factory)
    return tuple(factories())


if __name__ == "__main__":
    import sys

    from brave_sim.cli import main

    register()
    sys.exit(main(sys.argv[1:]))
