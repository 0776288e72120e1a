"""The session report: one HTML page (mne.Report) built from whatever a session folder holds.

Sections, in the flow's order: the session (steps on record), the signal check, the calibration
recording (PSDs, C3/C4 ERD/ERS maps per class, CSP patterns, a cross-validated confusion matrix
against chance, and its confound audit: the same cross-validation on what the eyes explain better
than the brain), the decoder and its operating point, the runs (who moved the arm, time to
grasp). A part the folder does not hold yet, or holds damaged, is one sentence in its section:
the report is built at any point of a session and never fails for a missing step.

The figures are computed here from the saved files (calibration/raw.fif, decoder/manifest.json,
runs/<k>/summary.json); nothing is copied from the terminal output of the steps.
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.session.folder import REPORT_FILE, SessionFolder

#: Band the CSP patterns and the cross-validated decoder are computed in (Hz).
MI_BAND = (8.0, 30.0)
#: Seconds of the imagery window the CSP and the cross-validation use (after the cue).
MI_WINDOW_START_S = 0.5
#: Pre-cue seconds the ERD/ERS maps are referred to (the rest before each cue).
BASELINE_S = (-1.0, -0.1)
#: Frequencies of the time-frequency maps (Hz) and the channels they are drawn for.
TFR_FREQS = np.arange(6.0, 31.0, 1.0)
TFR_CHANNELS = ("C3", "C4")
#: Folds of the stratified cross-validation (fewer when a class has fewer trials).
CV_FOLDS = 5
#: Significance of the chance bound (Combrisson & Jerbi 2015, binomial).
CHANCE_ALPHA = 0.05

#: The section titles every report has (with a figure or with the sentence saying what is missing).
SECTIONS = ("Session", "Signal check", "Calibration recording", "Power spectra",
            "ERD/ERS maps (C3, C4)", "CSP patterns (left vs right)",
            "Calibration accuracy (cross-validated)", "Confound audit (calibration)", "Decoder",
            "Operating point",
            "Bit budget (goal selection)", "Runs")


def build_report(session: SessionFolder) -> Path:
    """Write session.path/report.html from the folder's contents; return its path."""
    import mne

    with mne.utils.use_log_level("error"):
        report = mne.Report(title=f"brave session {session.name}", image_format="png")
        _build(report, session)
        out = session.path / REPORT_FILE
        try:
            report.save(out, open_browser=False, overwrite=True)
        except OSError as exc:
            raise BraveError(f"could not write the report {out} ({exc.strerror or exc}).") from None
    return out


def _build(report, session: SessionFolder) -> None:
    _section(report, "Session", lambda: _session_section(report, session))
    _section(report, "Signal check", lambda: _signal_check_section(report, session))
    raw = _section(report, "Calibration recording", lambda: _calibration_section(report, session))
    calibration_parts = (("Power spectra", _psd_section), ("ERD/ERS maps (C3, C4)", _erd_section),
                         ("CSP patterns (left vs right)", _csp_section),
                         ("Calibration accuracy (cross-validated)", _accuracy_section),
                         ("Confound audit (calibration)", _audit_section))
    for title, part in calibration_parts:
        if raw is None:
            _sentence(report, title, "Nothing to compute this from: see the calibration recording above.")
        else:
            _section(report, title, lambda part=part, title=title: part(report, title, raw))
    manifest = _section(report, "Decoder", lambda: _decoder_section(report, session))
    if manifest is None:
        _sentence(report, "Operating point", "No decoder bundle, so no operating point (see above).")
        _sentence(report, "Bit budget (goal selection)", "No decoder bundle, so no bit budget (see above).")
    else:
        _section(report, "Operating point", lambda: _operating_point_section(report, manifest))
        _section(report, "Bit budget (goal selection)", lambda: _bit_budget_section(report, manifest))
    _section(report, "Runs", lambda: _runs_section(report, session))


# ------------------------------------------------------------------ plumbing
class _Missing(Exception):
    """A part the session does not hold (yet): its sentence goes into the report."""


def _section(report, title: str, build):
    """Run one section's builder; a missing or damaged part becomes a sentence under `title`."""
    try:
        return build()
    except _Missing as missing:
        _sentence(report, title, str(missing))
    except Exception as exc:  # noqa: BLE001 - a damaged part is a sentence, the report goes on
        _sentence(report, title, f"This part could not be read: {type(exc).__name__}: {exc}")
    return None


