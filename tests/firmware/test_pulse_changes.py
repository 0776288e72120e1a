"""The simulator's pulse-change trace (P lines, FirmwareSim.pulse_changes / wall_zero): what the
latency benchmark reads as "the servo's pulse width changed". Exact from the timer compare, so a
held pose gives none (the pins' edges jitter), a new target gives one per moved servo at the
commanded width, timed after the command was sent."""
import time

import numpy as np
import pytest

from brave_sim.backends import protocol as p
from brave_sim.backends.serial_backend import SerialBackend

pytestmark = pytest.mark.hardware


def _hold(backend, tenths, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        backend._exchange(lambda seq: p.set_targets(seq, tenths))
        time.sleep(0.02)


def test_pulse_changes_follow_the_commanded_target(mega):
    backend = SerialBackend(mega.port)
    try:
        hold = [900, 800, 400, 400, 400, 400, 400]
        _hold(backend, hold, 0.8)                     # every servo reaches it (slew limits)
        assert mega.settle(0.1)
        since = mega.sim_time
        _hold(backend, hold, 0.3)
        assert mega.settle(0.05)
        assert [c for c in mega.pulse_changes if c.t > since] == []
        moved = [960] + hold[1:]
        sent = time.monotonic()
        _hold(backend, moved, 0.4)                    # 60 tenths: three slew steps of 20 ms
        assert mega.settle(0.05)
        changes = [c for c in mega.pulse_changes if c.t > since]
        assert changes and {c.servo for c in changes} == {0}
        assert abs(changes[-1].width_us - p.pulse_us(moved)[0]) <= 0.5  # half-us timer ticks
        widths = [c.width_us for c in changes]
        assert np.all(np.diff(widths) > 0)            # slewing up toward it, never back
        assert mega.wall_zero is not None
        assert sent < mega.wall_zero + changes[0].t < time.monotonic()
    finally:
        backend.close()
