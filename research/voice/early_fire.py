"""Early firing (Endpointer.early_fire_frames) measured offline on the development speakers.

    python -m research.voice.early_fire [--frames 0,1,2,3,4,5,6] [--repeat] [--out FILE.json]

Each piece of `dataset.tuning_pieces` for the kws_split.json `val` speakers (their clips, and the
validation noise segments; never a test speaker) is streamed through the live path's pieces:
0.5 s of zeros + the piece + 1.0 s of zeros, fed to an Endpointer in 64 ms blocks, every
utterance it returns decided by VoiceListener.hear (the listener thread's own rule). A piece's
outcome is the first command emitted (none: rejected); `extra` counts commands after the first.
`cut_frames` is, for a command, how many 32 ms frames after the piece's last VAD speech frame
(Silero over 0.5, the piece alone) the utterance it was heard in was cut. Setting 0 is
endpointed recognition; `--repeat`: Endpointer(early_fire_repeat=True) for every setting;
`--early-threshold T`: Endpointer(early_fire_threshold=T) for every setting. Recognitions of identical audio are computed once.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.clock import SimClock
from brave_sim.paths import shared_data_dir
from brave_sim.voice._audio import SAMPLE_RATE
from brave_sim.voice.dataset import SILENCE, load_split, tuning_pieces
from brave_sim.voice.listener import Endpointer, VoiceListener
from brave_sim.voice.recognizer import DEFAULT_BACKEND, CommandRecognizer
from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.vad import FRAME

LEAD_S, TAIL_S, BLOCK = 0.5, 1.0, 1024


class CachedRecognizer:
    """The recogniser, with each distinct audio recognised once (same answers, less compute)."""

    def __init__(self, inner: CommandRecognizer):
        self.inner, self.vad = inner, inner.vad
        self._memo: dict[bytes, tuple] = {}
        self.last_timing: dict[str, float] = {}

    def recognize(self, samples, t=0.0):
        key = hashlib.sha1(np.asarray(samples, np.int16).tobytes()).digest()
        if key not in self._memo:
            self._memo[key] = (self.inner.recognize(samples), dict(self.inner.last_timing))
        command, self.last_timing = self._memo[key]
        return command


def stream_piece(recognizer, piece: np.ndarray, frames: int, repeat: bool = False,
                 early_threshold: float | None = None) -> list[tuple[str, float]]:
    """(word, cut time in s from the piece's start) of every command the live path emits."""
    lead = int(LEAD_S * SAMPLE_RATE)
    audio = np.concatenate([np.zeros(lead, np.int16), piece, np.zeros(int(TAIL_S * SAMPLE_RATE), np.int16)])
    endpointer = Endpointer(recognizer.vad, early_fire_frames=frames, early_fire_repeat=repeat,
                            early_fire_threshold=early_threshold)
    listener = VoiceListener(recognizer, SimClock())
    utterances = []
    for i in range(0, len(audio), BLOCK):
        chunk = audio[i:i + BLOCK]
        utterances += endpointer.feed(chunk, (i + len(chunk)) / SAMPLE_RATE)
    utterances += endpointer.flush(len(audio) / SAMPLE_RATE)
    out = []
    for u in utterances:
        command = listener.hear(u)
        if command is not None:
            out.append((command.word, u.t_end - lead / SAMPLE_RATE))
    return out


def speech_end_s(vad, piece) -> float | None:
    probs = vad.frame_probabilities(piece)
    speech = np.flatnonzero(probs >= 0.5)
    return (speech[-1] + 1) * FRAME / SAMPLE_RATE if len(speech) else None


def measure(settings, backend: str = DEFAULT_BACKEND, root: Path | None = None, repeat: bool = False,
            early_threshold: float | None = None) -> dict:
    inner = CommandRecognizer(backend)
    recognizer = CachedRecognizer(inner)
    vocab = inner.vocabulary
    speakers = load_split(KWS_SPLIT)["speakers"]["val"]
    pieces = list(tuning_pieces(root or shared_data_dir() / "speech", speakers))
    rows = {k: [] for k in settings}
    t0 = time.time()
    for n, (clip, piece) in enumerate(pieces):
        kind = "command" if clip.folder in vocab else ("noise" if clip.folder == SILENCE else "other")
        end = speech_end_s(inner.vad, piece)
        for k in settings:
            heard = stream_piece(recognizer, piece, k, repeat, early_threshold)
            word = heard[0][0] if heard else None
            right = kind == "command" and word is not None and \
                (vocab.command(word).kind, vocab.command(word).value) == \
                (vocab.command(clip.folder).kind, vocab.command(clip.folder).value)
            cut = None if not heard or end is None else round((heard[0][1] - end) * SAMPLE_RATE / FRAME, 2)
            rows[k].append({"folder": clip.folder, "kind": kind, "word": word, "right": bool(right),
                            "extra": len(heard) - 1 if heard else 0, "cut_frames": cut})
        if n % 20 == 0:
            print(f"{n}/{len(pieces)} pieces, {time.time() - t0:.0f} s", flush=True)
    level = Endpointer(inner.vad, early_fire_threshold=early_threshold).early_threshold   # None resolved
    return {"backend": backend, "settings": list(settings), "repeat": repeat, "early_threshold": level,
            "speakers": "kws_split val",
            "lead_s": LEAD_S, "tail_s": TAIL_S, "block": BLOCK,
            "summary": {str(k): summarise(rows[k]) for k in settings},
            "rows": {str(k): rows[k] for k in settings}}


def summarise(rows) -> dict:
    def of(kind):
        return [r for r in rows if r["kind"] == kind]
    cmd, other, noise = of("command"), of("other"), of("noise")
    cuts = [r["cut_frames"] for r in rows if r["word"] is not None and r["cut_frames"] is not None]
    return {"command": len(cmd), "right": sum(r["right"] for r in cmd),
            "wrong": sum(r["word"] is not None and not r["right"] for r in cmd),
            "rejected": sum(r["word"] is None for r in cmd),
            "other": len(other), "other_fa": sum(r["word"] is not None for r in other),
            "noise": len(noise), "noise_fa": sum(r["word"] is not None for r in noise),
            "pieces_with_extra": sum(r["extra"] > 0 for r in rows),
            "cut_frames_p50": float(np.median(cuts)) if cuts else None,
            "cut_frames_p95": float(np.percentile(cuts, 95)) if cuts else None}


def format_summary(result: dict) -> str:
    lines = ["frames | right / command | wrong | rejected | other-speech FA | noise FA | pieces with 2+ commands"
             " | cut after speech end (frames) p50 / p95"]
    for k, s in result["summary"].items():
        lines.append(f"{k:>6} | {s['right']}/{s['command']} ({s['right'] / s['command']:.1%}) | {s['wrong']} | "
                     f"{s['rejected']} | {s['other_fa']}/{s['other']} ({s['other_fa'] / max(s['other'], 1):.1%}) | "
                     f"{s['noise_fa']}/{s['noise']} | {s['pieces_with_extra']} | "
                     f"{s['cut_frames_p50']} / {s['cut_frames_p95']}")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--frames", default="0,1,2,3,4,5,6")
    p.add_argument("--backend", default=DEFAULT_BACKEND)
    p.add_argument("--repeat", action="store_true", help="Endpointer(early_fire_repeat=True)")
    p.add_argument("--early-threshold", type=float, default=None,
                   help="Endpointer(early_fire_threshold=...): the VAD level of a pause for early firing")
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args()
    result = measure([int(x) for x in a.frames.split(",")], a.backend, repeat=a.repeat,
                     early_threshold=a.early_threshold)
    print(format_summary(result))
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
