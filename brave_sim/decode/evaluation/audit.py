"""The confound audit: what each model reaches from sources other than the brain, in the same run.

On EEGMMIDB the target appears left or right on the screen and the eyes follow it, so a decoder
can score well by reading eye movements. Each part of the audit scores the same model, on the
same folds, on an input that the eyes explain better than the brain:

- `ocular_only`: the ocular channels alone (Fp1, Fp2, F7, F8; on a montage without them the
  frontal channels it has, e.g. MI-OpenBCI's F7/F8/F3/F4/Fz).
- `below_4hz`: the recording band-passed to 0.5-4 Hz (slow eye and cue-locked potentials).
- `eog_regressed`: the EOG derivations F7-F8 and Fp1-Fp2 regressed out of the other channels
  (MNE's EOGRegression, fitted per recording; no labels are read), their electrodes dropped.
- with `eog="ica"` (the run's input ICA-cleaned, remove_ocular_ica) the ocular controls read the
  cleaned ocular channels, which are what its model reads.
- `time`: accuracy in short windows from the cue, on all channels and on the ocular ones. Imagery's
  ERD builds over 0.5-2 s; a peak in the first 0.6 s points to the eyes or a visual response.

A model whose ocular-only accuracy, or ocular accuracy in any time window, is above
`OCULAR_LIMIT` is flagged `reads_eyes`. A model is `brain_only` when neither is.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from brave_sim.errors import BraveError

#: The EOG proxies of a 10-20 montage (the eyes project most strongly onto them).
OCULAR = ("Fp1", "Fp2", "F7", "F8")
#: Frontal channels used as ocular proxies when a montage lacks every channel of OCULAR.
FRONTAL = ("AF3", "AF4", "AF7", "AF8", "F7", "F8", "F3", "F4", "Fz", "F1", "F2", "F5", "F6")
#: Bipolar EOG derivations (horizontal F7-F8, and Fp1-Fp2), regressed out by `eog_regressed`.
EOG_DERIVATIONS = (("F7", "F8"), ("Fp1", "Fp2"))
#: Windows (s from cue onset) of the time-resolved curve; the first is a pre-cue control.
TIME_WINDOWS = ((-0.6, 0.0), (0.0, 0.6), (0.6, 1.2), (1.2, 2.4), (2.4, 4.0))
#: The slow band of the `below_4hz` control (Hz).
SLOW_BAND = (0.5, 4.0)
#: Two-class accuracy above which the eyes are said to drive a model (issue 22's criterion).
OCULAR_LIMIT = 0.55
PARTS = ("ocular_only", "below_4hz", "eog_regressed", "time")


def _canonical(name: str) -> str:
    return name.strip().rstrip(".").lower()


def ocular_channels(ch_names) -> tuple[tuple[str, ...], str]:
    """The montage's ocular proxies and what they are: ('Fp1', ...), 'ocular' | 'frontal' | 'none'."""
    have = {_canonical(n): n for n in ch_names}
    found = tuple(have[_canonical(n)] for n in OCULAR if _canonical(n) in have)
    if found:
        return found, "ocular"
    found = tuple(have[_canonical(n)] for n in FRONTAL if _canonical(n) in have)
    return (found, "frontal") if found else ((), "none")


def eog_pairs(ch_names) -> list[tuple[str, str]]:
    """The EOG derivations whose two channels the montage has, by its own channel names."""
    have = {_canonical(n): n for n in ch_names}
    return [(have[_canonical(a)], have[_canonical(b)]) for a, b in EOG_DERIVATIONS
            if _canonical(a) in have and _canonical(b) in have]


