"""A live microphone in the voice path: device -> endpointer -> listener, in its own thread.

`LiveInput` owns one PortAudio stream (brave_sim.voice.microphone). PortAudio's thread only
queues blocks; this thread measures their level, cuts them into utterances (Endpointer) and
hands those to a VoiceListener. A device that stops (unplugged, sound server gone: the stream
goes inactive, or no block comes for `stall_s`) is a fault: it is reported, nothing is heard
meanwhile, and the device is opened again every `retry_s` until it comes back. The control
loop never waits on any of it: it reads `events()` and the listener's commands.

`LiveVoiceChannel` is the loop's voice channel for `voice.kind = "speech"` with
`voice.input = "mic"`: the wearer speaks into the device; the simulated user's words go nowhere.
"""
from __future__ import annotations

import logging
import queue
import threading
import time

from brave_sim.clock import Clock, WallClock
from brave_sim.errors import BraveError
from brave_sim.voice.listener import Endpointer, VoiceListener
from brave_sim.voice.microphone import level_db, open_input, portaudio, rescan, to_voice_rate
from brave_sim.voice.recognizer import DEFAULT_BACKEND, CommandRecognizer

log = logging.getLogger("brave_sim.voice")


class LiveInput:
    """Reads `device` until `stop()`, giving each utterance to `on_utterance(Utterance)`.

    `events()` drains what happened since the last call, stamped with clock time: "voice_level"
    (loudest and quietest block in dBFS, every `level_every_s`), "voice_fault" and
    "voice_restored". `faults` counts the faults, `level` is the last block's dBFS.
    The device is opened in the constructor, so a missing one is a BraveError there.
    """

    def __init__(self, on_utterance, clock: Clock | None = None, device: str | int | None = None,
                 endpointer: Endpointer | None = None, level_every_s: float = 1.0,
                 stall_s: float = 2.0, start_grace_s: float = 5.0, retry_s: float = 1.0):
        self.on_utterance = on_utterance
        self.clock = clock or WallClock()
        self.device = device
        self.endpointer = endpointer or Endpointer()
        self.level_every_s, self.stall_s = level_every_s, stall_s
        self.start_grace_s, self.retry_s = start_grace_s, retry_s
        self.level: float | None = None
        self.faults = 0
        self.overflows = 0
        self.down = False  # a fault is open: nothing is heard until the device is back
        self._blocks: queue.Queue = queue.Queue(maxsize=256)
        self._events: list[dict] = []
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._levels: list[float] = []
        self._level_due = level_every_s
        self._stream = self._open()

    # ------------------------------------------------------------ the device
    def _open(self):
        stream = open_input(self.device, callback=self._callback)
        stream.start()
        self._opened_at, self._last_block = time.monotonic(), None
        self.rate = stream.samplerate
        self.device_name = portaudio().query_devices(stream.device)["name"]
        return stream

    def _callback(self, indata, frames, time_info, status) -> None:
        """PortAudio's thread: stamp the block and queue it, nothing else."""
        if status.input_overflow:
            self.overflows += 1
        try:
            self._blocks.put_nowait((indata.copy(), self.clock.now()))
        except queue.Full:
            self.overflows += 1

    def _stalled(self) -> str | None:
        """Why the open stream has stopped delivering, or None while it is fine."""
        now = time.monotonic()
        if not self._stream.active:
            return "the input stream stopped (device or sound server gone)"
        if self._last_block is None:
            if now - self._opened_at > self.start_grace_s:
                return f"no audio came in {self.start_grace_s:.0f} s after opening the device"
        elif now - self._last_block > self.stall_s:
            return f"no audio for {self.stall_s:.1f} s"
        return None

    def _close_stream(self) -> None:
        stream, self._stream = self._stream, None
        if stream is not None:
            try:
                stream.abort()
                stream.close()
            except Exception:  # noqa: BLE001 - a vanished device may not close cleanly
                pass

    def _reopen(self) -> None:
        try:
            self._stream = self._open()
        except BraveError:
            try:  # a device that came back under a new index needs a fresh device list
                rescan()
                self._stream = self._open()
            except (BraveError, portaudio().PortAudioError):
                return
        self.down = False
        self._event("voice_restored", device=str(self.device if self.device is not None else "default"))
        log.warning("voice: input device back, listening again")

    # ------------------------------------------------------------ the thread
    def start(self) -> "LiveInput":
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="voice-input", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        self._close_stream()

    def events(self) -> list[dict]:
        with self._lock:
            out, self._events = self._events, []
        return out

    def _event(self, name: str, **fields) -> None:
        with self._lock:
            self._events.append({"event": name, "t": round(self.clock.now(), 4), **fields})

    def _run(self) -> None:
        while not self._stopping.is_set():
            if self._stream is None:
                self._stopping.wait(self.retry_s)
                if not self._stopping.is_set():
                    self._reopen()
                continue
            try:
                block, t_end = self._blocks.get(timeout=0.1)
            except queue.Empty:
                reason = self._stalled()
                if reason is not None:
                    self._fault(reason)
                continue
            self._last_block = time.monotonic()
            self._hear(to_voice_rate(block, self.rate), t_end)

    def _fault(self, reason: str) -> None:
        self.faults += 1
        self.down = True
        self._close_stream()
        self._blocks = queue.Queue(maxsize=256)
        self.endpointer.reset()  # half an utterance from before the fault is not a word
        self._event("voice_fault", message=reason)
        log.warning("voice: %s; the arm gets no voice commands until the device is back", reason)

    def _hear(self, samples, t_end: float) -> None:
        self.level = level_db(samples)
        self._levels.append(self.level)
        if t_end >= self._level_due:
            self._event("voice_level", db_max=round(max(self._levels), 1), db_min=round(min(self._levels), 1))
            self._levels = []
            self._level_due = t_end + self.level_every_s
        for utterance in self.endpointer.feed(samples, t_end):
            self.on_utterance(utterance)


class LiveVoiceChannel:
    """The loop's voice channel on a live input device: the listener's commands, the device's
    level and faults (`events()`, logged by the voice stage). `say` is the simulated user's
    voice, which no one hears here: the person at the microphone speaks instead.

    `backend` names the recogniser's back-end and `profile` a voice profile folder when no
    `recognizer` is given (scenario options, voice.profile); `early_fire_frames` goes to the
    Endpointer (None: its default)."""

    name = "speech (live input device)"

    def __init__(self, clock: Clock, device: str | int | None = None,
                 recognizer: CommandRecognizer | None = None, backend: str | None = None,
                 profile=None, early_fire_frames: int | None = None, **input_options):
        if not clock.realtime:
            raise BraveError("a live input device needs wall time (the loop picks it for voice.input = 'mic').")
        self.recognizer = recognizer or CommandRecognizer(backend or DEFAULT_BACKEND, profile=profile)
        self.listener = VoiceListener(self.recognizer, clock).start()
        try:
            endpointer = Endpointer(self.recognizer.vad, early_fire_frames=early_fire_frames)
            self.input = LiveInput(self.listener.submit, clock, device, endpointer, **input_options).start()
        except BaseException:
            self.listener.stop()
            raise

    @property
    def faults(self) -> int:
        return self.input.faults

    def say(self, word: str, t: float) -> float:
        return t

    def poll(self, t: float):
        return self.listener.poll(t)

    def events(self) -> list[dict]:
        return self.input.events()

    def close(self) -> None:
        self.input.stop()
        self.listener.stop()
