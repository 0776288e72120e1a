"""Real recordings replayed as live sources: straight, or cut into trials that follow the intent.

Straight replay plays the file as recorded, paced by the clock (real time) or as fast as the
caller reads (`realtime=False`), looping if asked. Intent replay cuts recordings into labelled
trials by their annotations; when the simulated user intends "left", the next real "left" trial
plays. Trials are stitched with a raised-cosine crossfade from the old signal's continuation
into the new trial, so no step ever appears at a seam. This is how real EEG closes the loop.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from brave_sim.eeg._intent import IntentTimeline
from brave_sim.eeg.recordings import DEFAULT_LABEL_MAP, labelled_trials, load_recording
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, Chunk, SourceInfo

log = logging.getLogger(__name__)


def _as_raw(recording, ch_names, sfreq):
    if hasattr(recording, "get_data"):
        return recording
    return load_recording(recording, ch_names=ch_names, sfreq=sfreq)


def _empty(n_ch: int) -> Chunk:
    return Chunk(np.zeros((n_ch, 0), np.float32), np.zeros(0), {})


class ReplaySource:
    """Plays one recording straight (µV, float32), paced by the clock or as fast as read.

    `realtime=True`: each `read()` returns the samples due by `clock.now()`. `realtime=False`:
    each `read()` returns the next `chunk` samples, timestamps still at the recording's rate.
    At the end it stops (`finished`) or, with `loop=True`, starts over.
    """

    def __init__(self, recording, clock, realtime: bool = True, loop: bool = False,
                 chunk: int | None = None, ch_names=CYTON_DAISY_CHANNELS, sfreq: float = 125.0,
                 name: str | None = None):
        raw = _as_raw(recording, ch_names, sfreq)
        self.data = (raw.get_data() * 1e6).astype(np.float32)
        self.clock, self.realtime, self.loop = clock, realtime, loop
        self.info = SourceInfo(tuple(raw.ch_names), float(raw.info["sfreq"]), "uV",
                               name or f"replay:{raw.filenames[0] if raw.filenames and raw.filenames[0] else 'raw'}")
        self.chunk = int(chunk or max(1, round(self.info.sfreq / 8)))
        self.annotations = raw.annotations
        self._t0 = clock.now()
        self._emitted = 0
        self.finished = False
        self.closed = False

    def _due(self) -> int:
        if not self.realtime:
            return self.chunk
        return int(math.floor((self.clock.now() - self._t0) * self.info.sfreq + 1e-9)) + 1 - self._emitted

    def read(self) -> Chunk:
        n_ch, total = self.data.shape
        want = self._due()
        if self.closed or want <= 0 or self.finished:
            return _empty(n_ch)
        if self.loop:
            idx = (self._emitted + np.arange(want)) % total
        else:
            idx = np.arange(self._emitted, min(self._emitted + want, total))
            if self._emitted + want >= total:
                self.finished = True
        t = self._t0 + (self._emitted + np.arange(idx.size)) / self.info.sfreq
        self._emitted += idx.size
        return Chunk(self.data[:, idx], t, {})

    def close(self) -> None:
        self.closed = True


@dataclass
class _Cursor:
    label: str
    rec: int      # which recording
    pos: int      # next sample to play
    stop: int     # end of the trial
    start: int    # its first sample


class IntentReplaySource:
    """Real trials, chosen by the simulated user's intent, stitched into one stream.

    `recordings`: paths or MNE Raws (mapped to `ch_names`, resampled to `sfreq`); `label_map`
    maps annotation names to classes (EEGMMIDB T0/T1/T2 and MI-OpenBCI by default). Each class
    plays its trials in recorded order, cycling (or shuffled with `shuffle=True`). An intent with
    no trials plays "idle" (or the first class there is), logged once. `movement_from_s` > 0
    plays each movement trial (not "idle") from that long after its cue: brain-only input, where
    the first second after a cue holds the eyes following the target on the screen.
    """

    def __init__(self, recordings, clock, label_map: dict[str, str] | None = None,
                 crossfade_s: float = 0.25, ch_names=CYTON_DAISY_CHANNELS, sfreq: float = 125.0,
                 chunk: int = 1, shuffle: bool = False, seed: int = 0, name: str = "intent-replay",
                 movement_from_s: float = 0.0):
        if not isinstance(recordings, (list, tuple)):
            recordings = [recordings]
        raws = [_as_raw(r, ch_names, sfreq) for r in recordings]
        names = {tuple(r.ch_names) for r in raws}
        rates = {float(r.info["sfreq"]) for r in raws}
        if len(names) != 1 or len(rates) != 1:
            raise BraveError("the recordings of an intent replay must share channels and rate")
        self.info = SourceInfo(names.pop(), rates.pop(), "uV", name)
        self.data = [(r.get_data() * 1e6).astype(np.float64) for r in raws]
        self.trials: dict[str, list[tuple[int, int, int]]] = {}
        skip = int(round(float(movement_from_s) * self.info.sfreq))
        for k, raw in enumerate(raws):
            for tr in labelled_trials(raw, label_map or DEFAULT_LABEL_MAP):
                start = tr.start + (skip if tr.label != "idle" else 0)
                if start < tr.stop:
                    self.trials.setdefault(tr.label, []).append((k, start, tr.stop))
        if not self.trials:
            raise BraveError("no labelled trials in the recordings (check the annotation names "
                             "and the label map)")
        rng = np.random.default_rng(seed)
        if shuffle:
            for pool in self.trials.values():
                rng.shuffle(pool)
        self._next = {label: 0 for label in self.trials}
        self.clock, self.chunk = clock, max(int(chunk), 1)
        self._fade_n = max(int(round(crossfade_s * self.info.sfreq)), 1)
        self._intent = IntentTimeline(clock)
        self._cur: _Cursor | None = None
        self._fade: tuple[int, int, int] | None = None  # (rec, pos, samples done)
        self._t0 = clock.now()
        self._n = 0
        self._warned: set[str] = set()
        #: (time, label, recording index, trial start sample) of every trial played
        self.played: list[tuple[float, str, int, int]] = []
        self.closed = False

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(self.trials)

    def set_intent(self, label: str) -> None:
        self._intent.set(label)

    def _pool_for(self, label: str) -> str:
        if label in self.trials:
            return label
        fallback = "idle" if "idle" in self.trials else next(iter(self.trials))
        if label not in self._warned:
            self._warned.add(label)
            log.warning("no %r trials to replay; playing %r instead", label, fallback)
        return fallback

    def _start_trial(self, label: str, t: float) -> None:
        pool = self.trials[label]
        rec, start, stop = pool[self._next[label] % len(pool)]
        self._next[label] += 1
        if self._cur is not None:
            c = self._cur
            self._fade = (c.rec, c.pos, c.start, c.stop, 0)
        self._cur = _Cursor(label, rec, start, stop, start)
        self.played.append((t, label, rec, start))

    def _old(self, rec: int, pos: int, start: int, stop: int, n: int) -> np.ndarray:
        """The fading-out trial's continuation; past its end it plays backwards (a reflection
        is continuous and stays inside the labelled trial)."""
        i = np.arange(pos, pos + n)
        i = np.where(i < stop, i, 2 * (stop - 1) - i)
        return self.data[rec][:, np.clip(i, start, stop - 1)]

    def _render(self, labels: np.ndarray, t: np.ndarray) -> np.ndarray:
        out = np.empty((len(self.info.ch_names), labels.size))
        i = 0
        while i < labels.size:
            want = self._pool_for(labels[i])
            if self._cur is None or self._cur.label != want or self._cur.pos >= self._cur.stop:
                self._start_trial(want, float(t[i]))
            run = np.flatnonzero(labels[i:] != labels[i])
            n = min(int(run[0]) if run.size else labels.size - i, self._cur.stop - self._cur.pos)
            seg = self.data[self._cur.rec][:, self._cur.pos:self._cur.pos + n].copy()
            if self._fade is not None:
                rec, pos, start, stop, done = self._fade
                k = min(n, self._fade_n - done)
                w = 0.5 - 0.5 * np.cos(np.pi * (done + 1 + np.arange(k)) / (self._fade_n + 1))
                seg[:, :k] = w * seg[:, :k] + (1 - w) * self._old(rec, pos, start, stop, k)
                self._fade = None if done + k >= self._fade_n else (rec, pos + k, start, stop, done + k)
            out[:, i:i + n] = seg
            self._cur.pos += n
            i += n
        return out

    def read(self) -> Chunk:
        n_ch = len(self.info.ch_names)
        if self.closed:
            return _empty(n_ch)
        due = int(math.floor((self.clock.now() - self._t0) * self.info.sfreq + 1e-9)) + 1 - self._n
        n = (due // self.chunk) * self.chunk
        if n <= 0:
            return _empty(n_ch)
        t = self._t0 + (self._n + np.arange(n)) / self.info.sfreq
        data = self._render(self._intent.at(t), t)
        self._n += n
        return Chunk(data.astype(np.float32), t, {})

    def close(self) -> None:
        self.closed = True
