"""A MODEL of the voice path: words recognised with a set accuracy, rejection rate and delay.

Stands in for VAD + ASR in simulation (the real path is brave_sim.voice.channel). A word said
at t is heard after it has been spoken (`word_s`) plus the recogniser's latency; it comes out
right with probability `accuracy`, is dropped with probability `rejection_rate`, and is
otherwise heard as another word of the vocabulary (95% / 2% by default: a named option, not a
measurement). `MeasuredVoiceChannel` takes per-word rates, durations and latency from a voice
evaluation instead (`voice.kind = "measured"`), what the study uses.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brave_sim.interfaces import Command
from brave_sim.voice.vocabulary import DEFAULT, Vocabulary


class _QueuedCommands:
    """What both voice models share: recognised commands wait in a queue until heard."""

    def _enqueue(self, heard: str, heard_at: float) -> None:
        command = self.vocabulary.command(heard, confidence=float(self.rng.uniform(0.6, 1.0)),
                                          t=heard_at, latency_s=self.latency_s)
        if command is not None:
            self._queue.append((heard_at, command))
            self._queue.sort(key=lambda item: item[0])

    def poll(self, t: float) -> list[Command]:
        """Every command recognised by time t, oldest first."""
        ready = [c for when, c in self._queue if when <= t]
        self._queue = [(when, c) for when, c in self._queue if when > t]
        return ready

    def close(self) -> None:
        self._queue.clear()


class SimulatedVoiceChannel(_QueuedCommands):
    """Model of a voice channel with say(word, t) and poll(t) -> list[Command]."""

    name = "simulated (recognition model)"

    def __init__(self, accuracy: float = 0.95, rejection_rate: float = 0.02,
                 latency_s: float = 0.3, word_s: float = 0.6,
                 vocabulary: Vocabulary = DEFAULT, rng: np.random.Generator | None = None):
        if not 0.0 <= accuracy <= 1.0 or not 0.0 <= rejection_rate <= 1.0 - accuracy + 1e-12:
            raise ValueError("need 0 <= accuracy <= 1 and 0 <= rejection_rate <= 1 - accuracy")
        self.accuracy, self.rejection_rate = float(accuracy), float(rejection_rate)
        self.latency_s, self.word_s = float(latency_s), float(word_s)
        self.vocabulary = vocabulary
        self.rng = rng or np.random.default_rng(0)
        self._queue: list[tuple[float, Command]] = []
        self.said = 0
        self.dropped = 0
        self.misheard = 0

    def say(self, word: str, t: float) -> float:
        """Start saying `word` at t; returns when the speaker has finished saying it."""
        self.said += 1
        done = float(t) + self.word_s
        heard_at = done + self.latency_s
        u = self.rng.random()
        if u < self.accuracy:
            heard = word
        elif u < self.accuracy + self.rejection_rate:
            self.dropped += 1
            return done
        else:
            others = [w for w in self.vocabulary.words if w != word]
            heard = others[int(self.rng.integers(len(others)))]
            self.misheard += 1
        self._enqueue(heard, heard_at)
        return done


# ------------------------------------------------------------------ measured rates
MEASURED_NAME = "measured-rates voice model"


@dataclass(frozen=True)
class VoiceRates:
    """Per spoken word: the chance of each recognised word (None = nothing), and its duration.

    Built by `load_voice_rates` from a `brave voice-eval` voice_eval.json (its confusion matrix,
    held-out speakers) and a word_durations.json (research/voice/word_durations.py).
    `measured` names the words the evaluation had real clips of; the others got `fallback`."""

    outcomes: dict          # word -> (tuple of recognised word or None, tuple of probabilities)
    durations: dict         # word -> (median_s, p90_s)
    latency_s: float
    measured: tuple
    fallback: dict
    source: str

    def p_right(self, word: str) -> float:
        heard, probs = self.outcomes[word]
        return float(sum(p for h, p in zip(heard, probs) if h == word))


def load_voice_rates(eval_path, durations_path=None, vocabulary: Vocabulary = DEFAULT,
                     hangover_s: float = 0.3, default_word_s: float = 0.6) -> VoiceRates:
    """Rates from a voice evaluation: each real word's row of the confusion matrix as measured;
    every vocabulary word without real clips gets the mean of the real words (right, nothing
    heard, misheard spread evenly over the other words). Latency = the endpointer's hangover
    (speech offset to utterance end) + the measured median compute time."""
    import json
    from pathlib import Path

    result = json.loads(Path(eval_path).read_text())
    conf = result["confusion"]
    true, predicted = list(conf["true"]), list(conf["predicted"])
    matrix = np.asarray(conf["matrix"], float)
    outcomes, right, none = {}, [], []
    for i, word in enumerate(true):
        if word not in vocabulary or matrix[i].sum() <= 0:
            continue
        row = matrix[i] / matrix[i].sum()
        heard = tuple(None if p == "(none)" else p for p in predicted)
        outcomes[word] = (heard, tuple(float(x) for x in row))
        right.append(float(sum(p for h, p in zip(heard, row) if h == word)))
        none.append(float(sum(p for h, p in zip(heard, row) if h is None)))
    if not outcomes:
        raise ValueError(f"{eval_path} has no confusion rows for vocabulary words")
    measured = tuple(outcomes)
    p_right, p_none = float(np.mean(right)), float(np.mean(none))
    p_wrong = max(0.0, 1.0 - p_right - p_none)
    words = list(vocabulary.words)
    for word in words:
        if word in outcomes:
            continue
        others = [w for w in words if w != word]
        heard = (word, None) + tuple(others)
        probs = (p_right, p_none) + tuple(p_wrong / len(others) for _ in others)
        outcomes[word] = (heard, probs)
    durations = {}
    if durations_path is not None:
        table = json.loads(Path(durations_path).read_text()).get("words", {})
        durations = {w: (float(d["median_s"]), float(d.get("p90_s", d["median_s"]))) for w, d in table.items()}
    for word in words:
        durations.setdefault(word, (default_word_s, default_word_s))
    latency = float(hangover_s) + float(result["latency_ms"]["p50"]) / 1000.0
    return VoiceRates(outcomes, durations, latency, measured,
                      {"p_right": p_right, "p_none": p_none, "p_misheard": p_wrong},
                      f"{result.get('backend', '?')} on {result.get('n_clips', {}).get('command', '?')} "
                      f"held-out words ({Path(eval_path).name})")


class MeasuredVoiceChannel(_QueuedCommands):
    """Model of a voice channel recognising each word at the rates a voice evaluation measured.

    A word takes its measured duration (drawn around the median, p90 as the spread), is heard
    `latency_s` after it ends, and comes out as the evaluation's confusion row says: itself,
    another word, or nothing. Same say / poll interface as SimulatedVoiceChannel."""

    name = MEASURED_NAME

    def __init__(self, rates: VoiceRates, vocabulary: Vocabulary = DEFAULT,
                 rng: np.random.Generator | None = None):
        self.rates, self.vocabulary = rates, vocabulary
        self.latency_s = rates.latency_s
        self.rng = rng or np.random.default_rng(0)
        self.name = f"{MEASURED_NAME} ({rates.source})"
        self._queue: list[tuple[float, Command]] = []
        self.said = self.dropped = self.misheard = 0

    def duration(self, word: str) -> float:
        median, p90 = self.rates.durations.get(word, (0.6, 0.6))
        spread = max(0.0, p90 - median) / 1.2816
        return float(max(0.2, median + spread * self.rng.standard_normal()))

    def expected_duration(self, word: str) -> float:
        return float(self.rates.durations.get(word, (0.6, 0.6))[0])

    def say(self, word: str, t: float) -> float:
        """Start saying `word` at t; returns when the speaker has finished saying it."""
        self.said += 1
        done = float(t) + self.duration(word)
        heard_at = done + self.latency_s
        heard_words, probs = self.rates.outcomes.get(word, ((word,), (1.0,)))
        k = int(np.searchsorted(np.cumsum(probs), self.rng.random() * sum(probs), side="right"))
        heard = heard_words[min(k, len(heard_words) - 1)]
        if heard is None:
            self.dropped += 1
            return done
        if heard != word:
            self.misheard += 1
        self._enqueue(heard, heard_at)
        return done