def regress_eog(raw):
    """Regress the EOG derivations out of the other EEG channels; return `raw` without the
    channels the derivations are built from (in place).

    The derivations are bipolar channels typed 'eog', fitted and removed with
    mne.preprocessing.EOGRegression. Their own electrodes are dropped: regressed, F7 and F8
    would be collinear (F7 - F8 removed from both), and they are the eyes' proxies anyway.
    """
    import mne
    from mne.preprocessing import EOGRegression

    pairs = eog_pairs(raw.ch_names)
    if not pairs:
        raise BraveError("the montage has none of the EOG derivations F7-F8, Fp1-Fp2.")
    sources = sorted({c for pair in pairs for c in pair}, key=raw.ch_names.index)
    kept = [c for c in raw.ch_names if c not in sources]
    names = [f"EOG{i}" for i in range(len(pairs))]
    with mne.utils.use_log_level("ERROR"):
        bipolar = mne.set_bipolar_reference(raw, anode=[a for a, _ in pairs], cathode=[b for _, b in pairs],
                                            ch_name=names, drop_refs=False, copy=True)
        bipolar.set_channel_types({n: "eog" for n in names})
        model = EOGRegression(picks=kept, picks_artifact="eog").fit(bipolar)
        model.apply(bipolar, copy=False)
        cleaned = bipolar.get_data(picks=kept)
        raw.drop_channels(sources)
    raw._data[:] = cleaned
    return raw


