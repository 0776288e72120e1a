"""Where the labelled trials of a recording lie, and the windows inside them: the one place that
turns annotations into sample spans, for replay, the evaluation data sets and training.

A trial runs from `tmin` s after its annotation's onset to `tmax` s after it (tmax None: to the
annotation's end). Onsets are read relative to the recording's first sample (`raw.first_time`,
which MNE adds to every onset it stores). How the end is rounded to a sample is the caller's
`stop` rule, kept per caller so that every shipped model and figure is cut as it was:

- "end":   round((onset + end) * sfreq), the end time's own nearest sample (training);
- "start": round(start + (end - tmin) * sfreq), the span rounded after the start (replay);
- "fixed": start + round((end - tmin) * sfreq), one length for all trials of a fixed tmax
  (the evaluation data sets stack them in one array).

The three differ by at most one sample at the end.
"""
from __future__ import annotations

from dataclasses import dataclass

import mne
import numpy as np

STOP_RULES = ("end", "start", "fixed")


@dataclass(frozen=True)
class Trial:
    """A labelled stretch of a recording: samples [start, stop) of `raw`, class `label`."""

    label: str
    start: int
    stop: int
    description: str


def label_of(description: str, label_map: dict[str, str]) -> str | None:
    """The class an annotation names, also after a BrainVision `Type/` prefix ("Comment/left")."""
    return label_map.get(description, label_map.get(description.rsplit("/", 1)[-1].strip()))


def trial_spans(raw: mne.io.BaseRaw, label_map: dict[str, str], tmin: float = 0.0,
                tmax: float | None = None, stop: str = "end", whole: bool = False,
                min_s: float | None = None) -> list[Trial]:
    """Every annotation `label_map` names, as a Trial of samples [start, stop), in file order.

    Trials that start before the recording are left out. One that runs past its end is cut at
    the end, or left out with `whole`. `min_s`: leave out trials shorter than that (None keeps
    all, even ones the recording's end leaves empty, so a caller can count every trial)."""
    if stop not in STOP_RULES:
        raise ValueError(f"stop rule {stop!r} is not one of {STOP_RULES}")
    sf, n = raw.info["sfreq"], raw.n_times
    out = []
    for onset, duration, desc in zip(raw.annotations.onset, raw.annotations.duration,
                                     raw.annotations.description):
        label = label_of(str(desc), label_map)
        if label is None:
            continue
        onset = onset - raw.first_time
        end = duration if tmax is None else tmax
        start = int(round((onset + tmin) * sf))
        if stop == "end":
            last = int(round((onset + end) * sf))
        elif stop == "start":
            last = int(round(start + (end - tmin) * sf))
        else:
            last = start + int(round((end - tmin) * sf))
        if start < 0 or (whole and last > n):
            continue
        last = min(last, n)
        if min_s is not None and last - start < min_s * sf:
            continue
        out.append(Trial(label, start, last, str(desc)))
    return out


def window_starts(start: int, stop: int, window: int, step: int) -> np.ndarray:
    """First samples of the windows of `window` samples every `step` that fit in [start, stop)."""
    return np.arange(start, stop - window + 1, max(int(step), 1))
