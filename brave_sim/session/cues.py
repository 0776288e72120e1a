"""What `--cues web|terminal|none` and `--markers` turn into: the cue observers of a
calibration (brave_sim.session.observers), opened before it and closed after."""
from __future__ import annotations

from contextlib import contextmanager

CUE_KINDS = ("web", "terminal", "none")


def default_cues(source: str) -> str:
    """Cues for a person on wall-clock sources; none for the simulated (synthetic) one."""
    return "none" if source.strip().lower().startswith("synthetic") else "terminal"


def needs_wall_clock(cues: str, markers: bool) -> bool:
    """Cues a person or a browser follows, and LSL markers, only mean something on wall time."""
    return cues != "none" or markers


@contextmanager
def calibration_cues(cues: str, markers: bool = False, log=print, port: int = 0,
                     wait_s: float = 60.0):
    """Yield the observers asked for (markers first: its clock link sees each time soonest);
    `web` prints the page's address and waits up to `wait_s` for a browser to open it (a page
    that opens later still gets the whole schedule)."""
    from brave_sim.session.markers import LslMarkerOutlet, TerminalCues

    observers = []
    try:
        if markers:
            outlet = LslMarkerOutlet()
            observers.append(outlet)
            log(f"cue markers: LSL stream {outlet.name!r} (type Markers, source_id {outlet.source_id})")
        if cues == "web":
            from brave_sim.session.cue_display import WebCueDisplay

            display = WebCueDisplay(port, log=log)
            observers.append(display)
            log(f"cue display: open {display.url} in a browser (waiting up to {wait_s:g} s)")
            if not display.wait_for_page(wait_s):
                log("cue display: no page opened it yet; starting anyway")
        elif cues == "terminal":
            observers.append(TerminalCues(log))
        yield observers
    finally:
        for obs in observers:
            close = getattr(obs, "close", None)
            if close is not None:
                close()