def _sentence(report, title: str, text: str) -> None:
    report.add_html(f"<p class='brave-note'>{html.escape(text)}</p>", title=title,
                    tags=("missing",))


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(v))}</td>" for v in row) + "</tr>"
                   for row in rows)
    return f"<table class='table table-sm table-striped'><thead><tr>{head}</tr></thead>" \
           f"<tbody>{body}</tbody></table>"


def _cell(value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return "n/a" if not math.isfinite(value) else f"{value:.4g}"
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


def _find(session: SessionFolder, step: str, filename: str) -> Path:
    """Where a step's file is: the path its session.json line names, else the folder layout's."""
    for rel in (session.last(step) or {}).get("outputs", {}).values():
        p = session.path / rel
        if p.name == filename and p.is_file():
            return p
        if p.is_dir() and (p / filename).is_file():
            return p / filename
    return session.step_dir(step, make=False) / filename


def _add_figure(report, fig, title: str, caption: str) -> None:
    import matplotlib.pyplot as plt

    report.add_figure(fig, title=title, caption=caption, image_format="png")
    plt.close(fig)


# ------------------------------------------------------------------ session and signal check
def _session_section(report, session: SessionFolder) -> None:
    meta = session.meta
    montage = meta.get("montage", {})
    about = _table(("", ""), [("name", session.name), ("created", meta.get("created")),
                              ("source", meta.get("source")),
                              ("montage", f"{len(session.ch_names)} channels at {session.sfreq:g} Hz: "
                                          f"{', '.join(montage.get('ch_names', []))}")])
    steps = meta.get("steps", [])
    lines = _table(("step", "status", "at", "outputs"),
                   [(s.get("step"), s.get("status"), s.get("at"), ", ".join(s.get("outputs", {})))
                    for s in steps]) if steps else "<p>No step done yet.</p>"
    todo = session.next_step()
    nxt = f"<p>Next step: <b>{html.escape(todo)}</b>.</p>" if todo else "<p>Every step is done.</p>"
    report.add_html(about + lines + nxt, title="Session", tags=("session",))


def _signal_check_section(report, session: SessionFolder) -> None:
    file = _find(session, "check", "check.json")
    if not file.is_file():
        raise _Missing(f"No signal check yet ({file.relative_to(session.path)} does not exist; "
                       f"run `brave session check {session.name}`).")
    try:
        check = json.loads(file.read_text())
        channels = list(check["channels"])
        go = bool(check["go"])
    except (ValueError, KeyError, TypeError) as exc:
        raise _Missing(f"The signal check file {file.relative_to(session.path)} is damaged "
                       f"({type(exc).__name__}: {exc}).") from None
    keys = ["name", "verdict", "reason"]
    measured = [k for c in channels for k, v in c.items()
                if k not in keys and (v is None or isinstance(v, (int, float, str)))]
    extra = list(dict.fromkeys(sorted(measured, key=lambda k: ("impedance" not in k, k))))
    rows = [[c.get(k) for k in keys + extra] for c in channels]
    verdict = (f"<p><b>{'GO' if go else 'NO-GO'}</b>: {html.escape(str(check.get('reason', '')))}</p>")
    impedance = any("impedance" in k for k in extra)
    note = "" if impedance else "<p>No lead-off impedance was measured (the source does not report it).</p>"
    report.add_html(verdict + _table([k.replace("_", " ") for k in keys + extra], rows) + note,
                    title="Signal check", tags=("signal-check",))


# ------------------------------------------------------------------ calibration
def _calibration_section(report, session: SessionFolder):
    import mne

    from brave_sim.eeg.channels import standard_montage

    file = _find(session, "calibrate", "raw.fif")
    if not file.is_file():
        raise _Missing(f"No calibration recording yet ({file.relative_to(session.path)} does not "
                       f"exist; run `brave session calibrate {session.name}`).")
    raw = mne.io.read_raw_fif(file, preload=True, verbose="error")
    raw.set_montage(standard_montage(), match_case=False, on_missing="ignore")
    counts = {}
    for label in raw.annotations.description:
        counts[label] = counts.get(label, 0) + 1
    summary = _table(("", ""), [("file", str(file.relative_to(session.path))),
                                ("duration", f"{raw.times[-1]:.1f} s"),
                                ("channels", f"{len(raw.ch_names)} at {raw.info['sfreq']:g} Hz"),
                                ("cues", ", ".join(f"{k} x{v}" for k, v in sorted(counts.items()))
                                 or "none")])
    report.add_html(summary, title="Calibration recording", tags=("calibration",))
    if not counts:
        raise _Missing("The calibration recording holds no cue annotations, so no per-class "
                       "figure can be computed.")
    return raw


def _psd_section(report, title, raw) -> None:
    fmax = min(60.0, raw.info["sfreq"] / 2.0)
    psd = raw.compute_psd(fmin=1.0, fmax=fmax, verbose="error")
    fig = psd.plot(show=False, spatial_colors=True)
    _add_figure(report, fig, title, "Welch power spectral density of every channel over the whole "
                f"calibration recording (1-{fmax:g} Hz). Look for the mu (8-13 Hz) peak over C3/C4, "
                "a line-noise spike at 50/60 Hz, a channel far above the others.")


def _trial_seconds(raw) -> float:
    return float(np.median(raw.annotations.duration)) if len(raw.annotations) else 4.0


def _epochs(raw, tmin: float, tmax: float, classes=None, picks=None):
    """Epochs at the cue annotations (one event id per class present)."""
    import mne

    labels = sorted(set(raw.annotations.description) if classes is None else
                    set(classes) & set(raw.annotations.description))
    if not labels:
        raise _Missing(f"The recording has no cues of {', '.join(classes or ())}.")
    events, ids = mne.events_from_annotations(raw, event_id={k: i + 1 for i, k in enumerate(labels)},
                                              verbose="error")
    return mne.Epochs(raw, events, ids, tmin=tmin, tmax=tmax, baseline=None, picks=picks,
                      preload=True, reject_by_annotation=False, verbose="error")


def _erd_section(report, title, raw) -> None:
    import matplotlib.pyplot as plt

    present = [c for c in TFR_CHANNELS if c in raw.ch_names]
    if not present:
        raise _Missing(f"The montage has none of {', '.join(TFR_CHANNELS)}, so no ERD/ERS map.")
    trial_s = _trial_seconds(raw)
    pad = 0.5  # wavelet edges, cropped off
    epochs = _epochs(raw, BASELINE_S[0] - pad, trial_s + pad, picks=present)
    classes = list(epochs.event_id)
    n_cycles = TFR_FREQS / 2.0
    fig, axes = plt.subplots(len(classes), len(present), figsize=(4.2 * len(present) + 1, 2.6 * len(classes)),
                             squeeze=False, sharex=True, sharey=True, layout="constrained")
    image = None
    for row, cls in enumerate(classes):
        tfr = epochs[cls].compute_tfr("morlet", TFR_FREQS, n_cycles=n_cycles, average=True,
                                      decim=2, verbose="error")
        tfr.apply_baseline(BASELINE_S, mode="percent", verbose="error")
        tfr.crop(BASELINE_S[0], trial_s)
        for col, ch in enumerate(present):
            ax = axes[row, col]
            data = tfr.data[tfr.ch_names.index(ch)] * 100.0
            image = ax.pcolormesh(tfr.times, tfr.freqs, data, cmap="RdBu_r", vmin=-100, vmax=100,
                                  shading="auto")
            ax.axvline(0.0, color="k", lw=0.8)
            ax.set_title(f"{cls} ({len(epochs[cls])} trials), {ch}", fontsize=9)
            if col == 0:
                ax.set_ylabel("Hz")
            if row == len(classes) - 1:
                ax.set_xlabel("s from cue")
    fig.colorbar(image, ax=axes, label="power change from the pre-cue rest (%)", shrink=0.8)
    _add_figure(report, fig, title,
                f"Morlet time-frequency power (n_cycles = f/2) per class over {', '.join(present)}, "
                f"as percent change from the pre-cue rest {BASELINE_S[0]:g} to {BASELINE_S[1]:g} s. "
                "Blue is desynchronisation (ERD): hand imagery should show it in the mu/beta band "
                "over the opposite hemisphere (left hand: C4, right hand: C3).")


def _mi_trials(raw, classes=None):
    """Trial windows (MI_WINDOW_START_S to the cue's end) band-passed to MI_BAND."""
    filtered = raw.copy().filter(*MI_BAND, verbose="error")
    trial_s = _trial_seconds(raw)
    epochs = _epochs(filtered, MI_WINDOW_START_S, trial_s, classes=classes, picks="eeg")
    inverse = {v: k for k, v in epochs.event_id.items()}
    return epochs, np.array([inverse[e] for e in epochs.events[:, 2]])


def _csp_section(report, title, raw) -> None:
    from mne.decoding import CSP

    epochs, y = _mi_trials(raw, classes=("left", "right"))
    if len(set(y)) < 2 or min(np.sum(y == c) for c in set(y)) < 2:
        raise _Missing("CSP needs at least two left and two right trials; the recording has "
                       f"{int(np.sum(y == 'left'))} left and {int(np.sum(y == 'right'))} right.")
    placed = [ch for ch, d in zip(epochs.ch_names, epochs.info["chs"])
              if np.all(np.isfinite(d["loc"][:3])) and np.any(d["loc"][:3] != 0)]
    if len(placed) < 3:
        raise _Missing("Fewer than three channels have standard 10-20 positions, so no topography.")
    epochs.pick(placed)
    n_components = min(4, len(placed))
    csp = CSP(n_components=n_components, reg="ledoit_wolf", log=True)
    csp.fit(epochs.get_data(copy=False), y)
    fig = csp.plot_patterns(epochs.info, components=list(range(n_components)), ch_type="eeg",
                            units="a.u.", size=1.5, show=False)
    _add_figure(report, fig, title,
                f"CSP patterns (MNE CSP, Ledoit-Wolf, {n_components} components) fitted on all "
                f"{len(y)} left/right calibration trials, {MI_BAND[0]:g}-{MI_BAND[1]:g} Hz, "
                f"{MI_WINDOW_START_S:g} s from the cue to its end; standard 10-20 positions. "
                "Patterns focal over C3 and C4 are what hand imagery should give.")


def chance_bound(n_trials: int, n_classes: int, alpha: float = CHANCE_ALPHA) -> float:
    """The accuracy a chance classifier exceeds with probability `alpha` for `n_trials` trials
    (the binomial bound of Combrisson & Jerbi 2015), e.g. 0.5 classes 2 and very many trials."""
    from scipy import stats

    if n_trials <= 0:
        return math.nan
    return float(stats.binom.ppf(1.0 - alpha, n_trials, 1.0 / n_classes) / n_trials)


def _csp_lda_predictions(epochs, y, seed: int, smallest: int) -> np.ndarray:
    """One cross-validated CSP+LDA prediction per trial: stratified k-fold (shuffled, `seed`),
    k = CV_FOLDS or the smallest class's trial count if fewer."""
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    from brave_sim.decode.models.baselines import make_csp_lda

    X = epochs.get_data(copy=False).astype(np.float64)
    cv = StratifiedKFold(n_splits=min(CV_FOLDS, smallest), shuffle=True, random_state=seed)
    return cross_val_predict(make_csp_lda(n_components=min(6, X.shape[1])), X, y, cv=cv)


def cross_validated_accuracy(raw, seed: int = 0) -> dict:
    """Stratified k-fold CSP+LDA (brave_sim.decode.models.baselines.make_csp_lda) on the trials of a
    calibration recording: one prediction per trial, the confusion matrix and its accuracy."""
    from sklearn.metrics import confusion_matrix

    from brave_sim.metrics.episode import wilson_interval

    epochs, y = _mi_trials(raw)
    labels = sorted(set(y))
    smallest = min(int(np.sum(y == c)) for c in labels) if labels else 0
    if len(labels) < 2 or smallest < 2:
        raise _Missing("Cross-validation needs two classes with at least two trials each; the "
                       f"recording has {', '.join(f'{c} x{int(np.sum(y == c))}' for c in labels)}.")
    folds = min(CV_FOLDS, smallest)
    predicted = _csp_lda_predictions(epochs, y, seed, smallest)
    correct = int(np.sum(predicted == y))
    low, high = wilson_interval(correct, len(y))
    return {"labels": labels, "confusion": confusion_matrix(y, predicted, labels=labels),
            "n": len(y), "correct": correct, "accuracy": correct / len(y), "wilson_95": (low, high),
            "folds": folds, "chance": 1.0 / len(labels), "chance_bound": chance_bound(len(y), len(labels))}


def _accuracy_section(report, title, raw) -> None:
    import matplotlib.pyplot as plt
    from sklearn.metrics import ConfusionMatrixDisplay

    res = cross_validated_accuracy(raw)
    fig, ax = plt.subplots(figsize=(4.2, 3.8), layout="constrained")
    ConfusionMatrixDisplay(res["confusion"], display_labels=res["labels"]).plot(
        ax=ax, cmap="Blues", colorbar=False)
    ax.set_title(f"accuracy {res['accuracy']:.0%} of {res['n']} trials")
    low, high = res["wilson_95"]
    above = low > res["chance_bound"]
    verdict = ("above chance: the interval's lower end is above the bound" if above else
               "not shown to be above chance" if res["accuracy"] <= res["chance_bound"] else
               "above the chance bound, but the interval reaches below it")
    caption = (f"Stratified {res['folds']}-fold cross-validation (shuffled, seed 0) of CSP + LDA "
               f"(brave_sim.decode.models.baselines.make_csp_lda, {MI_BAND[0]:g}-{MI_BAND[1]:g} Hz, "
               f"{MI_WINDOW_START_S:g} s from the cue to its end, one prediction per trial) on the "
               f"calibration trials: {res['correct']}/{res['n']} = {res['accuracy']:.1%}, 95% Wilson "
               f"interval {low:.1%}-{high:.1%}. Chance is {res['chance']:.1%}; with {res['n']} trials "
               f"a chance classifier exceeds {res['chance_bound']:.1%} with p = {CHANCE_ALPHA:g} "
               f"(binomial bound, Combrisson & Jerbi 2015): {verdict}. This is a check of the "
               "recording, not of the session's decoder, which was trained on all of it.")
    _add_figure(report, fig, title, caption)


def _cv_accuracy(filtered, tmin: float, tmax: float, picks, seed: int = 0) -> tuple[float, int]:
    """Left-vs-right CSP+LDA on an already band-passed recording, cross-validated as
    `cross_validated_accuracy`: (accuracy, trials)."""
    epochs = _epochs(filtered, tmin, tmax, classes=("left", "right"), picks=list(picks))
    inverse = {v: k for k, v in epochs.event_id.items()}
    y = np.array([inverse[e] for e in epochs.events[:, 2]])
    smallest = min((int(np.sum(y == c)) for c in ("left", "right")), default=0)
    if len(set(y)) < 2 or smallest < 2:
        raise _Missing("The audit needs at least two left and two right trials; the recording has "
                       f"{int(np.sum(y == 'left'))} left and {int(np.sum(y == 'right'))} right.")
    return float(np.mean(_csp_lda_predictions(epochs, y, seed, smallest) == y)), len(y)


def calibration_audit(raw, seed: int = 0) -> dict:
    """The confound audit of a calibration recording (brave_sim.decode.evaluation.audit's parts,
    on this one wearer): left-vs-right CSP+LDA cross-validated as the accuracy section does, on
    all channels, on the ocular channels alone, on 0.5-4 Hz alone, and in windows from the cue
    on all and on the ocular channels. `reads_eyes` when the ocular-only score, or an ocular
    window overlapping the imagery span, is above both the issue's 0.55 and this many trials'
    chance bound (a small calibration cannot show 0.56 is not chance)."""
    import mne

    from brave_sim.decode.evaluation.audit import OCULAR_LIMIT, SLOW_BAND, TIME_WINDOWS, ocular_channels, verdict

    eeg = [raw.ch_names[i] for i in mne.pick_types(raw.info, eeg=True)]
    ocular, kind = ocular_channels(eeg)
    if not ocular:
        raise _Missing("The montage has none of the ocular (Fp1, Fp2, F7, F8) or frontal channels, "
                       "so the eyes cannot be audited; the other sections stand.")
    trial_s = _trial_seconds(raw)
    imagery = raw.copy().filter(*MI_BAND, verbose="error")  # each band filtered once
    slow = raw.copy().filter(*SLOW_BAND, verbose="error")
    full, n = _cv_accuracy(imagery, MI_WINDOW_START_S, trial_s, eeg, seed)
    out = {"trials": n, "ocular_channels": list(ocular), "ocular_kind": kind, "all": full,
           "ocular_only": _cv_accuracy(imagery, MI_WINDOW_START_S, trial_s, ocular, seed)[0],
           "below_4hz": _cv_accuracy(slow, MI_WINDOW_START_S, trial_s, eeg, seed)[0],
           "windows_s": [], "time_all": [], "time_ocular": []}
    for a, b in TIME_WINDOWS:
        b = min(b, trial_s)
        if b - a < 0.3:
            continue
        out["windows_s"].append((a, b))
        out["time_all"].append(_cv_accuracy(imagery, a, b, eeg, seed)[0])
        out["time_ocular"].append(_cv_accuracy(imagery, a, b, ocular, seed)[0])
    out["bound"] = max(OCULAR_LIMIT, chance_bound(n, 2))
    # the windows judged are the evaluation audit's: the ocular-only score and every ocular window
    # that reaches past the imagery span's start
    judged = verdict({"ocular_only": {"accuracy": out["ocular_only"]},
                      "time": {"windows_s": out["windows_s"], "ocular": out["time_ocular"]}},
                     tmin=MI_WINDOW_START_S)
    out["ocular_max"] = judged["ocular_max"]
    out["reads_eyes"] = bool(out["ocular_max"] > out["bound"])
    return out


def _audit_section(report, title, raw) -> None:
    res = calibration_audit(raw)
    rows = [("all channels", res["all"]), (f"{res['ocular_kind']} channels alone ({', '.join(res['ocular_channels'])})",
                                            res["ocular_only"]), ("0.5-4 Hz alone", res["below_4hz"])]
    rows += [(f"{a:+.1f} to {b:+.1f} s from the cue: all / {res['ocular_kind']}", f"{x:.0%} / {o:.0%}")
             for (a, b), x, o in zip(res["windows_s"], res["time_all"], res["time_ocular"])]
    table = _table(("input (left vs right, CSP+LDA)", "cross-validated accuracy"),
                   [(k, f"{v:.0%}" if isinstance(v, float) else v) for k, v in rows])
    verdict = (f"READS THE EYES: the {res['ocular_kind']} channels alone reach {res['ocular_max']:.0%}, above "
               f"{res['bound']:.0%} (the larger of 55 % and the chance bound for {res['trials']} trials). "
               "What this calibration decodes may be where the wearer looked, not what they imagined."
               if res["reads_eyes"] else
               f"No sign of the eyes: the {res['ocular_kind']} channels alone reach at most "
               f"{res['ocular_max']:.0%}, within {res['bound']:.0%} (the larger of 55 % and the chance "
               f"bound for {res['trials']} trials).")
    note = ("<p>The same stratified cross-validation as the accuracy above, on inputs the eyes explain "
            "better than the brain (brave_sim.decode.evaluation.audit; docs/evaluation.md). A rise in the "
            "first 0.6 s after the cue, before imagery's ERD can build, points to the eyes or a visual "
            "response. Judged: the ocular-only score and every ocular window that reaches past "
            f"{MI_WINDOW_START_S:g} s.</p>")
    report.add_html(f"<p><b>{html.escape(verdict)}</b></p>" + table + note, title=title,
                    tags=("calibration", "audit"))


# ------------------------------------------------------------------ decoder, operating point
def _decoder_section(report, session: SessionFolder) -> dict:
    from brave_sim.decode.bundle import MANIFEST, verify_bundle

    file = _find(session, "train", MANIFEST)
    if not file.is_file():
        raise _Missing(f"No decoder yet ({file.relative_to(session.path)} does not exist; run "
                       f"`brave session train {session.name}`).")
    manifest = verify_bundle(file.parent)
    training = manifest.get("training") or {}
    data = manifest.get("data") or {}
    online = manifest.get("online") or {}
    rows = [("bundle", str(file.parent.relative_to(session.path))),
            ("classes", ", ".join(manifest.get("classes", []))),
            ("members", ", ".join(manifest.get("members", []))),
            ("window", f"{manifest.get('window')} samples at {manifest.get('sfreq'):g} Hz"),
            ("band", training.get("band") or (manifest.get("filters") or {}).get("band")),
            ("trained on", data.get("kind") or data),
            ("adapted from", (manifest.get("adaptation") or {}).get("from") or "n/a"),
            ("online threshold", online.get("threshold")), ("hysteresis", online.get("hysteresis")),
            ("files verified", f"{len(manifest.get('files', {}))} (sha256 as listed)")]
    report.add_html(_table(("", ""), rows), title="Decoder", tags=("decoder",))
    return manifest


def _operating_point_section(report, manifest: dict) -> None:
    import matplotlib.pyplot as plt

    point = manifest.get("operating_point")
    if not point:
        raise _Missing("The decoder has no operating point yet (run the operating-point step); "
                       f"it decides with the threshold {(manifest.get('online') or {}).get('threshold', 'default')}.")
    rows = [r for r in point.get("tradeoff", []) if r.get("threshold") is not None]
    if not rows:
        raise _Missing("The decoder's operating point lists no trade-off rows.")
    th = [r["threshold"] for r in rows]
    fig, ax = plt.subplots(figsize=(6.0, 3.6), layout="constrained")
    for key, label, style in (("rest_false_movement", "rest decisions that move (false movements)", "o-"),
                              ("imagery_recall", "imagery decisions that follow the cue (recall)", "s-"),
                              ("imagery_wrong_way", "imagery decisions the wrong way", "^--")):
        values = [np.nan if r.get(key) is None else r[key] for r in rows]
        ax.plot(th, values, style, label=label, ms=4)
    budget = point.get("rest_false_budget")
    if budget is not None:
        ax.axhline(budget, color="grey", lw=0.8, ls=":", label=f"false-movement budget {budget:g}")
    picked = point.get("picked") or {}
    if picked.get("threshold") is not None:
        ax.axvline(picked["threshold"], color="k", lw=1.0, label=f"picked {picked['threshold']:g}")
    ax.set_xlabel("entry threshold (class probability)")
    ax.set_ylabel("share of decisions")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7, loc="best")
    n_rest, n_imagery = rows[0].get("n_rest"), rows[0].get("n_imagery")
    caption = (f"Threshold against false movements at rest and imagery recall, from the bundle's "
               f"operating-point session ({point.get('trials_per_class', '?')} cues per class, "
               f"source {point.get('source', '?')}; {n_rest} rest and {n_imagery} imagery decisions "
               f"at 15 Hz). Picked: the lowest threshold within the budget"
               + ("" if picked.get("within_budget", True) else " (none was; the strictest tried)")
               + f": {picked.get('threshold')} (rest {_cell(picked.get('rest_false_movement'))}, "
               f"recall {_cell(picked.get('imagery_recall'))}).")
    _add_figure(report, fig, "Operating point", caption)


