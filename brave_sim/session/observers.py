"""What a cue-based recording tells the parts that watch it (cue display, LSL markers, the
crash-safe writer): one small protocol, so `record_calibration` knows none of them."""
from __future__ import annotations

from typing import Protocol, Sequence


class CalibrationObserver(Protocol):
    """Called by `brave_sim.session.calibration.record_calibration`, in this order, on its clock.

    Times are the recording clock's seconds (`clock.now()`: simulated for a synthetic source,
    wall time otherwise); `trials` is the whole schedule as (onset_s after `t_start`, label).
    Every method may be a no-op; an observer that raises stops the recording (BraveError: one
    sentence, what was written so far kept).
    """

    def on_start(self, *, ch_names: Sequence[str], sfreq: float, trials: list[tuple[float, str]],
                 trial_s: float, rest_s: float, t_start: float) -> None: ...

    def on_chunk(self, data, timestamps) -> None:
        """A chunk as the source delivered it: (n_channels, n) µV and its n timestamps."""

    def on_cue(self, t: float, label: str, duration_s: float) -> None:
        """Imagery cue `label` shown at time `t`, lasting `duration_s`."""

    def on_rest(self, t: float) -> None:
        """The rest after a cue starts at `t`."""

    def on_end(self, t: float) -> None:
        """The schedule finished (also called, from a `finally`, when the recording stops early)."""


def notify(observers, method: str, *args, **kwargs) -> None:
    """Call `method` on every observer that has it."""
    for obs in observers or ():
        fn = getattr(obs, method, None)
        if fn is not None:
            fn(*args, **kwargs)
