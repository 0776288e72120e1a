"""Does the training data's codec matter? A back-end on the development `val` speakers' WAV clips
against the same clips encoded as speech_train was (Ogg/Opus, libsndfile compression level 0.9)
and decoded.

    python -m research.voice.codec_check [--backend bcresnet] [--model-dir DIR] [--out FILE.json]

Why: speech_train is stored as Opus and the test clips stay WAV, so a network trained mostly on
Opus might hear WAV differently. This measures the mismatch out of fold (17 development speakers,
never a test speaker, whose WAV clips no back-end trained on): command words right, other-speech
false accepts, and how many clips change their answer with the codec alone.
"""
from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.paths import shared_data_dir
from brave_sim.voice.dataset import SILENCE, load_split, tuning_pieces
from brave_sim.voice.recognizer import CommandRecognizer
from brave_sim.voice.recognizers import KWS_SPLIT

COMPRESSION_LEVEL = 0.9   # speech_train's (../shared/data/README.md)


def opus_round_trip(samples: np.ndarray, rate: int = 16000) -> np.ndarray:
    """int16 samples encoded to Ogg/Opus as speech_train was, and decoded again."""
    import soundfile as sf

    buf = io.BytesIO()
    sf.write(buf, samples, rate, format="OGG", subtype="OPUS", compression_level=COMPRESSION_LEVEL)
    buf.seek(0)
    x, got = sf.read(buf, dtype="int16")
    if got != rate:
        raise BraveError(f"the Opus round trip came back at {got} Hz, not {rate} Hz.")
    return np.asarray(x if x.ndim == 1 else x[:, 0], np.int16)


def measure(recognizer: CommandRecognizer, pieces) -> dict:
    """Per codec: command words right, other-speech false accepts; clips whose answer changes.
    `pieces`: (clip, its WAV samples), as `dataset.tuning_pieces` gives them."""
    commands = set(recognizer.vocabulary.words)
    rows = []
    for c, wav in pieces:
        heard = []
        for audio in (wav, opus_round_trip(wav)):
            cmd = recognizer.recognize(audio)
            heard.append(cmd.word if cmd else None)
        rows.append((c.folder, *heard))
    out = {"clips": len(rows)}
    for i, codec in ((1, "wav"), (2, "opus")):
        cmd_rows = [r for r in rows if r[0] in commands]
        other = [r for r in rows if r[0] not in commands]
        out[codec] = {"command_words": len(cmd_rows),
                      "right": sum(r[i] == r[0] for r in cmd_rows),
                      "other_speech": len(other),
                      "false_accepts": sum(r[i] is not None for r in other)}
        out[codec]["right_rate"] = out[codec]["right"] / max(1, len(cmd_rows))
        out[codec]["false_accept_rate"] = out[codec]["false_accepts"] / max(1, len(other))
    out["answer_changed"] = sum(r[1] != r[2] for r in rows)
    out["changed"] = [{"word": r[0], "wav": r[1], "opus": r[2]} for r in rows if r[1] != r[2]]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", default="bcresnet")
    p.add_argument("--model-dir", type=Path, default=None)
    p.add_argument("--data", type=Path, default=None, help="default: ../shared/data/speech")
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args(argv)
    root = a.data or shared_data_dir() / "speech"
    val = load_split(KWS_SPLIT)["speakers"]["val"]
    pieces = [(c, x) for c, x in tuning_pieces(root, val) if c.folder != SILENCE]   # speech, not noise
    rec = CommandRecognizer(a.backend, model_dir=a.model_dir)
    res = {"backend": a.backend, "model_dir": str(a.model_dir) if a.model_dir else None,
           "speakers": len(val), "other_speech_folders": sorted({c.folder for c, _ in pieces} - set(rec.vocabulary.words)),
           **measure(rec, pieces)}
    for codec in ("wav", "opus"):
        f = res[codec]
        print(f"{codec}: {f['right']}/{f['command_words']} command words right, "
              f"{f['false_accepts']}/{f['other_speech']} other-speech false accepts")
    print(f"answers changed by the codec alone: {res['answer_changed']} of {res['clips']}")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
