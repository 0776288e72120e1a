"""The shipped round-5 back-ends on speech_train's validation speakers: the non-test yardstick
embed-sc is compared with before any test look.

    python -m research.voice.sc_baselines     # after sc_features (copy 0)

`embed` and `fusion-embed` were trained on ~85 speakers of the test folder's development part and
never heard a speech_train speaker, so these validation speakers are new voices to them, as to
embed-sc's head (fitted on the training speakers only). Every clip is the cached VAD-trimmed
utterance (stopped clips count as rejected); false accepts are on bed and cat.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from brave_sim.paths import shared_data_dir
from brave_sim.voice.dataset import UNKNOWN
from research.voice.sc_features import DEFAULT_CACHE, load_features, trimmed_shard


def baseline_figures(data: Path, cache: Path, shards: int = 2) -> dict:
    from brave_sim.voice.recognizers.embed_head import EmbedHead
    from brave_sim.voice.recognizers.fusion_embed import EmbedKwsFusion, candidate_features

    x, clips, passed = load_features(data, cache, 1, shards)
    audio = [None] * len(clips)
    for s in range(shards):
        for i, a in zip(range(s, len(clips), shards), trimmed_shard(data, cache, s, shards)[0]):
            audio[i] = a
    va = [i for i, c in enumerate(clips) if c.split == "validation"]
    fusion = EmbedKwsFusion()
    head = EmbedHead()
    classes = head.classes
    p_embed = head.probabilities(x[0, va].astype(np.float32))
    out = {}
    th_embed = float(head.meta["threshold"])
    got = {"embed": [], "fusion-embed": []}
    for j, i in enumerate(va):
        if not passed[i]:
            got["embed"].append(None)
            got["fusion-embed"].append(None)
            continue
        b = int(p_embed[j].argmax())
        w = classes[b]
        got["embed"].append(w if w in fusion.words and p_embed[j, b] >= th_embed else None)
        words, feats = candidate_features(p_embed[j], fusion.kws_probabilities(audio[i]), classes)
        k, p = fusion.model.best(feats)
        got["fusion-embed"].append(words[k] if p >= fusion.threshold else None)
    labels = np.array([clips[i].label for i in va])
    spoken = np.array([clips[i].word for i in va])
    for name, g in got.items():
        g = np.array([w or "" for w in g])
        cmd = labels != UNKNOWN
        out[name] = {"accuracy": float((g[cmd] == labels[cmd]).mean()),
                     "fa_other": float((g[~cmd] != "").mean()),
                     **{f"fa_{w}": float((g[spoken == w] != "").mean()) for w in ("bed", "cat")},
                     "per_word": {w: float((g[labels == w] == w).mean()) for w in sorted(set(labels[cmd]))},
                     "n_command": int(cmd.sum()), "n_other": int((~cmd).sum())}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=shared_data_dir() / "speech_train")
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    p.add_argument("--out", type=Path, default=None, help="write the figures (JSON) here")
    a = p.parse_args(argv)
    res = baseline_figures(a.data, a.cache)
    text = json.dumps(res, indent=1)
    print(text)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
