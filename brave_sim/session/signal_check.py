"""The signal check before a session: per electrode, is the signal fit to calibrate on?

For `seconds` of the source (on its clock) every channel is checked for: railed and flat
(the live fault detector's rules, `brave_sim.eeg.quality`, counted over the check), line
noise (50 and 60 Hz power against the 1-40 Hz EEG band, dB), drift (the slow trend, µV/s),
the EEG band's amplitude (RMS, µV) and, on a Cyton or Cyton+Daisy, the lead-off impedance
(`brave_sim.session.impedance`). Any bad channel, or a stream that is not there, is a NO-GO,
with one sentence per bad channel. The thresholds and where each comes from are in
`Thresholds` and `SOURCES`, here only.

Writes out_dir/check.json (the result), out_dir/table.txt (the terminal table) and, with
`rerun=True`, out_dir/check.rrd (the traces, the per-channel metrics and the verdicts).
"""
from __future__ import annotations

import io
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import signal

from brave_sim.eeg.quality import RAIL_UV, describe
from brave_sim.errors import BraveError
from brave_sim.record import TIMELINE

#: The EEG band the line noise and the amplitude are measured against (Hz).
EEG_BAND = (1.0, 40.0)
#: Mains frequencies, and the half-width of the band counted as each one's power (Hz).
LINE_HZ = (50.0, 60.0)
LINE_HALF_HZ = 1.5
#: Kinds of the fault detector that mean the stream itself is unfit (not one channel).
STREAM_FAULTS = ("channels", "rate", "stalled", "source_error", "montage", "nonfinite")
#: The least share of the expected samples a check must see.
MIN_SAMPLE_SHARE = 0.9
MIN_SECONDS = 2.0


@dataclass(frozen=True)
class Thresholds:
    """What makes a channel bad (see SOURCES for where each value comes from)."""

    rail_uv: float = RAIL_UV          # |sample| at or above: railed
    flat_s: float = 1.0               # no change for this long: flat
    line_db: float = 0.0              # 50/60 Hz power over the 1-40 Hz power, above: bad
    drift_uv_s: float = 25.0          # |linear trend| above: drifting
    drift_min_s: float = 10.0         # a check shorter than this does not judge drift
    rms_min_uv: float = 1.0           # 1-40 Hz RMS below: no EEG
    rms_max_uv: float = 100.0         # 1-40 Hz RMS above: artefact, not EEG
    impedance_kohm: float = 750.0     # lead-off impedance above: poor contact


#: Where each threshold comes from, in one place (docs/signal_check.md shows this table).
SOURCES = {
    "rail_uv": "OpenBCI GUI's railed rule: 90 % of the Cyton's full scale at its default gain "
               "x24 (4.5 V / 24), as brave_sim.eeg.quality.RAIL_UV; the same detector runs live.",
    "flat_s": "brave_sim.eeg.quality.QualityMonitor's flat rule: a channel that has not changed "
              "for 1 s (a real ADC always moves by some counts).",
    "line_db": "Project rule: mains power as large as the whole 1-40 Hz EEG band (0 dB) swamps it; "
               "EEGLAB's clean_rawdata flags line noise relative to the other channels instead "
               "(LineNoiseCriterion, 4 SD), which cannot see noise on every channel.",
    "drift_uv_s": "Project rule: 25 µV/s moves the baseline by 100 µV, several times the EEG's RMS, "
                  "within one 4-s trial; on the DC-coupled Cyton such a trend heads for the rail.",
    "drift_min_s": "A trend needs a long window: over 4 s, eye movements read as 26-38 µV/s on "
                   "Fp1, Fp2, F7, F3 of the clean EEGMMIDB S001R04 (the first wall-clock run); "
                   "10 s is the check's default length.",
    "rms_min_uv": "Scalp EEG is 10-100 µV (Teplan 2002, Measurement Science Review 2(2)); under "
                  "1 µV RMS in 1-40 Hz an electrode is bridged to the reference or shorted.",
    "rms_max_uv": "Same source: no scalp EEG reaches 100 µV RMS over seconds; that is movement, "
                  "muscle or a loose electrode.",
    "impedance_kohm": "OpenBCI GUI's Cyton signal check: 750 kΩ is its default limit of a good "
                      "reading (OpenBCI forum, discussion 3870); wet-gel clinical practice asks "
                      "< 10 kΩ (eeghacker 2014); set it lower for gel caps. Current source ±20 %.",
}


