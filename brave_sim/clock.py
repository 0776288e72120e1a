"""Clocks: simulated time for headless runs (deterministic), wall time for live runs.

No component calls `time.sleep` or `time.time` itself; it asks the clock it was given.
"""
from __future__ import annotations

import time


class Clock:
    """Interface: `now()` in seconds since the run started, `sleep_until(t)`, `advance(dt)`."""

    realtime: bool = False

    def now(self) -> float:
        raise NotImplementedError

    def advance(self, dt: float) -> None:
        """Move time forward by dt (simulated) or wait until it has passed (wall)."""
        self.sleep_until(self.now() + dt)

    def sleep_until(self, t: float) -> None:
        raise NotImplementedError


class SimClock(Clock):
    """Simulated time: advances only when told to, so a seeded run is repeatable."""

    realtime = False

    def __init__(self, start: float = 0.0):
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def sleep_until(self, t: float) -> None:
        if t > self._t:
            self._t = float(t)

    def advance(self, dt: float) -> None:
        self._t += float(dt)


class WallClock(Clock):
    """Wall time from a monotonic counter, for live runs with real EEG or the real arm."""

    realtime = True

    def __init__(self):
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0

    def sleep_until(self, t: float) -> None:
        delay = t - self.now()
        if delay > 0:
            time.sleep(delay)


class Every:
    """A rate slower than the tick's: `due(t)` is True on the first tick at or after each
    multiple of `period` (checked once per tick). `skip_missed`: a tick late by a whole period
    (wall time) restarts the count from it instead of bursting the missed ones."""

    def __init__(self, period: float, skip_missed: bool = False):
        self.period, self.skip_missed = period, skip_missed
        self.next = 0.0

    def due(self, t: float) -> bool:
        if t + 1e-9 < self.next:
            return False
        if self.skip_missed and not t - self.next < self.period:
            self.next = t + self.period
        else:
            self.next = self.next + self.period
        return True