def _bit_budget_section(report, manifest: dict) -> None:
    """Where the decoder's bits go before the loop: per window, per cue, under goal selection's
    rule (all on the operating-point session); the loop's own figure is a run's or a sweep's."""
    from brave_sim.decode.selection import pick_rule
    from brave_sim.study.plots import bit_waterfall

    block = manifest.get("selection")
    if not block or not block.get("tradeoff"):
        raise _Missing("The decoder's calibration holds no goal-selection trade-off (bundles calibrated "
                       "before it was written; calibrate again to get one).")
    offline = block.get("offline") or {}
    pick = pick_rule(block["tradeoff"], 1.0)
    steps = [("offline, per window", (offline.get("per_window") or {}).get("bits_per_min")),
             ("offline, per cue (trial)", (offline.get("per_cue") or {}).get("bits_per_min")),
             ("selection rule (1 false/min at rest)", pick["bits_per_min"] if pick["within_budget"] else 0.0)]
    fig = bit_waterfall(steps, "bits per minute on the operating-point session")
    caption = (f"Left vs right, from the same stream as the operating point: independent "
               f"{block.get('imagery_from_s', 0.5):g} s-late windows, each cue's windows voted, and goal "
               f"selection's accumulated evidence under the rule the loop takes at 1 false selection a "
               f"minute at rest (threshold {pick['threshold']:g}, weighting {pick.get('weighting', 'none')}, "
               f"leak {pick.get('leak', 0):g}; "
               + ("within the budget" if pick["within_budget"] else "no rule was within the budget: 0")
               + "). The loop's figure (MI over the brain's proposals) comes from a run or a sweep "
               "with control.design = 'goal_select'.")
    _add_figure(report, fig, "Bit budget (goal selection)", caption)


