"""Side-by-side figures of the voice back-ends (not a test): accuracy, false accepts, latency, memory.

    .venv/bin/python benchmarks/bench_voice_backends.py [--backends embed kws pocketsphinx] [--espeak-per-word 8]
        [--model-dir DIR]   (a kws / embed / fusion / fusion-embed model folder other than the shipped one, e.g. a candidate)

Each back-end runs in its own process pinned to one CPU core (memory = that process's peak RSS).
Real clips: the Speech Commands development set, held-out speakers only (those in
models/kws_split.json "test"; every back-end was trained and tuned on the others). Synthetic clips: every
vocabulary word said by espeak-ng voice variants that no model was trained on. Noise: for a back-end
with a split, only the test noise files (evaluate.py, since round 7), their number in the clips column.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # research/ (the espeak word list) is not installed


def _child(backend: str, data: str, out: str, limit: int | None, model_dir: str | None = None) -> None:
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    from brave_sim.voice.evaluate import evaluate
    from brave_sim.voice.recognizer import CommandRecognizer
    from research.voice.backends import register
    register()   # the research back-ends (kws, embed, fusion, ...)
    result = evaluate(data, CommandRecognizer(backend, model_dir=model_dir), limit)
    Path(out).write_text(json.dumps(result))


def render_espeak_set(root: Path, per_word: int, seed: int = 0) -> Path:
    """A Speech Commands style folder of espeak-ng words, held-out voices only."""
    from brave_sim.voice._audio import write_wav
    from brave_sim.voice.channel import ClipPicker
    from brave_sim.voice.vocabulary import DEFAULT
    from research.voice.train_kws import ESPEAK_OTHER_WORDS
    picker = ClipPicker("espeak", seed=seed)
    for word in list(DEFAULT.words) + ["_unknown_"]:
        (root / word).mkdir(parents=True, exist_ok=True)
        for i in range(per_word):
            said = ESPEAK_OTHER_WORDS[(i * 7 + seed) % len(ESPEAK_OTHER_WORDS)] if word == "_unknown_" else word
            write_wav(root / word / f"{said}_{i:02d}.wav", picker.audio(said)[0])
    return root


def run(backend: str, data: Path, limit: int | None, model_dir: Path | None = None) -> dict:
    with tempfile.NamedTemporaryFile(suffix=".json") as f:
        extra = [str(model_dir)] if model_dir and backend in ("kws", "embed", "fusion", "fusion-embed", "fusion-whisper", "whisper") else []
        subprocess.run([sys.executable, __file__, "--child", backend, str(data), f.name, str(limit or 0)] + extra,
                       check=True, cwd=ROOT)
        return json.loads(Path(f.name).read_text())


def row(name: str, set_name: str, r: dict) -> str:
    fa_u = r["false_accept_unknown"]
    fa_s = r["false_accept_silence"]
    return (f"| {name} | {set_name} | {r['accuracy']:.1%} | "
            f"{'-' if fa_u is None else f'{fa_u:.1%}'} | {'-' if fa_s is None else f'{fa_s:.1%}'} | "
            f"{r['latency_ms']['p50']:.1f} | {r['latency_ms']['p95']:.1f} | {r['max_rss_mb']:.0f} |")


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5]) or None,
               sys.argv[6] if len(sys.argv) > 6 else None)
        return 0
    p = argparse.ArgumentParser()
    p.add_argument("--backends", nargs="+", default=["embed", "kws", "fusion", "pocketsphinx", "pocketsphinx-plain"])
    p.add_argument("--data", type=Path, default=None)
    p.add_argument("--espeak-per-word", type=int, default=8)
    p.add_argument("--limit", type=int, default=None, help="clips per folder (quick look)")
    p.add_argument("--model-dir", type=Path, default=None, help="keyword-spotter (or whisper) model folder")
    a = p.parse_args()
    from brave_sim.paths import shared_data_dir
    data = a.data or shared_data_dir() / "speech"
    lines = ["| back-end | clips | accuracy | false accepts (other speech) | false accepts (noise) "
             "| latency p50 ms | latency p95 ms | peak RSS MB |", "|---|---|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp:
        synth = render_espeak_set(Path(tmp) / "espeak", a.espeak_per_word) if a.espeak_per_word else None
        for backend in a.backends:
            real = run(backend, data, a.limit, a.model_dir)
            print(f"{backend} real per word: " + ", ".join(f"{w} {v:.0%}" for w, v in real["per_word"].items()),
                  flush=True)
            noise = real["n_clips"]["silence_segments"]
            lines.append(row(backend, f"real, held-out speakers ({real['n_clips']['command']} words, "
                                      f"{noise} {real.get('noise_files', 'all')} noise segments)", real))
            if synth:
                s = run(backend, synth, None, a.model_dir)
                print(f"{backend} espeak per word: " + ", ".join(f"{w} {v:.0%}" for w, v in s["per_word"].items()),
                      flush=True)
                lines.append(row(backend, f"espeak-ng, held-out voices ({s['n_clips']['command']} words)", s))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
