"""The listener: recognition in its own thread, so the control loop only ever drains a queue.

Audio arrives as whole utterances (`submit`), from an `Endpointer` that cuts a live stream
(microphone, long WAV) at the VAD's speech offsets, or from a scripted simulated user. Each
command carries `latency_s`, the time from the end of the utterance handed over (the endpoint,
or an early cut) to the command, which is logged.

Early firing (`Endpointer(early_fire_frames=k)`, k > 0): after k frames under the early level
(`early_fire_threshold`, at or over the VAD threshold) within an utterance, the speech so far
goes to the listener as a partial utterance. If the recogniser accepts a word there, the command
is emitted at once and the utterance is marked fired: no more partials of it are recognised, and
at its endpoint it is recognised again only if speech resumed after the fired cut; that second
word is emitted only if it means another command than the fired one and the fired one was not
`stop`. A rejected partial changes nothing: the
endpoint recognises the whole utterance as without early firing (or, with `early_fire_repeat`, the
same pause's next partial, every k frames). k = 0: no partials (the endpointed utterance only).
In the listener's thread a partial is skipped when a newer piece of its utterance is waiting.
"""
from __future__ import annotations

import logging
import queue
import threading
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from brave_sim.clock import Clock, WallClock
from brave_sim.interfaces import Command
from brave_sim.voice._audio import SAMPLE_RATE
from brave_sim.voice.recognizer import CommandRecognizer
from brave_sim.voice.vad import CONTEXT, FRAME, SileroVAD

log = logging.getLogger("brave_sim.voice")

#: the Endpointer's default `early_fire_frames` (32 ms VAD frames; 0: endpointed utterances only),
#: chosen by the rule in docs/voice.md (issue 24, item 6) on the development speakers
EARLY_FIRE_FRAMES = 1
#: the Endpointer's default `early_fire_repeat` (a pause's partial again every k frames of pause),
#: chosen by the same rule's second look
EARLY_FIRE_REPEAT = True
#: the Endpointer's default `early_fire_threshold` (None: the VAD threshold): for early firing only,
#: a frame under it counts as pause; chosen by the rule's third look (docs/voice.md, issue 24 item 6)
EARLY_FIRE_THRESHOLD = 0.7


@dataclass(frozen=True)
class Utterance:
    samples: np.ndarray   # int16, 16 kHz
    t_end: float          # clock time at which the speech ended
    label: str = ""       # what the simulated user meant to say, if known (for logs)
    key: int | None = None    # the endpointer's number for the utterance (its partials share it)
    partial: bool = False     # an early cut of an utterance still open (Endpointer.early_fire_frames)
    speech_frames: int = 0    # frames from the start of `samples` to its last at the early level