def channel_metrics(x_uv: np.ndarray, sfreq: float) -> dict[str, np.ndarray]:
    """Per channel (rows of `x_uv`, µV): 1-40 Hz RMS, linear drift (µV/s), and the larger
    of the 50 and 60 Hz line powers against the 1-40 Hz power (dB) with its frequency."""
    x = np.asarray(x_uv, float)
    n_ch, n = x.shape
    t = np.arange(n) / sfreq
    drift = np.polyfit(t, x.T, 1)[0] if n > 1 else np.zeros(n_ch)
    f, p = signal.welch(x, fs=sfreq, nperseg=min(n, int(round(2 * sfreq))), detrend="linear", axis=1)
    df = f[1] - f[0]
    band = p[:, (f >= EEG_BAND[0]) & (f <= EEG_BAND[1])].sum(1) * df
    floor = np.finfo(float).tiny
    line_db = np.full(n_ch, -np.inf)
    line_hz = np.full(n_ch, LINE_HZ[0])
    for hz in LINE_HZ:
        if hz + LINE_HALF_HZ >= sfreq / 2:
            continue
        power = p[:, (f >= hz - LINE_HALF_HZ) & (f <= hz + LINE_HALF_HZ)].sum(1) * df
        db = 10 * np.log10(np.maximum(power, floor) / np.maximum(band, floor))
        better = db > line_db
        line_db, line_hz = np.where(better, db, line_db), np.where(better, hz, line_hz)
    return {"rms_uv": np.sqrt(band), "drift_uv_s": drift, "line_db": line_db, "line_hz": line_hz}


def judge_channel(name: str, m: dict, th: Thresholds, seconds: float = float("inf")) -> dict:
    """One channel's verdict from its metrics over `seconds`: faults, and one sentence naming them."""
    faults, why = [], []
    if m["railed_share"] > 0:
        faults.append("railed")
        why.append(f"railed (|signal| ≥ {th.rail_uv / 1e3:.0f} mV, the ADC's limit) for "
                   f"{100 * m['railed_share']:.0f} % of the check")
    elif m["flat_share"] > 0:
        faults.append("flat")
        why.append(f"a flat line (no change for {th.flat_s:g} s or more) for "
                   f"{100 * m['flat_share']:.0f} % of the check")
    else:
        if m["line_db"] is not None and m["line_db"] > th.line_db:
            faults.append("line_noise")
            why.append(f"{m['line_hz']:g} Hz line noise {m['line_db']:+.1f} dB against the "
                       f"1-40 Hz EEG (limit {th.line_db:+g} dB)")
        if seconds >= th.drift_min_s and abs(m["drift_uv_s"]) > th.drift_uv_s:
            faults.append("drift")
            why.append(f"drifts {m['drift_uv_s']:+.0f} µV/s (limit ±{th.drift_uv_s:g} µV/s)")
        if m["rms_uv"] < th.rms_min_uv:
            faults.append("low_amplitude")
            why.append(f"only {m['rms_uv']:.2f} µV RMS in 1-40 Hz (bridged or shorted? EEG has "
                       f"at least {th.rms_min_uv:g} µV)")
        elif m["rms_uv"] > th.rms_max_uv:
            faults.append("high_amplitude")
            why.append(f"{m['rms_uv']:.0f} µV RMS in 1-40 Hz, more than EEG's "
                       f"{th.rms_max_uv:g} µV (movement, muscle or a loose electrode)")
    z = m.get("impedance_kohm")
    if z is not None and z > th.impedance_kohm:
        faults.append("impedance")
        why.append(f"impedance {z:.0f} kΩ (limit {th.impedance_kohm:g} kΩ)")
    reason = (name + ": " + "; ".join(why)) if why else f"{name}: all checks passed"
    return {"name": name, "verdict": "bad" if faults else "ok", "reason": reason, "faults": faults,
            "railed": m["railed_share"] > 0, "flat": m["flat_share"] > 0, **m}


