"""Back-end `fusion-sc-dev` (research): fusion-embed's ranker + verifier over the `embed-sc-dev`
head and the same kws fold nets (research/voice/fusion_sc_dev_cv.py fits and thresholds it out
of fold on non-test speakers; docs/voice.md has its figures).

Same features and classifier as fusion-embed (recognizers.fusion_embed.EmbedKwsFusion). The
model JSON names the kws nets by NETS_PATH (its hash key); the file is fusion-embed's shipped
one, hash-checked, and the head's hash is checked too. The speakers it must not be measured on
are embed-sc-dev's split file's.
"""
from __future__ import annotations

import os
from pathlib import Path

from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR, NETS_FILE, EmbedKwsFusion
from research.voice.backends import EMBED_SC_DEV_DIR

FUSION_SC_DEV_DIR = Path(__file__).resolve().parent / "models" / "fusion_sc_dev"
META_FILE = "fusion_sc_dev.json"
#: how the model JSON names fusion-embed's fold nets (one copy in git, in the shipped folder)
NETS_PATH = f"../fusion_embed/{NETS_FILE}"


class ScDevKwsFusion(EmbedKwsFusion):
    """Back-end `fusion-sc-dev`: embed-sc-dev head + kws fold nets + the fused classifier."""

    name = "fusion-sc-dev"
    meta_file = META_FILE
    recipe = "python -m research.voice.fusion_sc_dev_cv --export dev"

    def __init__(self, words=None, model_dir: str | os.PathLike | None = None, threshold: float | None = None,
                 embed_dir: str | os.PathLike | None = None):
        super().__init__(words, model_dir or FUSION_SC_DEV_DIR, threshold, embed_dir or EMBED_SC_DEV_DIR)
        self.split_path = self.embed.split_path

    def nets_path(self, model_dir: Path, network: str) -> Path:
        """NETS_PATH beside the model folder, or, where no fusion_embed folder lies beside it (the
        research models folder), fusion-embed's shipped file."""
        beside = model_dir / network
        return beside if beside.exists() or network != NETS_PATH else FUSION_EMBED_DIR / NETS_FILE