class VoiceListener:
    """Runs `recognizer` on submitted utterances in a daemon thread.

    `submit` and `poll` never block: a full input queue drops the utterance (counted in
    `dropped`) rather than stall the caller. `log` keeps (label, word, t_end, latency_s).
    """

    def __init__(self, recognizer: CommandRecognizer, clock: Clock | None = None, max_pending: int = 16):
        self.recognizer = recognizer
        self.clock = clock or WallClock()
        self._inbox: queue.Queue[Utterance | None] = queue.Queue(maxsize=max_pending)
        self._outbox: deque[Command] = deque()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self.dropped = 0
        self.log: list[tuple[str, str | None, float, float]] = []
        self._fired: dict[int, tuple[Command, int]] = {}   # key -> (fired command, its speech_frames)

    def start(self) -> "VoiceListener":
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="voice-listener", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        if self._thread is not None:
            try:
                self._inbox.put(None, timeout=timeout)
            except queue.Full:
                pass
            self._thread.join(timeout)
            self._thread = None

    def submit(self, utterance: Utterance) -> bool:
        try:
            self._inbox.put_nowait(utterance)
            return True
        except queue.Full:
            self.dropped += 1
            log.warning("voice: listener busy, dropped an utterance (%d so far)", self.dropped)
            return False

    def poll(self, t: float | None = None) -> list[Command]:
        """Commands finished so far (by clock time `t`, if given), oldest first."""
        with self._lock:
            ready = [c for c in self._outbox if t is None or c.t <= t]
            for c in ready:
                self._outbox.remove(c)
        return ready

    def pending(self) -> int:
        return self._inbox.qsize()

    def _run(self) -> None:
        while True:
            item = self._inbox.get()
            if item is None:
                return
            if self.clock.realtime:
                self.clock.sleep_until(item.t_end)  # a scripted utterance ends in the future
            if item.partial and self._newer_waiting(item.key):
                continue                            # behind: the newer piece has more of the word
            self.hear(item)

    def _newer_waiting(self, key: int | None) -> bool:
        with self._inbox.mutex:
            return any(u is not None and u.key == key for u in self._inbox.queue)

    def hear(self, item: Utterance) -> Command | None:
        """Decide one utterance now, in the calling thread (the listener's thread calls it for each
        submitted one): the command emitted, or None. Partials follow the module's early-firing
        rule; `log` gets an entry for each emitted command and each rejected whole utterance."""
        fired = self._fired.get(item.key) if item.key is not None else None
        if fired is not None and (item.partial or item.speech_frames <= fired[1]):
            if not item.partial:
                del self._fired[item.key]   # endpoint of a fired utterance, nothing said after the cut
            return None
        command = self.recognizer.recognize(item.samples)
        # wall time: end of the utterance to now; simulated time (never advanced from this thread):
        # the recogniser's measured compute time
        latency = (max(0.0, self.clock.now() - item.t_end) if self.clock.realtime
                   else self.recognizer.last_timing["total_s"])
        if item.partial and command is None:
            return None                     # not heard yet: the endpoint decides
        if fired is not None:               # the endpoint of a fired utterance whose speech resumed
            del self._fired[item.key]
            first = fired[0]
            if command is None or first.kind == "stop" or \
                    (command.kind, command.value) == (first.kind, first.value):
                log.info("voice: %r after an early %s -> %s, not emitted", item.label or "speech", first.word,
                         command.word if command else "rejected")
                return None
        if item.partial and command is not None:
            for key in [k for k in self._fired if k < item.key]:  # utterances cut short by a reset
                del self._fired[key]
            self._fired[item.key] = (command, item.speech_frames)
        self.log.append((item.label, command.word if command else None, item.t_end, latency))
        log.info("voice: %r -> %s, %.0f ms after %s", item.label or "speech",
                 command.word if command else "rejected", latency * 1000,
                 "an early cut" if item.partial else "end of speech")
        if command is None:
            return None
        command = replace(command, t=item.t_end + latency, latency_s=latency)
        with self._lock:
            self._outbox.append(command)
        return command