class _Reading:
    """The check's samples, and per channel the samples the fault detector flagged."""

    def __init__(self, ch_names):
        self.ch_names = tuple(ch_names)
        self.blocks: list[np.ndarray] = []
        self.index = {c: i for i, c in enumerate(self.ch_names)}
        self.railed = np.zeros(len(ch_names))
        self.flat = np.zeros(len(ch_names))
        self.stream_faults: dict[str, object] = {}
        self.gaps_s = 0.0

    def add(self, chunk) -> None:
        n = chunk.data.shape[1] if chunk.data.ndim == 2 else 0
        for kind, value in chunk.faults.items():
            if kind in STREAM_FAULTS:
                self.stream_faults.setdefault(kind, value)
            elif kind == "gap":
                self.gaps_s += float(value)
        if not n:
            return
        for c in chunk.faults.get("railed", []):
            self.railed[self.index[c]] += n
        for c in chunk.faults.get("flat", []):
            self.flat[self.index[c]] += n
        self.blocks.append(np.asarray(chunk.data, float))

    @property
    def n(self) -> int:
        return int(sum(b.shape[1] for b in self.blocks))

    @property
    def data(self) -> np.ndarray:
        if not self.blocks:
            return np.zeros((len(self.ch_names), 0))
        return np.concatenate(self.blocks, axis=1)


def _impedance_board(src):
    """The BrainFlow Cyton under a (monitored) source, or None where lead-off is not there."""
    from brave_sim.eeg.board import BrainFlowSource, board_id_of

    bare = getattr(src, "source", src)
    if isinstance(bare, BrainFlowSource) and bare.board_id in (board_id_of("cyton"),
                                                              board_id_of("cyton_daisy")):
        return bare.shim
    return None


def run_signal_check(source_spec: str, seconds: float, out_dir: Path | None, log=print,
                     rerun: bool = False, *, clock=None, source_kw: dict | None = None,
                     impedance: bool = True, thresholds: Thresholds | None = None,
                     impedance_s: tuple[float, float] = (1.5, 2.0), live: bool = False,
                     period_s: float = 0.04) -> dict:
    """Check the source's electrodes for `seconds`; the result (also out_dir/check.json):

    "go" (bool), "reason" (one sentence), "channels" (per channel: name, verdict "ok"/"bad",
    reason, faults, railed, flat, railed_share, flat_share, line_db, line_hz, drift_uv_s,
    rms_uv, impedance_kohm (None where not measured) and impedance_note), "stream_faults",
    "impedance" (how it went), "thresholds" and "sources". `clock`: the clock to read on
    (default wall time); `source_kw`: options for `make_source` (serial_port, file, gain,
    ch_names); `impedance_s`: (settle, measure) seconds per channel of the lead-off check;
    `live`: redraw the table on the terminal every second while reading.
    """
    from brave_sim.clock import WallClock
    from brave_sim.eeg.sources import make_source
    from brave_sim.eeg.spec import SourceSpec

    if not seconds >= MIN_SECONDS:
        raise BraveError(f"the signal check needs at least {MIN_SECONDS:g} s, not {seconds:g}")
    th = thresholds or Thresholds()
    clock = clock or WallClock()
    kw = dict(source_kw or {})
    if SourceSpec.parse(source_spec).kind == "brainflow":
        kw.setdefault("ch_names", None)  # a board's rows are its electrodes: check those
    gain = int(kw.get("gain") or 8)
    src = make_source(source_spec, clock, **kw)
    ch_names, sfreq = tuple(src.info.ch_names), float(src.info.sfreq)
    src.monitor.rail_uv, src.monitor.flat_s = th.rail_uv, th.flat_s
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    rec = _recorder(out / "check.rrd", ch_names) if (rerun and out is not None) else None
    reading = _Reading(ch_names)
    log(f"signal check: {seconds:g} s of {source_spec} ({len(ch_names)} channels, {sfreq:g} Hz)")
    try:
        view = None
        if live:  # the table so far, judged on what has arrived
            def view(r):
                return _result(source_spec, r.n / sfreq, sfreq, r, None, "measured after the signal", th)
        _read(src, clock, seconds, period_s, reading, rec, view)
        z_kohm, z_note = _impedances(src, reading, impedance, clock, gain, impedance_s, log)
    finally:
        src.close()
    result = _result(source_spec, seconds, sfreq, reading, z_kohm, z_note, th)
    table = render_table(result)
    log(table)
    if out is not None:
        (out / "check.json").write_text(json.dumps(result, indent=1, default=_plain))
        (out / "table.txt").write_text(table + "\n")
    if rec is not None:
        _record_verdicts(rec, result, seconds)
        rec.close()
    return result