# ------------------------------------------------------------------ runs
def run_summaries(session: SessionFolder) -> list[tuple[str, dict | str]]:
    """(run folder name, summary dict or the sentence saying why it could not be read), in order."""
    runs = session.step_dir("run", make=False)
    if not runs.is_dir():
        return []
    out = []
    for d in sorted((p for p in runs.iterdir() if p.is_dir()),
                    key=lambda p: (not p.name.isdigit(), int(p.name) if p.name.isdigit() else 0, p.name)):
        file = d / "summary.json"
        if not file.is_file():
            out.append((d.name, "no summary.json (the run did not finish)"))
            continue
        try:
            summary = json.loads(file.read_text())
            if not isinstance(summary, dict):
                raise ValueError("not a JSON object")
            out.append((d.name, summary))
        except (ValueError, UnicodeDecodeError) as exc:
            out.append((d.name, f"summary.json is damaged ({exc})"))
    return out


def travel_shares(summary: dict) -> dict:
    """Who moved the arm: the shares of the applied joint travel (brave_sim.control.travel) by
    the decoder, the voice nudges (HITL) and the voice pose words; None when nothing moved."""
    travel = summary.get("travel_rad") or {}
    parts = {k: max(0.0, float(travel.get(f"{k}_rad") or 0.0)) for k in ("decoder", "voice", "pose")}
    total = sum(parts.values())
    return {k: (v / total if total > 1e-12 else None) for k, v in parts.items()}