class Endpointer:
    """Cuts a continuous 16 kHz stream into utterances at VAD offsets (streaming Silero VAD).

    Feed any block size to `feed(samples, t_block_end)`; it returns the utterances that ended in
    that block. Speech starts at a frame over `threshold` and ends after `hangover_s` below it.
    `early_fire_frames` = k > 0 (under the hangover's frames): each time an open utterance has
    been k frames below the early level (with `early_fire_repeat`, k, 2k, ... frames), the speech
    so far is also returned, as a partial utterance (`partial=True`, same `key`; the listener's
    early-firing rule is in the module doc). `early_fire_threshold` (>= threshold; None:
    EARLY_FIRE_THRESHOLD, raised to `threshold` if under it) is that level, under which a frame
    counts as pause for early firing only and at or over which it counts as speech in
    `speech_frames`; the endpoint's hangover keeps counting frames under `threshold`.
    """

    def __init__(self, vad: SileroVAD | None = None, threshold: float = 0.5, hangover_s: float = 0.3,
                 max_utterance_s: float = 3.0, pre_roll_s: float = 0.15,
                 early_fire_frames: int | None = None, early_fire_repeat: bool | None = None,
                 early_fire_threshold: float | None = None):
        self.vad = vad or SileroVAD()
        self.threshold = threshold
        self.hangover = int(hangover_s * SAMPLE_RATE / FRAME)
        self.max_frames = int(max_utterance_s * SAMPLE_RATE / FRAME)
        self.pre_roll = int(pre_roll_s * SAMPLE_RATE / FRAME)
        self.early = EARLY_FIRE_FRAMES if early_fire_frames is None else int(early_fire_frames)
        if self.early < 0:
            raise ValueError("early_fire_frames must be >= 0")
        self.repeat = EARLY_FIRE_REPEAT if early_fire_repeat is None else bool(early_fire_repeat)
        if early_fire_threshold is None:     # the default level, never under this VAD threshold
            self.early_threshold = max(threshold, EARLY_FIRE_THRESHOLD or threshold)
        else:
            self.early_threshold = float(early_fire_threshold)
            if not threshold <= self.early_threshold <= 1.0:
                raise ValueError("early_fire_threshold must lie between the VAD threshold and 1")
        self._count = 0
        self.reset()

    def reset(self) -> None:
        """Forget the stream so far (after a gap in it, e.g. a device that went away)."""
        self._buffer = np.zeros(0, np.int16)
        self._state = np.zeros((2, 1, 128), np.float32)
        self._context = np.zeros(CONTEXT, np.float32)
        self._history: deque[np.ndarray] = deque(maxlen=self.pre_roll)
        self._speech: list[np.ndarray] = []
        self._silent = 0
        self._quiet = 0          # frames under early_threshold since the last frame at or over it
        self._loud = False       # the open utterance has had a frame at or over early_threshold
        self._last_speech = 0

    def _prob(self, frame: np.ndarray) -> float:
        x = np.concatenate([self._context, frame.astype(np.float32) / 32768.0])[None]
        out, self._state = self.vad._session.run(None, {"input": x, "state": self._state, "sr": self.vad._sr})
        self._context = x[0, -CONTEXT:]
        return float(out[0, 0])

    def feed(self, samples: np.ndarray, t_block_end: float) -> list[Utterance]:
        self._buffer = np.concatenate([self._buffer, np.asarray(samples, np.int16)])
        n_frames = len(self._buffer) // FRAME
        done = []
        for i in range(n_frames):
            frame = self._buffer[i * FRAME:(i + 1) * FRAME]
            prob = self._prob(frame)
            speech = prob >= self.threshold
            if self._speech:
                self._speech.append(frame)
                self._silent = 0 if speech else self._silent + 1
                loud = prob >= self.early_threshold
                self._quiet = 0 if loud else self._quiet + 1
                if loud:
                    self._loud = True
                    self._last_speech = len(self._speech)
                ended = self._silent >= self.hangover or len(self._speech) >= self.max_frames
                if ended or self._early_cut():
                    frames_left = n_frames - i - 1 + (len(self._buffer) - n_frames * FRAME) / FRAME
                    t_end = t_block_end - frames_left * FRAME / SAMPLE_RATE
                    done.append(Utterance(np.concatenate(self._speech), t_end, key=self._count,
                                          partial=not ended, speech_frames=self._last_speech))
                if ended:
                    self._speech, self._silent, self._quiet = [], 0, 0
            elif speech:
                self._speech = list(self._history) + [frame]
                self._history.clear()
                self._count += 1
                self._loud = prob >= self.early_threshold
                self._last_speech = len(self._speech)
            else:
                self._history.append(frame)
        self._buffer = self._buffer[n_frames * FRAME:]
        return done

    def _early_cut(self) -> bool:
        if not 0 < self.early < self.hangover or self._quiet == 0 or not self._loud:
            return False                # a pause follows speech at the early level, not an onset
        return self._quiet % self.early == 0 if self.repeat else self._quiet == self.early

    def flush(self, t_end: float) -> list[Utterance]:
        """End of stream: speech still open becomes a last utterance ending at t_end."""
        if not self._speech:
            return []
        utt = Utterance(np.concatenate(self._speech + [self._buffer]), t_end, key=self._count,
                        speech_frames=self._last_speech)
        self._speech, self._silent, self._quiet, self._buffer = [], 0, 0, np.zeros(0, np.int16)
        return [utt]