def _read(src, clock, seconds, period_s, reading, rec, view=None) -> None:
    """Read `seconds` of the source into `reading` (and the rerun traces, sent once a second);
    `view(reading) -> result`: a live table redrawn every second."""
    live = None
    if view is not None:
        from rich.live import Live

        live = Live(auto_refresh=False, transient=True)
        live.start()
    try:
        t0 = last = clock.now()
        while clock.now() - t0 < seconds:
            t = clock.now()
            chunk = src.read()
            reading.add(chunk)
            if rec is not None and chunk.data.size:
                rec.eeg("raw", chunk.data, np.asarray(chunk.timestamps) - t0)
            if t - last >= 1.0:
                last = t
                if rec is not None:
                    rec.flush()
                if live is not None and reading.n >= src.info.sfreq:
                    live.update(_table(view(reading)), refresh=True)
            clock.sleep_until(t + period_s)
        reading.add(src.read())
    finally:
        if live is not None:
            live.stop()


def _impedances(src, reading, wanted: bool, clock, gain: int, impedance_s, log):
    """Per channel kΩ (None where not measured), and how it went, in a few words."""
    n_ch = len(reading.ch_names)
    if not wanted:
        return [None] * n_ch, "not measured (--no-impedance)"
    board = _impedance_board(src)
    if board is None:
        return [None] * n_ch, "not supported by this board"
    if not reading.n or {"channels", "stalled", "source_error"} & set(reading.stream_faults):
        return [None] * n_ch, "not measured: the stream is unfit"
    from brave_sim.session.impedance import measure_impedances

    log(f"lead-off impedance, one channel at a time ({n_ch} channels)")
    ohms = measure_impedances(board, src.read, clock, n_ch, float(src.info.sfreq), gain=gain, log=log,
                              settle_s=impedance_s[0], measure_s=impedance_s[1])
    return [z / 1e3 if np.isfinite(z) else None for z in ohms], "measured"


