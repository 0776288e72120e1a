"""A live board through BrainFlow: the Cyton+Daisy on its serial dongle, or BrainFlow's
synthetic and playback-file boards for tests.

The Cyton's programmable gain is set with its channel-settings commands (`x` + channel + power
+ gain code + input + bias + SRB2 + SRB1 + `X`); BrainFlow follows those commands to scale the
samples to µV. The BRAVE paper ran at gain x8.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from scipy import signal

from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ, Chunk, SourceInfo

log = logging.getLogger(__name__)

#: ADS1299 gain codes for the channel-settings command.
GAIN_CODES = {1: 0, 2: 1, 4: 2, 6: 3, 8: 4, 12: 5, 24: 6}
#: The channel characters of the Cyton (1-8) and the Daisy (9-16).
CHANNEL_KEYS = "12345678QWERTYUI"
_ALIASES = {"cyton_daisy": "CYTON_DAISY_BOARD", "cyton": "CYTON_BOARD", "synthetic": "SYNTHETIC_BOARD",
            "playback": "PLAYBACK_FILE_BOARD", "streaming": "STREAMING_BOARD"}


def board_id_of(name: str) -> int:
    """BrainFlow's board id for a name such as `cyton_daisy`, `synthetic` or `playback`."""
    from brave_sim.eeg.brainflow_api import BoardIds

    key = _ALIASES.get(name.lower(), name.upper())
    for candidate in (key, key + "_BOARD"):
        if candidate in BoardIds.__members__:
            return int(BoardIds[candidate].value)
    raise BraveError(f"unknown BrainFlow board {name!r}; try cyton_daisy, cyton, synthetic or playback")


def start_error(board: str, exc, serial_port: str | None) -> str:
    """BrainFlow's error code as the sentence a wearer's operator can act on."""
    from brave_sim.eeg.brainflow_api import BrainFlowExitCodes

    try:
        name = BrainFlowExitCodes(getattr(exc, "exit_code", None)).name
    except ValueError:      # no exit code, or one this BrainFlow does not know
        name = None
    where = f"on {serial_port}" if serial_port else "(no serial port given)"
    why = {"PORT_ALREADY_OPEN_ERROR": "it is busy: another program or session holds its port",
           "ANOTHER_BOARD_IS_CREATED_ERROR": "it is busy: another session of this board is open "
                                             "(close it first)",
           "UNABLE_TO_OPEN_PORT_ERROR": f"no board answers {where} (is the dongle plugged in, "
                                        "and no other program using it?)",
           "BOARD_NOT_READY_ERROR": f"the board {where} does not answer (is it switched on, the "
                                    "dongle's switch on PC?)",
           "INVALID_ARGUMENTS_ERROR": f"BrainFlow refused the board's settings {where} (a Cyton "
                                      "needs serial_port=..., a playback board file=...)"}
    return f"BrainFlow could not start board {board}: {why.get(name, exc)}."


def gain_commands(gain: int, n_channels: int = 16) -> list[str]:
    """The Cyton channel-settings commands that put every channel at `gain` (normal input,
    in bias, SRB2 on, SRB1 off: the OpenBCI defaults apart from the gain)."""
    if gain not in GAIN_CODES:
        raise BraveError(f"the Cyton's gain can be {', '.join(map(str, GAIN_CODES))}, not {gain}")
    return [f"x{CHANNEL_KEYS[i]}0{GAIN_CODES[gain]}0110X" for i in range(n_channels)]