RUN_FIELDS = (("success", "success"), ("reason", "reason"), ("time to grasp (s)", "time_to_grasp_s"),
              ("backend", "backend"), ("decoder", "decoder"), ("decoder travel share", "decoder_travel_share"),
              ("MI bit rate (bits/min)", "itr_mi_bits_per_min"), ("independent decisions", "itr_decisions"),
              ("balanced accuracy", "balanced_online_accuracy"), ("movement recall", "movement_recall"),
              ("false movements / min at rest", "false_movements_per_min"),
              ("voice commands", "voice_commands"), ("rejections", "rejections"),
              ("sim time (s)", "sim_time_s"), ("error", "error"))


def _runs_section(report, session: SessionFolder) -> None:
    import matplotlib.pyplot as plt

    runs = run_summaries(session)
    if not runs:
        raise _Missing(f"No run yet (run `brave session run {session.name}`).")
    good = [(name, s) for name, s in runs if isinstance(s, dict)]
    notes = "".join(f"<p>Run {html.escape(name)}: {html.escape(s)}.</p>" for name, s in runs
                    if not isinstance(s, dict))
    if good:
        header = ["run"] + [name for name, _ in good]
        rows = [[label] + [s.get(key) for _, s in good] for label, key in RUN_FIELDS]
        shares = [travel_shares(s) for _, s in good]
        rows.insert(6, ["voice nudge (HITL) travel share"] + [sh["voice"] for sh in shares])
        rows.insert(7, ["voice pose travel share"] + [sh["pose"] for sh in shares])
        report.add_html(_table(header, rows) + notes, title="Runs", tags=("runs",))
        fig, ax = plt.subplots(figsize=(6.0, 0.6 * len(good) + 1.4), layout="constrained")
        left = np.zeros(len(good))
        names = [f"run {n}" for n, _ in good]
        for key, label, color in (("decoder", "decoder (EEG)", "tab:blue"),
                                  ("voice", "voice nudges (HITL)", "tab:orange"),
                                  ("pose", "voice pose words", "tab:green")):
            width = np.array([np.nan_to_num(sh[key] if sh[key] is not None else 0.0) for sh in shares])
            ax.barh(names, width, left=left, color=color, label=label)
            left += width
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of the applied joint travel")
        ax.legend(fontsize=7, loc="lower right")
        ax.invert_yaxis()
        _add_figure(report, fig, "Who moved the arm",
                    "Per run, the applied joint-target travel each source caused "
                    "(brave_sim.control.travel: decoded steps, voice nudges, pose words; "
                    "a run where nothing moved shows an empty bar).")
    else:
        report.add_html(notes, title="Runs", tags=("runs",))
