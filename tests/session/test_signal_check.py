"""The signal check: the Cyton lead-off commands and formula without hardware, BrainFlow's
synthetic board, a real recording clean and with injected faults, and `brave signal-check`."""
import json

import numpy as np
import pytest

from brave_sim.clock import SimClock
from brave_sim.interfaces import Chunk
from brave_sim.session.impedance import (DRIVE_AMPS, DRIVE_HZ, SERIES_OHMS, impedance_commands,
                                         impedance_ohms, measure_impedances)
from brave_sim.session.signal_check import run_signal_check

SFREQ = 125.0


# ------------------------------------------------------------------ lead-off impedance
def test_impedance_commands_are_the_gui_strings():
    # OpenBCI GUI: channel at gain x1, normal input, in bias, SRB2/SRB1 off, then N-side lead-off
    assert impedance_commands(0, gain=8) == (["x1000100X", "z101Z"], ["x1040110X", "z100Z"])
    assert impedance_commands(8, gain=24) == (["xQ000100X", "zQ01Z"], ["xQ060110X", "zQ00Z"])
    assert impedance_commands(15, pin="p")[0] == ["xI000100X", "zI10Z"]


def _sine(amplitude_uv, seconds=4.0, seed=0):
    t = np.arange(int(seconds * SFREQ)) / SFREQ
    rng = np.random.default_rng(seed)
    eeg = 20 * np.sin(2 * np.pi * 10 * t) + rng.normal(0, 5, t.size)  # alpha and noise under it
    return amplitude_uv * np.sin(2 * np.pi * DRIVE_HZ * t + 0.3) + eeg


@pytest.mark.parametrize("ohms", [7.8e3, 500e3, 2e6])
def test_impedance_formula_on_a_known_sine(ohms):
    # Z = sqrt(2) * V_rms / 6 nA - 2.2 kΩ: a drive of amplitude A µV reads A / 6 nA - 2.2 kΩ
    amplitude_uv = DRIVE_AMPS * (ohms + SERIES_OHMS) * 1e6
    assert impedance_ohms(_sine(amplitude_uv), SFREQ) == pytest.approx(ohms, rel=0.03, abs=1e3)


class LeadOffModel:
    """A model of the Cyton's lead-off behaviour (not hardware): it keeps the commands it is
    sent, and the channel whose N-side lead-off is on carries 6 nA x (Z + 2.2 kΩ) at 31.25 Hz."""

    def __init__(self, clock, ohms):
        self.clock, self.ohms = clock, list(ohms)
        self.commands, self.active = [], set()
        self.keys = "12345678QWERTYUI"
        self.sent = 0
        self.rng = np.random.default_rng(1)

    def config_board(self, cmd):
        self.commands.append(cmd)
        if cmd.startswith("z"):
            ch = self.keys.index(cmd[1])
            (self.active.add if cmd[3] == "1" else self.active.discard)(ch)
            assert len(self.active) <= 1, "the GUI checks one channel at a time"

    def read(self):
        due = int(self.clock.now() * SFREQ) - self.sent
        t = (self.sent + np.arange(max(due, 0))) / SFREQ
        self.sent += t.size
        x = self.rng.normal(0, 5, (len(self.ohms), t.size))
        for ch in self.active:
            x[ch] += DRIVE_AMPS * (self.ohms[ch] + SERIES_OHMS) * 1e6 * np.sin(2 * np.pi * DRIVE_HZ * t)
        return Chunk(x.astype(np.float32), t, {})


def test_measure_impedances_drives_one_channel_at_a_time_and_restores_settings():
    clock = SimClock()
    ohms = [5e3, 20e3, 300e3, 1.5e6]
    board = LeadOffModel(clock, ohms)
    measured = measure_impedances(board, board.read, clock, len(ohms), SFREQ, gain=8)
    assert measured == pytest.approx(ohms, rel=0.05, abs=2e3)
    expected = [cmd for ch in range(len(ohms)) for part in impedance_commands(ch, 8) for cmd in part]
    assert board.commands == expected and not board.active


# ------------------------------------------------------------------ BrainFlow's synthetic board
def test_brainflow_synthetic_board_fails_on_its_50_hz_channel(tmp_path):
    # BrainFlow's synthetic board puts a 5*(k+1) Hz sine of 10*(k+1) µV RMS on its k-th EEG row
    # (synthetic_board.cpp): row 10 (F8 here) is a 50 Hz sine, as strong as mains hum; row 12's
    # 60 Hz sine is mostly removed by the source's 125 Hz anti-alias low-pass.
    result = run_signal_check("brainflow:synthetic", 3.0, tmp_path, log=lambda s: None)
    bad = {c["name"]: c for c in result["channels"] if c["verdict"] == "bad"}
    assert not result["go"] and list(bad) == ["F8"]
    assert bad["F8"]["faults"] == ["line_noise"] and bad["F8"]["line_hz"] == 50
    assert all(c["impedance_kohm"] is None and c["impedance_note"] == "not supported by this board"
               for c in result["channels"])
    saved = json.loads((tmp_path / "check.json").read_text())
    assert saved["go"] is False and "F8" in saved["reason"]
    assert "NO-GO" in (tmp_path / "table.txt").read_text()


