"""BrainFlow boards: the synthetic board and the playback-file board (no hardware needed)."""
import time

import numpy as np
import pytest

from brave_sim.clock import WallClock
from brave_sim.eeg.board import BrainFlowSource, board_id_of, gain_commands
from brave_sim.eeg.sources import make_source
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS

pytestmark = pytest.mark.filterwarnings("ignore:pkg_resources is deprecated")


def _collect(src, n_samples, deadline_s=30.0):
    """Read until `n_samples` have come (a busy host only makes this take longer)."""
    out, end = [], time.monotonic() + deadline_s
    while sum(c.n_samples for c in out) < n_samples and time.monotonic() < end:
        time.sleep(0.05)
        out.append(src.read())
    return out


def test_gain_commands_follow_the_cyton_protocol():
    cmds = gain_commands(8)
    assert len(cmds) == 16 and cmds[0] == "x1040110X" and cmds[8] == "xQ040110X" and cmds[15] == "xI040110X"
    assert gain_commands(24, 8)[3] == "x4060110X"
    with pytest.raises(BraveError, match="gain"):
        gain_commands(7)
    with pytest.raises(BraveError, match="unknown BrainFlow board"):
        board_id_of("toaster")


def test_synthetic_board_decimated_to_125():
    clock = WallClock()
    src = make_source("brainflow:synthetic", clock)
    try:
        chunks = _collect(src, 150)
    finally:
        src.close()
    data = np.concatenate([c.data for c in chunks if c.n_samples], 1)
    ts = np.concatenate([c.timestamps for c in chunks if c.n_samples])
    assert src.info.sfreq == 125.0 and src.info.ch_names == CYTON_DAISY_CHANNELS
    assert data.shape[0] == 16 and data.shape[1] >= 150
    # the 250 Hz board decimated by 2, on the board's own sample times (not the wall clock:
    # BrainFlow's thread catches up after a stall, so the mean rate holds on a busy host)
    assert (len(ts) - 1) / (ts[-1] - ts[0]) == pytest.approx(125, rel=0.2)
    assert np.all(np.isfinite(data)) and data.std() > 0
    assert not any("channels" in c.faults for c in chunks)


def test_playback_board_plays_a_brainflow_file(tmp_path):
    from brainflow.board_shim import BoardIds, BoardShim
    from brainflow.data_filter import DataFilter

    descr = BoardShim.get_board_descr(BoardIds.CYTON_DAISY_BOARD.value)
    n = 125 * 3
    data = np.zeros((descr["num_rows"], n))
    data[descr["eeg_channels"]] = (np.arange(16)[:, None] + 1) * 10.0 + np.sin(np.arange(n) / 5)[None]
    data[descr["timestamp_channel"]] = 1.7e9 + np.arange(n) / 125
    f = tmp_path / "play.csv"
    DataFilter.write_file(data, str(f), "w")
    src = BrainFlowSource("playback", WallClock(), file=str(f))
    try:
        chunks = _collect(src, 100)
    finally:
        src.close()
    got = np.concatenate([c.data for c in chunks if c.n_samples], 1)
    assert got.shape[0] == 16 and got.shape[1] > 50
    # each row is the file's row: channel k sits around 10*(k+1) µV
    assert np.allclose(got.mean(1), (np.arange(16) + 1) * 10.0, atol=1.1)


def test_missing_dongle_is_one_sentence():
    with pytest.raises(BraveError, match="could not start board cyton_daisy"):
        BrainFlowSource("cyton_daisy", WallClock(), serial_port="/dev/ttyUSB_not_there")


def test_start_errors_are_named_by_brainflows_own_exit_codes():
    import inspect
    import re

    from brainflow.exit_codes import BrainFlowError, BrainFlowExitCodes

    from brave_sim.eeg.board import start_error

    # the codes come from brainflow.exit_codes, not a copy of their numbers
    assert not re.search(r"\{\s*\d+\s*:", inspect.getsource(start_error))
    said = {code: start_error("cyton_daisy", BrainFlowError("x", code), "/dev/ttyX")
            for code in BrainFlowExitCodes}
    assert "it is busy: another program" in said[BrainFlowExitCodes.PORT_ALREADY_OPEN_ERROR]
    assert "no board answers on /dev/ttyX" in said[BrainFlowExitCodes.UNABLE_TO_OPEN_PORT_ERROR]
    assert "does not answer" in said[BrainFlowExitCodes.BOARD_NOT_READY_ERROR]
    assert "refused the board's settings" in said[BrainFlowExitCodes.INVALID_ARGUMENTS_ERROR]
    assert "another session of this board" in said[BrainFlowExitCodes.ANOTHER_BOARD_IS_CREATED_ERROR]
    assert said[BrainFlowExitCodes.SER_PORT_ERROR] == \
        "BrainFlow could not start board cyton_daisy: SER_PORT_ERROR:3 x."
    assert start_error("synthetic", RuntimeError("odd"), None) == \
        "BrainFlow could not start board synthetic: odd."


def test_a_brainflow_command_says_its_sentence_and_no_pkg_resources_warning(tmp_path):
    """BrainFlow's pkg_resources UserWarning (two lines and a path) is not shown to a user."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    done = subprocess.run(
        [sys.executable, "-m", "brave_sim.cli", "session", "new", "x", "--root", str(tmp_path),
         "--source", "brainflow:cyton_daisy,serial_port=/dev/ttyUSB_brave_nowhere"],
        capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2
    assert "pkg_resources" not in done.stderr and "Warning" not in done.stderr, done.stderr
    assert done.stderr.strip().count("\n") == 0
    assert "no board answers on /dev/ttyUSB_brave_nowhere" in done.stderr
