"""`brave voice-eval`: measure a back-end on a folder of labelled clips (Speech Commands layout).

Command words are scored right when the recognised word means the same command (so a synonym
counts); `_unknown_` and word folders outside the vocabulary (on, off) are non-command speech,
where any command is a false accept; `_silence_` files are cut into 1 s segments of noise.
Clips of speakers a trained back-end saw (train or threshold tuning, see kws_split.json) are
left out, so its figures are for voices it never heard; likewise, for a back-end with a split,
only the noise files of the test part (`dataset.noise_part(path) == "test"`) count: the train
noise was learned from and the validation noise set thresholds (`all_noise=True` counts every
noise file). Latency is the compute time from the
end of the utterance to the command (VAD + recogniser), one thread.
"""
from __future__ import annotations

import json
import resource
from pathlib import Path

import numpy as np

from brave_sim.progress import tasks_of
from brave_sim.voice._audio import read_wav, segments_of
from brave_sim.voice.dataset import SILENCE, UNKNOWN, list_clips, load_split, noise_part
from brave_sim.voice.recognizer import CommandRecognizer

NONE = "(none)"


def seen_speakers(recognizer: CommandRecognizer) -> set[str]:
    """Speakers the back-end was trained or tuned on (empty for back-ends trained elsewhere)."""
    path = getattr(recognizer.backend, "split_path", None)
    if path is None or not Path(path).is_file():
        return set()
    speakers = load_split(path)["speakers"]
    return set(speakers.get("train", [])) | set(speakers.get("val", []))


def has_split(recognizer: CommandRecognizer) -> bool:
    """Whether the back-end was trained or tuned on part of the development data (kws_split.json)."""
    path = getattr(recognizer.backend, "split_path", None)
    return path is not None and Path(path).is_file()


def held_out_clips(clips, seen: set[str], noise_test_only: bool):
    """The clips a back-end never learned from or tuned on, and how many of each kind were left out."""
    kept, left_speech, left_noise = [], 0, 0
    for c in clips:
        if c.folder == SILENCE and noise_test_only and noise_part(c.path, 0) != "test":
            left_noise += 1
        elif c.speaker is not None and c.speaker in seen:
            left_speech += 1
        else:
            kept.append(c)
    return kept, left_speech, left_noise


def evaluate(data_dir, recognizer: CommandRecognizer, limit: int | None = None, all_noise: bool = False,
             progress=None) -> dict:
    """The figures of `recognizer` on the held-out clips of `data_dir` (see the module's docstring);
    `progress` (brave_sim.progress, None: silent) counts the files."""
    vocab = recognizer.vocabulary
    seen = seen_speakers(recognizer)
    noise_test_only = has_split(recognizer) and not all_noise
    clips, excluded, excluded_noise = held_out_clips(list_clips(data_dir), seen, noise_test_only)
    by_folder: dict[str, list] = {}
    for c in clips:
        by_folder.setdefault(c.folder, []).append(c)
    if limit:
        by_folder = {folder: items[:limit] for folder, items in by_folder.items()}
    rows, latencies = [], []
    task = tasks_of(progress).task(sum(map(len, by_folder.values())), "clips")
    for folder, items in sorted(by_folder.items()):
        task.update(f"clips of {folder}")
        for c in items:
            audio = read_wav(c.path)
            pieces = segments_of(audio, 1.0) if folder == SILENCE else [audio]
            for piece in pieces:
                command = recognizer.recognize(piece)
                latencies.append(recognizer.last_timing["total_s"])
                rows.append((folder, command.word if command else None))
            task.advance()
    task.update("clips")
    task.close()
    result = summarise(rows, latencies, vocab, recognizer.backend_name, excluded)
    result["excluded_noise_files"] = int(excluded_noise)
    result["noise_files"] = "test part only" if noise_test_only else "all"
    return result