# ------------------------------------------------------------------ a real recording
@pytest.fixture(scope="module")
def eegmmidb_raw(data_dir):
    from brave_sim.eeg.recordings import load_recording

    raw = load_recording(data_dir / "eeg" / "eegmmidb" / "S001" / "S001R04.edf")
    return raw.crop(0, 12.0).load_data()


FAULTS = {"C3": "railed", "O1": "flat", "F8": "line_noise", "P4": "drift"}


def _with_faults(raw):
    raw = raw.copy()
    x = raw.get_data()
    t = raw.times
    names = list(raw.ch_names)
    x[names.index("C3")] = 0.2              # 200 mV: past the Cyton's rail
    x[names.index("O1")] = 12e-6            # a constant: the electrode stopped changing
    x[names.index("F8")] += 150e-6 * np.sin(2 * np.pi * 50 * t)   # strong mains hum
    x[names.index("P4")] += 100e-6 * t      # a 100 µV/s drift
    raw._data[:] = x
    return raw


def test_injected_faults_give_no_go_naming_exactly_those_channels(eegmmidb_raw, tmp_path):
    from brave_sim.record import recorded_entities

    fif = tmp_path / "faulty_raw.fif"
    _with_faults(eegmmidb_raw).save(fif, verbose="error")
    out = tmp_path / "check"
    result = run_signal_check(f"replay:{fif}", 10.0, out, log=lambda s: None, rerun=True, clock=SimClock())
    bad = {c["name"]: c["faults"] for c in result["channels"] if c["verdict"] == "bad"}
    assert not result["go"]
    assert bad == {name: [kind] for name, kind in FAULTS.items()}
    words = {"railed": "railed", "flat": "flat line", "line_noise": "50 Hz line noise", "drift": "drifts"}
    for c in result["channels"]:
        if c["name"] in FAULTS:
            assert words[FAULTS[c["name"]]] in c["reason"] and c["name"] in result["reason"]
    entities = {e.lstrip("/") for e in recorded_entities(out / "check.rrd")}
    assert {"eeg/raw/C3", "metrics/F8/line_db", "verdict/P4", "verdict/summary"} <= entities


def test_the_clean_real_recording_gives_go(eegmmidb_raw, tmp_path):
    fif = tmp_path / "clean_raw.fif"
    eegmmidb_raw.save(fif, verbose="error")
    result = run_signal_check(f"replay:{fif}", 10.0, None, log=lambda s: None, clock=SimClock())
    assert result["go"], result["reason"]
    assert len(result["channels"]) == 16 and result["reason"] == "all 16 channels passed"


def test_a_source_that_sends_nothing_is_no_go(eegmmidb_raw, tmp_path):
    fif = tmp_path / "short_raw.fif"
    eegmmidb_raw.copy().crop(0, 1.0).save(fif, verbose="error")
    result = run_signal_check(f"replay:{fif}", 5.0, None, log=lambda s: None, clock=SimClock())
    assert not result["go"] and "samples expected" in result["reason"]


# ------------------------------------------------------------------ the command
def test_cli_exit_codes(eegmmidb_raw, tmp_path, capsys):
    from brave_sim.cli import main

    fif = tmp_path / "faulty_raw.fif"
    _with_faults(eegmmidb_raw).save(fif, verbose="error")
    out = tmp_path / "out"
    assert main(["signal-check", "--source", f"replay:{fif}", "--seconds", "2", "--out", str(out)]) == 1
    assert "NO-GO" in capsys.readouterr().out and (out / "check.json").exists()
    assert main(["signal-check", "--source", "brainflow:nonexistent"]) == 2
    assert main(["signal-check", "--source", "synthetic", "--seconds", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "Traceback" not in err


# ------------------------------------------------------------------ through BrainFlow's Cyton driver
@pytest.mark.slow  # BrainFlow waits 1 s on each of the Cyton's 8 gain commands before streaming
def test_cyton_impedance_through_brainflow(tmp_path):
    # BrainFlow's real Cyton driver on a pseudo-terminal whose far end is a model of the board:
    # the commands go through config_board while streaming, BrainFlow's gain tracker scales the
    # x1 samples, the source decimates 250 -> 125 Hz, and the GUI's formula gives the impedance.
    from tests.session.cyton_model import CytonModel

    ohms = [5e3, 2e6, 300e3, 20e3, 10e3, 60e3, 1e3, 100e3]
    board = CytonModel(ohms)
    try:
        result = run_signal_check("brainflow:cyton", 2.0, tmp_path, log=lambda s: None,
                                  source_kw={"serial_port": board.port, "gain": 8},
                                  impedance_s=(0.3, 1.2))
    finally:
        board.close()
    measured = [c["impedance_kohm"] * 1e3 for c in result["channels"]]
    assert measured == pytest.approx(ohms, rel=0.1, abs=3e3)
    bad = {c["name"]: c["faults"] for c in result["channels"] if c["verdict"] == "bad"}
    assert not result["go"] and bad == {"Fp2": ["impedance"]} and result["impedance"] == "measured"
    expected = [cmd for ch in range(8) for part in impedance_commands(ch, 8) for cmd in part]
    sent = [c for c in board.commands if c[0] in "xz"]
    assert sent[-len(expected):] == expected and not board.drive
