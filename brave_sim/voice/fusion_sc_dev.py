"""Back-end `fusion-sc-dev` (issue 16, round 10): fusion-embed's ranker + verifier over the
`embed-sc-dev` head (2,272 speech_train speakers + the test folder's 85 development speakers) and
the same four kws fold nets.

Why: embed-sc-dev's top word is right ~93 % of the time out of fold, but its softmax threshold
rejects ~8 % of command words to hold false accepts to 1 %; in fusion-embed a second network's
evidence told right top words from wrong ones better than one head's softmax. Same features and
classifier as fusion-embed (fusion_embed.EmbedKwsFusion), fitted and thresholded out of fold on
non-test speakers (research/voice/fusion_sc_dev_cv.py). The kws nets are fusion-embed's file,
named by a relative path and hash-checked; the head's hash is checked too. The speakers it must
not be measured on are embed-sc-dev's split file's (it names the 85 development speakers the
kws nets heard as well).
"""
from __future__ import annotations

import os
from pathlib import Path

from brave_sim.voice.fusion_embed import NETS_FILE, EmbedKwsFusion

FUSION_SC_DEV_DIR = Path(__file__).resolve().parent / "models" / "fusion_sc_dev"
META_FILE = "fusion_sc_dev.json"
#: fusion-embed's fold nets, relative to FUSION_SC_DEV_DIR (one copy in git)
NETS_PATH = f"../fusion_embed/{NETS_FILE}"


class ScDevKwsFusion(EmbedKwsFusion):
    """Back-end `fusion-sc-dev`: embed-sc-dev head + kws fold nets + the fused classifier."""

    name = "fusion-sc-dev"
    meta_file = META_FILE
    recipe = "python -m research.voice.fusion_sc_dev_cv --export dev"

    def __init__(self, words=None, model_dir: str | os.PathLike | None = None, threshold: float | None = None,
                 embed_dir: str | os.PathLike | None = None):
        from brave_sim.voice.embed import EMBED_SC_DEV_DIR

        super().__init__(words, model_dir or FUSION_SC_DEV_DIR, threshold, embed_dir or EMBED_SC_DEV_DIR)
        self.split_path = self.embed.split_path