def _result(spec, seconds, sfreq, reading, z_kohm, z_note, th) -> dict:
    """The verdicts from what was read (z_kohm None: no impedances)."""
    ch_names = reading.ch_names
    z_kohm = z_kohm or [None] * len(ch_names)
    x = reading.data
    n = x.shape[1]
    stream = [describe(k, v) for k, v in reading.stream_faults.items()]
    if n < MIN_SAMPLE_SHARE * seconds * sfreq:
        stream.append(f"only {n} of the {seconds * sfreq:.0f} samples expected in {seconds:g} s arrived")
    channels = []
    if n >= sfreq:
        met = channel_metrics(x, sfreq)
        for i, name in enumerate(ch_names):
            m = {"railed_share": float(reading.railed[i] / n), "flat_share": float(reading.flat[i] / n),
                 "line_db": _finite(met["line_db"][i]), "line_hz": float(met["line_hz"][i]),
                 "drift_uv_s": float(met["drift_uv_s"][i]), "rms_uv": float(met["rms_uv"][i]),
                 "impedance_kohm": z_kohm[i], "impedance_note": z_note}
            channels.append(judge_channel(name, m, th, seconds))
    bad = [c for c in channels if c["verdict"] == "bad"]
    if stream:
        reason = "the stream is unfit: " + "; ".join(stream)
    elif bad:
        reason = f"{len(bad)} of {len(channels)} channels bad: " + "; ".join(c["reason"] for c in bad)
    else:
        reason = f"all {len(channels)} channels passed"
    return {"go": not stream and not bad and bool(channels), "reason": reason, "channels": channels,
            "source": spec, "seconds": float(seconds), "sfreq": sfreq, "n_samples": int(n),
            "lost_s": round(reading.gaps_s, 3), "stream_faults": stream, "impedance": z_note,
            "thresholds": asdict(th), "sources": SOURCES,
            "at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def _finite(value) -> float | None:
    """A number for check.json: None where there is none (no mains band below Nyquist)."""
    return float(value) if np.isfinite(value) else None


def _fmt(value, spec: str, none: str = "-") -> str:
    return none if value is None else format(value, spec)


def _table(result: dict):
    """The check as a rich Table."""
    from rich.table import Table

    table = Table(title=f"signal check: {result['source']} ({result['seconds']:g} s)")
    for col in ("ch", "verdict", "railed", "flat", "line dB (Hz)", "drift µV/s", "RMS µV", "Z kΩ", "reason"):
        table.add_column(col, overflow="fold")
    for c in result["channels"]:
        table.add_row(c["name"], c["verdict"].upper(), "yes" if c["railed"] else "no",
                      "yes" if c["flat"] else "no", _fmt(c["line_db"], "+.1f") + f" ({c['line_hz']:g})",
                      f"{c['drift_uv_s']:+.1f}", f"{c['rms_uv']:.1f}", _fmt(c["impedance_kohm"], ".1f"),
                      c["reason"].split(": ", 1)[1])
    return table


def render_table(result: dict) -> str:
    """The check as a plain-text table (rich's layout) with the GO / NO-GO line under it."""
    from rich.console import Console

    buf = io.StringIO()
    Console(file=buf, width=150, no_color=True, highlight=False).print(_table(result))
    verdict = "GO" if result["go"] else "NO-GO"
    lines = [buf.getvalue().rstrip(), f"impedance: {result['impedance']}",
             f"{verdict}: {result['reason']}"]
    return "\n".join(lines)


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def _recorder(path: Path, ch_names):
    """The run's rerun recorder (brave_sim.record), on the check's clock."""
    from brave_sim.record import RerunRecorder

    return RerunRecorder(path, tuple(ch_names), name=f"signal-check-{time.time_ns()}")


def _record_verdicts(rec, result: dict, seconds: float) -> None:
    """Each channel's metrics (metrics/<ch>/<key>) and verdict (verdict/<ch>), and the table."""
    rr = rec.rr
    rec.flush()
    rec.rec.set_time(TIMELINE, duration=float(seconds))
    for c in result["channels"]:
        for key in ("line_db", "drift_uv_s", "rms_uv", "impedance_kohm"):
            if c[key] is not None and np.isfinite(c[key]):
                rec.rec.log(f"metrics/{c['name']}/{key}", rr.Scalars(float(c[key])))
        rec.rec.log(f"verdict/{c['name']}",
                    rr.TextLog(c["reason"], level="ERROR" if c["verdict"] == "bad" else "INFO"))
    rec.rec.log("verdict/summary", rr.TextDocument(render_table(result)))
