"""The voice channel the control loop talks to: a simulated user's words in, commands out.

`say(word, t)`: the simulated user speaks `word` starting at time t. Its audio is a real
Speech Commands clip of that word by a speaker the keyword spotter never heard (the held-out
list in models/kws_split.json), or, for words no recording holds (elbow, grip, ...) or with
`clip_source="espeak"`, espeak-ng with a held-out voice variant. `poll(t)` returns the commands
whose recognition has finished by time t.

Timing. The utterance ends at t + its length. With a `SimClock` (headless, deterministic), the
recogniser runs in the caller's thread when `poll` first sees the speech has ended, and the
command is stamped t_end + latency, where latency is the recogniser's measured compute time
rounded up to `latency_quantum_s` (default 0.1 s, above the p95 of every back-end measured, so the
same tick sees the command on every run); `fixed_latency_s` fixes it outright. The simulated
clock never moves during recognition. With a `WallClock`, a `VoiceListener` thread recognises in
the background and `poll` only drains its queue, so it never blocks the loop.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from brave_sim.clock import Clock, SimClock
from brave_sim.errors import BraveError
from brave_sim.interfaces import Command
from brave_sim.paths import shared_data_dir
from brave_sim.voice._audio import SAMPLE_RATE, espeak, read_wav
from brave_sim.voice.dataset import load_split, speaker_of
from brave_sim.voice.listener import Utterance, VoiceListener
from brave_sim.voice.recognizer import DEFAULT_BACKEND, CommandRecognizer
from brave_sim.voice.recognizers import KWS_SPLIT

CLIP_SOURCES = ("speech-commands", "espeak")


class ClipPicker:
    """Chooses the audio a simulated user says: held-out real clips, else held-out espeak voices."""

    def __init__(self, source: str = "speech-commands", seed: int = 0, speech_dir: Path | None = None,
                 split_path: Path | None = None):
        if source not in CLIP_SOURCES:
            raise BraveError(f"unknown clip source {source!r}; choose one of {', '.join(CLIP_SOURCES)}.")
        self.source = source
        self.rng = np.random.default_rng(seed)
        self.speech_dir = Path(speech_dir) if speech_dir else shared_data_dir() / "speech"
        split = load_split(split_path or KWS_SPLIT)
        self.speakers = set(split["speakers"]["test"])
        self.variants = list(split["espeak_variants"]["test"])
        self.accents = list(split["espeak_accents"])
        self._clips: dict[str, list[Path]] = {}

    def real_clips(self, word: str) -> list[Path]:
        if word not in self._clips:
            folder = self.speech_dir / word
            self._clips[word] = sorted(p for p in folder.glob("*.wav") if speaker_of(p) in self.speakers) \
                if folder.is_dir() else []
        return self._clips[word]

    def audio(self, word: str) -> tuple[np.ndarray, str]:
        """(int16 samples, where they came from)."""
        clips = self.real_clips(word) if self.source == "speech-commands" else []
        if clips:
            path = clips[self.rng.integers(len(clips))]
            return read_wav(path), f"speech-commands:{path.parent.name}/{path.name}"
        accent = self.accents[self.rng.integers(len(self.accents))]
        variant = self.variants[self.rng.integers(len(self.variants))]
        voice = f"{accent}+{variant}" if variant else accent
        speed, pitch = int(self.rng.integers(120, 200)), int(self.rng.integers(25, 75))
        return espeak(word, voice, speed, pitch), f"espeak:{voice}:s{speed}:p{pitch}"


class SpeechVoiceChannel:
    """Simulated speech through the real recogniser; see the module doc for the timing rules.

    `backend` names the recogniser's back-end and `profile` a voice profile folder when no
    `recognizer` is given (scenario options, voice.profile).
    """

    def __init__(self, recognizer: CommandRecognizer | None = None, clock: Clock | None = None,
                 seed: int = 0, clip_source: str = "speech-commands", speech_dir: Path | None = None,
                 latency_quantum_s: float = 0.1, fixed_latency_s: float | None = None,
                 backend: str | None = None, profile: str | Path | None = None):
        self.recognizer = recognizer or CommandRecognizer(backend or DEFAULT_BACKEND, profile=profile)
        self.clock = clock or SimClock()
        self.picker = ClipPicker(clip_source, seed, speech_dir)
        self.latency_quantum_s = latency_quantum_s
        self.fixed_latency_s = fixed_latency_s
        self._queued: list[Utterance] = []
        self._ready: list[Command] = []
        #: (t_said, word said, source, recognised word or None, t_command, measured compute s)
        self.log: list[dict] = []
        self._listener = VoiceListener(self.recognizer, self.clock).start() if self.clock.realtime else None

    def say(self, word: str, t: float) -> float:
        """The simulated user starts saying `word` at time t; returns when the clip ends.

        No recognition happens here (see `poll`).
        """
        samples, source = self.picker.audio(word.lower())
        t_end = t + len(samples) / SAMPLE_RATE
        self.submit(samples, t_end, label=word.lower(), source=source, t_said=t)
        return t_end

    def submit(self, samples: np.ndarray, t_end: float, label: str = "", source: str = "audio",
               t_said: float | None = None) -> None:
        """Any utterance (e.g. from a microphone endpointer) that ended at clock time t_end."""
        utt = Utterance(np.asarray(samples, np.int16), float(t_end), label)
        self.log.append({"t_said": t_said, "word": label, "source": source, "t_end": float(t_end)})
        if self._listener is not None:
            self._listener.submit(utt)
        else:
            self._queued.append(utt)
            self._queued.sort(key=lambda u: u.t_end)

    def poll(self, t: float) -> list[Command]:
        if self._listener is not None:
            return self._listener.poll(t)
        while self._queued and self._queued[0].t_end <= t:
            self._recognise_now(self._queued.pop(0))
        ready = [c for c in self._ready if c.t <= t]
        self._ready = [c for c in self._ready if c.t > t]
        return sorted(ready, key=lambda c: c.t)

    def _recognise_now(self, utt: Utterance) -> None:
        command = self.recognizer.recognize(utt.samples)
        measured = self.recognizer.last_timing["total_s"]
        latency = self.fixed_latency_s if self.fixed_latency_s is not None else \
            max(1, math.ceil(measured / self.latency_quantum_s - 1e-9)) * self.latency_quantum_s
        entry = next(e for e in reversed(self.log) if e["t_end"] == utt.t_end and e["word"] == utt.label)
        entry.update(recognised=command.word if command else None, compute_s=measured,
                     t_command=utt.t_end + latency if command else None)
        if command is not None:
            self._ready.append(Command(command.kind, command.value, command.word, command.confidence,
                                       t=utt.t_end + latency, latency_s=latency))

    def close(self) -> None:
        if self._listener is not None:
            self._listener.stop()