def ocular_ica(raw, seed: int = 0):
    """The ICA of `raw` with its ocular components in `exclude` (raw is left as it is).

    FastICA, all components, fitted on a 1 Hz high-passed copy of the recording; the components
    that mne.preprocessing.ICA.find_bads_eog flags (MNE's defaults) against the EOG derivations
    F7-F8 and Fp1-Fp2 are excluded. No label is read.
    """
    import warnings

    import mne
    from mne.preprocessing import ICA

    pairs = eog_pairs(raw.ch_names)
    if not pairs:
        raise BraveError("--eog ica needs the EOG derivations F7-F8 or Fp1-Fp2, and the montage has "
                         "neither pair.")
    names = [f"EOG{i}" for i in range(len(pairs))]
    with mne.utils.use_log_level("ERROR"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # FastICA's non-convergence note on some recordings
        fit_on = raw.copy().filter(1.0, None)
        fit_on = mne.set_bipolar_reference(fit_on, anode=[a for a, _ in pairs], cathode=[b for _, b in pairs],
                                           ch_name=names, drop_refs=False, copy=False)
        fit_on.set_channel_types({n: "eog" for n in names})
        ica = ICA(n_components=None, method="fastica", random_state=seed, max_iter="auto")
        ica.fit(fit_on, picks="eeg")
        bads, _ = ica.find_bads_eog(fit_on, ch_name=names)
    ica.exclude = [int(b) for b in bads]
    return ica


def remove_ocular_ica(raw, ica=None) -> list[int]:
    """Remove the ocular ICA components (`ocular_ica`, or the given fitted `ica`) from `raw` in
    place, every channel kept; return the indices of the components removed."""
    import mne

    ica = ocular_ica(raw) if ica is None else ica
    with mne.utils.use_log_level("ERROR"):
        ica.apply(raw)
    return list(ica.exclude)


@dataclass(frozen=True)
class Input:
    """What a model is shown: band, channels, time span after the cue and EOG handling."""

    band: tuple[float, float] | None = (8.0, 30.0)
    tmin: float = 0.0
    tmax: float | None = None
    channels: tuple[str, ...] | None = None  # None: all the loader gives
    eog: str = "keep"  # "keep", "regress" or "ica" (remove_ocular_ica)


def subset_channels(trials, names):
    """The TrialSet restricted to `names` (in that order)."""
    idx = [list(trials.ch_names).index(n) for n in names]
    return replace(trials, data=np.ascontiguousarray(trials.data[:, idx]), ch_names=tuple(names))


def crop(trials, start_s: float, stop_s: float, t0_s: float):
    """The TrialSet cut to [start_s, stop_s) after the cue, its data starting at t0_s."""
    a = int(round((start_s - t0_s) * trials.sfreq))
    b = int(round((stop_s - t0_s) * trials.sfreq))
    if a < 0 or b > trials.data.shape[2] or b - a < 8:
        raise BraveError(f"the window {start_s}..{stop_s} s lies outside the trials cut.")
    return replace(trials, data=np.ascontiguousarray(trials.data[:, :, a:b]))


def _scores(results: dict) -> dict:
    out = {}
    for name, entry in results["models"].items():
        if entry.get("available", True):
            out[name] = {"accuracy": round(entry["accuracy"], 4),
                         "balanced_accuracy": round(entry["balanced_accuracy"], 4),
                         "trial_accuracy": round(entry["trial_accuracy"], 4),
                         "per_subject_trial": entry["per_subject_trial"]}
        else:
            out[name] = {"available": False, "reason": entry.get("reason", "")}
    return out


def run_audit(evaluate_fn: Callable[..., dict], load: Callable[[Input], tuple], base: Input, loaded: tuple,
              models: dict, parts=PARTS, time_models=None, log=print) -> tuple[dict, dict]:
    """Score `models` on each confound input; return (audit by model, audit settings and notes).

    `evaluate_fn(trials, n_train, models, window)` is brave eval's evaluation (same folds, seed,
    alignment; `window` None: the run's own window and step, else one window of that many
    samples per trial); `load(Input)` reads the same recordings with another input and returns
    (trials, n_train) as `loaded` holds them for `base`. `time_models`: the models of the time
    curve (None: all of `models`). The ocular controls always see the ocular channels as the
    recording has them, in the run's band (never EOG-regressed), except after `eog="ica"`, whose
    model reads the cleaned ocular channels: its controls are those; the verdict judges the time
    windows that overlap the run's own trial span.
    """
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        raise BraveError(f"unknown audit part(s) {', '.join(unknown)}; choose from {', '.join(PARTS)}.")
    trials, n_train = loaded
    audit: dict = {name: {} for name in models}
    notes: list[str] = []
    eyes_input, ocular, kind = _eyes_input(load, base, trials)
    settings = {"input": {"band": list(base.band) if base.band else None, "tmin": base.tmin, "tmax": base.tmax,
                          "eog": base.eog},
                "ocular_channels": list(ocular), "ocular_kind": kind, "ocular_limit": OCULAR_LIMIT,
                "chance": round(1.0 / max(len(trials.classes), 1), 4), "parts": list(parts),
                "time_windows_s": [list(w) for w in TIME_WINDOWS], "slow_band_hz": list(SLOW_BAND),
                "eog_derivations": ["-".join(p) for p in EOG_DERIVATIONS], "notes": notes}
    settings["ocular_input"] = "ica_cleaned" if base.eog == "ica" else "raw"
    if kind == "frontal":
        notes.append(f"the montage has none of {', '.join(OCULAR)}; its frontal channels "
                     f"{', '.join(ocular)} stand in for the ocular ones.")
    if not ocular and ("ocular_only" in parts or "time" in parts):
        notes.append("no ocular or frontal channel in this montage: the ocular controls were not run.")

    def put(part, scores):
        for name, value in scores.items():
            audit[name][part] = value

    def score(part, data, n, chosen=models, window=None):
        log(f"audit: {part}")
        return _scores(evaluate_fn(data, n, chosen, window))

    if "ocular_only" in parts and ocular:
        eyes, n_eyes = load(eyes_input) if eyes_input is not None else (trials, n_train)
        put("ocular_only", score("ocular_only", subset_channels(eyes, ocular), n_eyes))
    if "below_4hz" in parts:
        put("below_4hz", score("below_4hz", *load(replace(base, band=SLOW_BAND, eog="keep"))))
    if "eog_regressed" in parts:
        if base.eog == "regress":
            notes.append("the run itself is EOG-regressed: its own scores are the eog_regressed control.")
        else:
            if base.eog == "ica":
                notes.append("eog_regressed is the regression in place of the ICA, not after it.")
            try:
                regressed = load(replace(base, eog="regress"))
            except BraveError as exc:
                notes.append(f"the EOG regression was not run: {exc}")
            else:
                put("eog_regressed", score("eog_regressed", *regressed))
    if "time" in parts:
        chosen = {n: f for n, f in models.items() if time_models is None or n in time_models}
        t0, t1 = TIME_WINDOWS[0][0], TIME_WINDOWS[-1][1]
        span = replace(base, tmin=t0, tmax=t1)
        long, n_long = load(span)
        eyes_long, n_eyes = (load(replace(eyes_input, tmin=t0, tmax=t1)) if eyes_input is not None
                             else (long, n_long))
        curves = {n: {"all": [], "ocular": []} for n in chosen}
        for a, b in TIME_WINDOWS:
            cut = crop(long, a, b, t0)
            width = cut.data.shape[2]
            for name, value in score(f"time {a:+.1f}..{b:+.1f} s", cut, n_long, chosen, width).items():
                curves[name]["all"].append(value.get("accuracy"))
            if ocular:
                eyes = subset_channels(crop(eyes_long, a, b, t0), ocular)
                for name, value in score(f"time {a:+.1f}..{b:+.1f} s, ocular", eyes, n_eyes, chosen,
                                         width).items():
                    curves[name]["ocular"].append(value.get("accuracy"))
        for name, curve in curves.items():
            audit[name]["time"] = {"windows_s": [list(w) for w in TIME_WINDOWS], **curve}
    for name, entry in audit.items():
        entry.update(verdict(entry, base.tmin, base.tmax))
    return audit, settings


def _eyes_input(load, base: Input, trials):
    """(Input to load for the ocular controls or None: the run's trials will do, channels, kind)."""
    ocular, kind = ocular_channels(trials.ch_names)
    if ocular and base.eog in ("keep", "ica"):
        return None, ocular, kind
    wider = replace(base, eog="keep", channels=None if ocular else OCULAR)
    try:
        eyes, _ = load(wider)
    except BraveError:
        return None, (), "none"
    ocular, kind = ocular_channels(eyes.ch_names)
    return (wider, ocular, kind) if ocular else (None, (), "none")


def verdict(entry: dict, tmin: float = 0.0, tmax: float | None = None) -> dict:
    """`reads_eyes` / `brain_only` from a model's audit entry (None where nothing ocular was run).

    Judged: the ocular-only score, and every ocular time window that overlaps [tmin, tmax] s."""
    seen = []
    ocular = entry.get("ocular_only", {})
    if ocular.get("accuracy") is not None:
        seen.append(ocular["accuracy"])
    curve = entry.get("time", {})
    for (a, b), acc in zip(curve.get("windows_s", []), curve.get("ocular", [])):
        if acc is not None and b > tmin + 1e-9 and (tmax is None or a < tmax - 1e-9):
            seen.append(acc)
    if not seen:
        return {"reads_eyes": None, "brain_only": None, "ocular_max": None}
    worst = max(seen)
    return {"reads_eyes": bool(worst > OCULAR_LIMIT), "brain_only": bool(worst <= OCULAR_LIMIT),
            "ocular_max": round(float(worst), 4)}


def describe(name: str, entry: dict) -> str:
    """One printed line: the model's confound controls and its verdict."""
    bits = []
    for part, label in (("ocular_only", "ocular-only"), ("below_4hz", "0.5-4 Hz"), ("eog_regressed", "EOG regressed")):
        value = entry.get(part, {})
        if value.get("accuracy") is not None:
            bits.append(f"{label} {value['accuracy']:.3f}")
    curve = entry.get("time")
    if curve and curve.get("ocular"):
        bits.append("ocular by time " + " ".join(f"{a:.2f}" for a in curve["ocular"] if a is not None))
    flag = ("READS THE EYES" if entry.get("reads_eyes") else
            "brain-only" if entry.get("brain_only") else "not audited")
    return f"{name:9s} audit: {', '.join(bits) or 'nothing run'} -> {flag}"
