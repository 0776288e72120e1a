"""The Cyton's electrode impedance, measured as the OpenBCI GUI measures it: the ADS1299's
lead-off current source drives 6 nA at 31.2 Hz into one electrode at a time, and the voltage
it makes there, divided by the current, less the board's 2.2 kΩ series resistor, is the
impedance.

The commands (OpenBCI GUI, BoardCyton.setCheckingImpedanceCyton): the channel at gain x1,
normal input, in bias, SRB2 and SRB1 disconnected (`x{ch}000100X`), then the lead-off
command `z{ch}{P}{N}Z` with the N-side (electrodes referenced through SRB2 sit on N) or the
P-side on; afterwards the channel's own settings again and `z{ch}00Z`. One channel at a
time: the GUI found that several at once give wrong readings (OpenBCI_GUI issue #983).

The formula (OpenBCI GUI, DataProcessing): Z = sqrt(2) * V_rms / 6 nA - 2.2 kΩ, clipped at 0.
Here V_rms is taken in a narrow band around 31.25 Hz (the GUI takes its broad-band filtered
data), so the EEG under the drive signal adds less. The ADS1299's current source is good to
±20 % (OpenBCI_GUI pull request #1211), and so is the reading.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from brave_sim.eeg.board import CHANNEL_KEYS, GAIN_CODES, gain_commands
from brave_sim.errors import BraveError

#: The ADS1299 lead-off drive the Cyton firmware sets (OpenBCI GUI: leadOffDrive_amps).
DRIVE_AMPS = 6.0e-9
#: Its frequency: the ADS1299's AC lead-off at f_DR / 8 = 250 / 8 Hz.
DRIVE_HZ = 31.25
#: The series resistor on every Cyton input (OpenBCI GUI: series_resistor_ohms).
SERIES_OHMS = 2200.0
#: Half-width of the band around DRIVE_HZ whose RMS is the drive's voltage.
BAND_HALF_HZ = 2.0


def impedance_commands(channel: int, gain: int = 8, pin: str = "n") -> tuple[list[str], list[str]]:
    """The commands that start and stop the lead-off check on `channel` (0-based, Cyton
    1-8 then Daisy 9-16): (start, stop). `gain` is the channel's gain to restore."""
    if not 0 <= channel < len(CHANNEL_KEYS):
        raise BraveError(f"the Cyton+Daisy has channels 1-{len(CHANNEL_KEYS)}, not {channel + 1}")
    if pin not in ("n", "p"):
        raise BraveError(f"the lead-off pin is 'n' or 'p', not {pin!r}")
    key = CHANNEL_KEYS[channel]
    p, n = ("0", "1") if pin == "n" else ("1", "0")
    start = [f"x{key}0{GAIN_CODES[1]}0100X", f"z{key}{p}{n}Z"]
    stop = [gain_commands(gain, len(CHANNEL_KEYS))[channel], f"z{key}00Z"]
    return start, stop


def drive_rms_uv(x_uv: np.ndarray, sfreq: float) -> float:
    """RMS (µV) of one channel's samples in the band around the drive frequency."""
    x = np.asarray(x_uv, float)
    lo, hi = DRIVE_HZ - BAND_HALF_HZ, DRIVE_HZ + BAND_HALF_HZ
    if hi >= sfreq / 2:
        raise BraveError(f"{sfreq:g} Hz is too slow to see the {DRIVE_HZ:g} Hz lead-off drive")
    sos = signal.butter(4, [lo, hi], btype="bandpass", fs=sfreq, output="sos")
    y = signal.sosfiltfilt(sos, x - x.mean())
    edge = min(int(round(0.25 * sfreq)), y.size // 4)  # the filter's start and end transients
    y = y[edge:y.size - edge]
    return float(np.sqrt(np.mean(y ** 2))) if y.size else float("nan")


def impedance_ohms(x_uv: np.ndarray, sfreq: float) -> float:
    """The OpenBCI GUI's impedance from samples taken with the lead-off drive on."""
    z = math.sqrt(2.0) * drive_rms_uv(x_uv, sfreq) * 1e-6 / DRIVE_AMPS - SERIES_OHMS
    return max(z, 0.0)


def measure_impedances(board, read, clock, n_channels: int, sfreq: float, gain: int = 8,
                       settle_s: float = 1.5, measure_s: float = 2.0, pin: str = "n",
                       log=None, period_s: float = 0.04) -> list[float]:
    """Impedance (Ω) of each channel in turn, one channel's drive on at a time.

    `board.config_board(cmd)` sends a command (BrainFlow's BoardShim); `read()` returns the
    next Chunk (µV); `clock` paces it. The samples of the first `settle_s` after switching
    are dropped (the GUI's readings settle after a second or two). Every channel's settings
    are restored, also when a read fails.
    """
    out: list[float] = []
    for ch in range(n_channels):
        start, stop = impedance_commands(ch, gain, pin)
        for cmd in start:
            board.config_board(cmd)
        try:
            _collect(read, clock, settle_s, period_s)
            x = _collect(read, clock, measure_s, period_s)
        finally:
            for cmd in stop:
                board.config_board(cmd)
        enough = x.shape[0] > ch and x.shape[1] >= sfreq
        z = impedance_ohms(x[ch], sfreq) if enough else float("nan")
        out.append(z)
        if log is not None:
            log(f"  impedance channel {ch + 1}: {z / 1e3:.1f} kΩ")
    return out


def _collect(read, clock, seconds: float, period_s: float) -> np.ndarray:
    blocks = []
    t_end = clock.now() + seconds
    while clock.now() < t_end:
        t = clock.now()
        chunk = read()
        if chunk.data.size:
            blocks.append(np.asarray(chunk.data, float))
        clock.sleep_until(t + period_s)
    return np.concatenate(blocks, axis=1) if blocks else np.zeros((0, 0))