def summarise(rows, latencies, vocab, backend: str, excluded: int = 0) -> dict:
    """The figures of one evaluation from (true folder, recognised word or None) pairs."""
    per_word, fa_by_folder = {}, {}
    words = sorted({f for f, _ in rows if f in vocab})
    for word in words:
        want = vocab.command(word)
        got = [w for f, w in rows if f == word]
        ok = [w is not None and (vocab.command(w).kind, vocab.command(w).value) == (want.kind, want.value)
              for w in got]
        per_word[word] = float(np.mean(ok))
    non_command = sorted({f for f, _ in rows if f not in vocab})
    for folder in non_command:
        got = [w for f, w in rows if f == folder]
        fa_by_folder[folder] = float(np.mean([w is not None for w in got]))
    speech_other = [w is not None for f, w in rows if f not in vocab and f != SILENCE]
    silence = [w is not None for f, w in rows if f == SILENCE]
    n_right = sum(per_word[w] * sum(1 for f, _ in rows if f == w) for w in words)
    n_words = sum(1 for f, _ in rows if f in vocab)
    true_labels = words + ([UNKNOWN] if speech_other else []) + ([SILENCE] if silence else [])
    pred_labels = sorted({w for _, w in rows if w is not None}) + [NONE]
    matrix = np.zeros((len(true_labels), len(pred_labels)), int)
    for f, w in rows:
        t = f if f in vocab else (SILENCE if f == SILENCE else UNKNOWN)
        matrix[true_labels.index(t), pred_labels.index(w if w is not None else NONE)] += 1
    lat = np.asarray(latencies) * 1000.0
    return {
        "backend": backend,
        "accuracy": float(n_right / n_words) if n_words else None,
        "per_word": per_word,
        "false_accept_unknown": float(np.mean(speech_other)) if speech_other else None,
        "false_accept_silence": float(np.mean(silence)) if silence else None,
        "false_accept_by_folder": fa_by_folder,
        "latency_ms": {"p50": float(np.percentile(lat, 50)), "p95": float(np.percentile(lat, 95)),
                       "max": float(lat.max())},
        "n_clips": {"command": n_words, "non_command_speech": len(speech_other), "silence_segments": len(silence)},
        "excluded_seen_speaker_clips": int(excluded),
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "confusion": {"true": true_labels, "predicted": pred_labels, "matrix": matrix.tolist()},
    }


def write_report(result: dict, out: Path) -> list[Path]:
    """OUT/voice_eval.json and OUT/confusion.png."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    (out / "voice_eval.json").write_text(json.dumps(result, indent=1) + "\n")
    conf = result["confusion"]
    m = np.asarray(conf["matrix"], float)
    frac = m / np.maximum(m.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(1 + 0.45 * len(conf["predicted"]), 1 + 0.4 * len(conf["true"])))
    ax.imshow(frac, cmap="Blues", vmin=0, vmax=1)
    ax.set_xticks(range(len(conf["predicted"])), conf["predicted"], rotation=60, ha="right")
    ax.set_yticks(range(len(conf["true"])), conf["true"])
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            if m[i, j]:
                ax.text(j, i, int(m[i, j]), ha="center", va="center", fontsize=7,
                        color="white" if frac[i, j] > 0.5 else "black")
    ax.set_xlabel("recognised")
    ax.set_ylabel("spoken")
    ax.set_title(f"{result['backend']}: accuracy {result['accuracy'] or 0:.1%}")
    fig.tight_layout()
    fig.savefig(out / "confusion.png", dpi=110)
    plt.close(fig)
    return [out / "voice_eval.json", out / "confusion.png"]


def format_report(result: dict) -> str:
    lines = [f"back-end {result['backend']}: {result['n_clips']}"
             f" (left out {result['excluded_seen_speaker_clips']} clips of speakers it was tuned on"
             f" and {result.get('excluded_noise_files', 0)} noise files it learned from or was tuned on;"
             f" noise files counted: {result.get('noise_files', 'all')})"]
    for word, acc in result["per_word"].items():
        lines.append(f"  {word:10s} {acc:6.1%}")
    acc = result["accuracy"]
    lines.append(f"accuracy {acc:.1%}" if acc is not None else "accuracy n/a (no command words)")
    for key in ("false_accept_unknown", "false_accept_silence"):
        if result[key] is not None:
            lines.append(f"{key.replace('_', ' ')} {result[key]:.1%}")
    for folder, fa in result["false_accept_by_folder"].items():
        lines.append(f"  false accepts on {folder}: {fa:.1%}")
    lat = result["latency_ms"]
    lines.append(f"latency p50 {lat['p50']:.1f} ms, p95 {lat['p95']:.1f} ms")
    return "\n".join(lines)