class BrainFlowSource:
    """EEG from a BrainFlow board, in µV, with run-clock timestamps.

    `board` names the board (see `board_id_of`); `serial_port` is the dongle for a Cyton;
    `file` the BrainFlow CSV a playback board plays (as a Cyton+Daisy by default); `gain`
    the Cyton gain to set. A board faster than `sfreq` by an integer factor is decimated
    (causal anti-alias low-pass) so the loop sees its usual rate.
    """

    def __init__(self, board: str = "cyton_daisy", clock=None, serial_port: str | None = None,
                 file: str | None = None, gain: int = 8, sfreq: float = CYTON_DAISY_SFREQ,
                 master_board: str = "cyton_daisy", loop: bool = False, name: str | None = None):
        from brave_sim.eeg.brainflow_api import BoardShim, BrainFlowError, BrainFlowInputParams

        BoardShim.disable_board_logger()
        self.clock = clock
        self.board_id = board_id_of(board)
        params = BrainFlowInputParams()
        if serial_port:
            params.serial_port = serial_port
        descr_id = self.board_id
        if file:
            if not Path(file).is_file():
                raise BraveError(f"the BrainFlow playback file {file} does not exist.")
            params.file = str(file)
            params.master_board = board_id_of(master_board)
            descr_id = params.master_board
        descr = BoardShim.get_board_descr(descr_id)
        self._rows = descr["eeg_channels"]
        self._ts_row = descr["timestamp_channel"]
        native = float(descr["sampling_rate"])
        names = descr.get("eeg_names", "").split(",")
        if tuple(names[:len(self._rows)]) == CYTON_DAISY_CHANNELS[:len(self._rows)]:
            ch_names = tuple(names[:len(self._rows)])
        else:
            ch_names = CYTON_DAISY_CHANNELS[:len(self._rows)]
            log.warning("board %s labels its EEG rows %s; taking them as the Cyton+Daisy montage "
                        "in BrainFlow order", board, ",".join(names))
        self._factor = 1
        if native > sfreq and abs(native / sfreq - round(native / sfreq)) < 1e-9:
            self._factor = int(round(native / sfreq))
            self._sos = signal.butter(8, 0.4 * sfreq, fs=native, output="sos")
            self._zi = np.zeros((self._sos.shape[0], len(self._rows), 2))
            self._phase = 0
        self.info = SourceInfo(ch_names, native / self._factor, "uV", name or f"brainflow:{board}")
        self.shim = BoardShim(self.board_id, params)
        try:
            self.shim.prepare_session()
            if self.board_id in (board_id_of("cyton_daisy"), board_id_of("cyton")):
                for cmd in gain_commands(gain, len(self._rows)):
                    self.shim.config_board(cmd)
                log.info("set the Cyton's gain to x%d on %d channels", gain, len(self._rows))
            if file and loop:
                self.shim.config_board("loopback_true")
            self.shim.start_stream()
        except BrainFlowError as exc:
            self._release()
            raise BraveError(start_error(board, exc, serial_port)) from exc
        self._offset = None
        self.closed = False

    def _decimate(self, x: np.ndarray, ts: np.ndarray):
        y, self._zi = signal.sosfilt(self._sos, x, axis=1, zi=self._zi)
        keep = np.arange((-self._phase) % self._factor, x.shape[1], self._factor)
        self._phase = (self._phase + x.shape[1]) % self._factor
        return y[:, keep], ts[keep]

    def read(self) -> Chunk:
        n_ch = len(self.info.ch_names)
        if self.closed:
            return Chunk(np.zeros((n_ch, 0), np.float32), np.zeros(0), {})
        data = self.shim.get_board_data()
        if data.shape[1] == 0:
            return Chunk(np.zeros((n_ch, 0), np.float32), np.zeros(0), {})
        x, ts = data[self._rows].astype(np.float64), data[self._ts_row].astype(np.float64)
        if self._factor > 1:
            x, ts = self._decimate(x, ts)
        if self._offset is None and ts.size:
            now = self.clock.now() if self.clock is not None else 0.0
            self._offset = now - ts[-1]
        return Chunk(x.astype(np.float32), ts + (self._offset or 0.0), {})

    def _release(self) -> None:
        try:
            if self.shim.is_prepared():
                try:
                    self.shim.stop_stream()
                except Exception:
                    pass
                self.shim.release_session()
        except Exception:
            pass

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._release()
