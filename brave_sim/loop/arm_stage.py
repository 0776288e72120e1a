"""The arm stage of the loop: write the command, step or wait, read back; tolerate drop-outs.

The back-end is the MuJoCo twin or the real arm over serial. A report of `ok=False` shorter
than FAULT_TOLERANCE_S (a serial reconnect, say) is logged; a longer one fails the run, and a
failing run has the arm made safe.
"""
from __future__ import annotations

import numpy as np

from brave_sim.interfaces import LinkEvents
from brave_sim.record import jsonable

#: How long the arm may report `ok=False` before the run counts as failed (s).
FAULT_TOLERANCE_S = 0.5


class ArmStage:
    """One back-end as the tick uses it, with the drop-out watch and the safe stop."""

    def __init__(self, backend, events):
        self.backend, self.events = backend, events
        self._link_events = isinstance(backend, LinkEvents)
        self._fault_since: float | None = None
        #: the twin's physics (the serial arm's shadow twin's), or None
        self.physics = getattr(backend, "physics", None)

    def command(self, positions: np.ndarray, dt: float) -> None:
        self.backend.command(positions)
        self.backend.advance(dt)

    def read(self):
        """The arm's state, and the link's events since the last read (disconnects, NACKs)."""
        state = self.backend.read()
        if self._link_events:
            for event in self.backend.pop_events():  # disconnects, watchdog, NACKs
                self.events.log(event)
        return state

    def check(self, state, t: float) -> None:
        """A short drop-out (e.g. a serial reconnect) is logged, a long one raises."""
        if not state.ok:
            if self._fault_since is None:
                self._fault_since = t
                self.events.log({"event": "arm_fault", "t": t, "flags": jsonable(state.flags)})
            elif t - self._fault_since >= FAULT_TOLERANCE_S:
                raise RuntimeError(f"the arm reported a fault for {FAULT_TOLERANCE_S} s: {state.flags}")
        elif self._fault_since is not None:
            self._fault_since = None
            self.events.log({"event": "arm_ok", "t": t})

    def make_safe(self, t: float) -> None:
        """Stop the arm where it is after a failure (logged; a second failure does not mask the first)."""
        try:
            self.backend.safe()
            self.events.log({"event": "safe", "t": t})
        except Exception as exc:  # noqa: BLE001 - already failing; keep the first error
            self.events.log({"event": "safe_failed", "t": t, "message": str(exc)})
