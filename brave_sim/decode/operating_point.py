"""The decoder's operating point, chosen on a cue-based session it was not trained on.

A decoder in the loop moves the arm whenever a movement class passes the entry threshold, so
what decides whether it helps is how often it moves while the user rests against how often it
follows imagery. This streams a session through the bundle exactly as the loop does (causal
filters from the bundle's manifest, ICA, one 150-sample window per 15 Hz decision, the Schmitt
trigger of `OnlineDecoder`), counts both per threshold, and picks the lowest threshold whose
false movements at rest stay within a budget (a "brain switch" calibrated per user).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brave_sim.decode.online import IDLE_CLASSES, schmitt_label

#: thresholds tried, in order (the entry level is threshold + hysteresis)
THRESHOLDS = (0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95)
HYSTERESIS = 0.05
#: rest decisions closer than this to the end of an imagery cue are not counted as rest (ERS,
#: and the decoder's window still holds imagery)
REST_AFTER_CUE_S = 1.0
#: imagery decisions earlier than this after the cue are not counted (ERD onset + a window)
IMAGERY_FROM_S = 1.5


@dataclass
class Streamed:
    """Per 15 Hz decision: class probabilities, what the cue asked, seconds into / after it."""
    probabilities: np.ndarray
    classes: list
    cue: np.ndarray
    since_onset: np.ndarray
    since_end: np.ndarray


def check_budget(rest_false: float, trials_per_class: int) -> None:
    """One sentence (BraveError) for a rest budget outside [0, 1) or too short a session."""
    from brave_sim.errors import BraveError

    if not 0 <= rest_false < 1 or trials_per_class < 2:
        raise BraveError("--rest-false is a share of the rest decisions, in [0, 1), and "
                         "--operating-trials at least 2 per class.")


def stream_session(decoder, raw, decision_rate_hz: float = 15.0, batch: int = 256,
                   event_map: dict | None = None) -> Streamed:
    """Run an annotated session (MNE Raw, volts) through a loaded `OnlineDecoder`.

    `event_map` names the decoder's class of each annotation (e.g. EEGMMIDB's T1=left, T2=right,
    T0=idle); annotations it leaves out are not cues. Without it the annotations are classes."""
    from brave_sim.eeg.filters import StreamingFilter, filter_options

    manifest = getattr(decoder, "manifest", None) or {}
    # a bundle without a filters block was trained with the training defaults
    settings = filter_options(manifest.get("filters") or {"band": (8.0, 30.0), "notch": 50.0})
    sfreq = float(raw.info["sfreq"])
    data = raw.get_data() * 1e6
    filtered = StreamingFilter(sfreq, data.shape[0], **settings).process(data)
    clean = (decoder.ica_matrix @ filtered).astype(np.float32)
    width = decoder.window
    ends = np.arange(width, clean.shape[1] + 1, sfreq / decision_rate_hz).astype(int)
    probs = []
    for i in range(0, len(ends), batch):
        windows = np.stack([clean[:, e - width:e] for e in ends[i:i + batch]])
        probs.append(decoder.probabilities_of(windows))
    t = ends / sfreq
    cue = np.full(len(t), "idle", dtype=object)
    since_onset = np.full(len(t), np.inf)
    since_end = np.full(len(t), np.inf)
    for onset, duration, label in zip(raw.annotations.onset, raw.annotations.duration,
                                      raw.annotations.description):
        label = label if event_map is None else event_map.get(label)
        if label is None:
            continue
        inside = (t >= onset) & (t < onset + duration)
        cue[inside] = label
        since_onset[inside] = t[inside] - onset
        if label not in IDLE_CLASSES:
            after = t >= onset + duration
            since_end[after] = np.minimum(since_end[after], t[after] - onset - duration)
    return Streamed(np.vstack(probs).astype(np.float64), list(decoder.classes), cue, since_onset,
                    since_end)


def decide_all(probabilities: np.ndarray, classes: list, threshold: float,
               hysteresis: float = HYSTERESIS) -> np.ndarray:
    """The labels `OnlineDecoder` gives a run of probabilities (its `schmitt_label` trigger)."""
    current, out = "idle", []
    for p in probabilities:
        current = schmitt_label(p, classes, current, threshold, hysteresis)
        out.append(current)
    return np.array(out, dtype=object)


def tradeoff(streamed: Streamed, thresholds=THRESHOLDS) -> list[dict]:
    """Per threshold: share of rest decisions that move, of imagery decisions that follow the
    cue, and of imagery decisions that move the wrong way."""
    rest = (streamed.cue == "idle") & (streamed.since_end > REST_AFTER_CUE_S)
    imagery = ~np.isin(streamed.cue, list(IDLE_CLASSES)) & (streamed.since_onset >= IMAGERY_FROM_S)
    rows = []
    for th in thresholds:
        hy = min(HYSTERESIS, max(0.0, 1.0 - th - 1e-6))
        out = decide_all(streamed.probabilities, streamed.classes, th, hy)
        moved = out != "idle"
        rows.append({"threshold": float(th), "hysteresis": round(hy, 6),
                     "rest_false_movement": round(float(moved[rest].mean()), 4) if rest.any() else None,
                     "imagery_recall": round(float((out[imagery] == streamed.cue[imagery]).mean()), 4)
                     if imagery.any() else None,
                     "imagery_wrong_way": round(float((moved & (out != streamed.cue))[imagery].mean()), 4)
                     if imagery.any() else None,
                     "n_rest": int(rest.sum()), "n_imagery": int(imagery.sum())})
    return rows


def pick_threshold(rows: list[dict], max_rest_false: float) -> dict:
    """The lowest threshold whose false movements at rest are within the budget (the one that
    follows imagery most among those); the strictest tried when none is."""
    within = [r for r in rows if r["rest_false_movement"] is not None
              and r["rest_false_movement"] <= max_rest_false]
    return dict(min(within, key=lambda r: r["threshold"]) if within
                else max(rows, key=lambda r: r["threshold"]), within_budget=bool(within))


def pooled(tradeoffs: list[list[dict]]) -> list[dict]:
    """Trade-offs of several sessions (same thresholds) as one: the shares weighted by counts."""
    out = []
    for rows in zip(*tradeoffs):
        n_rest = sum(r["n_rest"] for r in rows)
        n_imagery = sum(r["n_imagery"] for r in rows)

        def share(key, n_key, total):
            return round(sum(r[key] * r[n_key] for r in rows if r[key] is not None) / total, 4) \
                if total else None
        out.append({"threshold": rows[0]["threshold"], "hysteresis": rows[0]["hysteresis"],
                    "rest_false_movement": share("rest_false_movement", "n_rest", n_rest),
                    "imagery_recall": share("imagery_recall", "n_imagery", n_imagery),
                    "imagery_wrong_way": share("imagery_wrong_way", "n_imagery", n_imagery),
                    "n_rest": n_rest, "n_imagery": n_imagery})
    return out


def write_operating_point(bundle, rows: list[dict], max_rest_false: float, **about) -> dict:
    """Pick the threshold from `rows` and write it into the bundle's manifest: `online`
    (threshold, hysteresis: what `OnlineDecoder.from_bundle` uses unless told otherwise) and
    `operating_point` (the budget, the pick, the whole trade-off and `about`). Returns the pick."""
    import json
    from pathlib import Path

    from brave_sim.atomic import write_json_atomic

    pick = pick_threshold(rows, max_rest_false)
    path = Path(bundle) / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["online"] = {"threshold": pick["threshold"], "hysteresis": pick["hysteresis"]}
    manifest["operating_point"] = dict(about, rest_false_budget=max_rest_false, picked=pick,
                                       tradeoff=rows)
    write_json_atomic(path, manifest, indent=2)
    return pick
