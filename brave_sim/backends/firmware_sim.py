"""The simulated board: the compiled firmware running in simavr, its UART0 on a pty.

`FirmwareSim` starts `firmware/build/sim/brave_simavr` (built by `make -C firmware`), learns
the pty's /dev/pts/N from its first line and, with `trace=True`, reads its event lines (times
in simulated nanoseconds): servo pulse widths every 20 ms frame, each servo's pulse-width
change (`pulse_changes`, with `wall_zero` to put it on the host's clock), status-LED edges, and
the arrival of each frame delimiter. The harness writes them to a file that is read only when asked
(no reader thread in this process competing with a serial round trip for the GIL and the CPU).
Tests and benchmarks measure the firmware with it; `brave firmware sim` hands its pty to anyone.
"""
from __future__ import annotations

import collections
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.paths import REPO_ROOT

FIRMWARE_DIR = REPO_ROOT / "firmware"
BUILD_DIR = FIRMWARE_DIR / "build"
HARNESS = BUILD_DIR / "sim" / "brave_simavr"
BOARDS = ("mega", "uno")


def elf_path(board: str) -> Path:
    return BUILD_DIR / board / "brave_arm.elf"


def build_firmware(quiet: bool = True) -> None:
    """`make -C firmware`: both boards, the host tests, the simavr harness (incremental)."""
    if shutil.which("make") is None or shutil.which("avr-gcc") is None:
        raise BraveError("The firmware needs make and gcc-avr (apt-get install --no-install-recommends "
                         "gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev libsimavrparts1).")
    result = subprocess.run(["make", "-C", str(FIRMWARE_DIR)], capture_output=quiet, text=True)
    if result.returncode != 0:
        tail = (result.stderr or "").strip().splitlines()[-1:] if quiet else []
        raise BraveError(f"Building the firmware failed ({' '.join(tail) or 'see make output'}).")


def _build_is_stale(board: str) -> bool:
    """The ELF or the harness is missing or older than a source it is built from (a board built
    before a protocol change would refuse the host's handshake)."""
    built = [elf_path(board), HARNESS]
    if not all(path.exists() for path in built):
        return True
    sources = [FIRMWARE_DIR / "Makefile"] + [
        path for folder in ("core", "brave_arm", "libraries", "sim")
        for path in (FIRMWARE_DIR / folder).rglob("*") if path.is_file()]
    newest = max((path.stat().st_mtime for path in sources), default=0.0)
    return newest > min(path.stat().st_mtime for path in built)


@dataclass(frozen=True)
class PulseChange:
    """Servo `servo`'s pulse width changed to `width_us`, as the firmware set its Timer1 compare
    (exact: the pin's edges jitter by microseconds); `t` (simulated s) is when the pin first
    differs from the old pulse; `wall` is the host's time.monotonic() when the simulator ran it
    (the board's own time for it is `wall_zero + t`)."""

    t: float
    wall: float
    servo: int
    width_us: float


@dataclass(frozen=True)
class PulseFrame:
    """One 20 ms servo frame: when it ended (simulated s) and each servo's pulse (us)."""

    t: float
    widths_us: tuple[float, ...]


class FirmwareSim:
    """The firmware of one board in simavr; a context manager. Real time unless `fast`."""

    def __init__(self, board: str = "mega", fast: bool = False, link: str | os.PathLike | None = None,
                 trace: bool = True, build: bool = True, history: int = 20000,
                 eeprom: str | os.PathLike | None = None, rt_priority: bool = False):
        if board not in BOARDS:
            raise BraveError(f"Unknown board {board!r}: choose one of {', '.join(BOARDS)}.")
        self.board, self.fast, self.trace = board, fast, trace
        self.link = str(link) if link else None
        self.eeprom = str(eeprom) if eeprom else None   # kept across runs, like a real board's
        self.build = build              # False: still (re)builds a missing or stale build
        # SCHED_FIFO for the harness (root or CAP_SYS_NICE; otherwise it says so and runs
        # normally): a real board has a CPU of its own, the simulated one shares a busy host's
        self.rt_priority = rt_priority
        self.port: str | None = None
        self._frames: collections.deque[PulseFrame] = collections.deque(maxlen=history)
        self._led: list[tuple[float, int]] = []
        self._changes: collections.deque[PulseChange] = collections.deque(maxlen=history)
        self._wall_zero: float | None = None  # time.monotonic() at simulated time 0
        self._delimiters: collections.deque[float] = collections.deque(maxlen=history)  # host -> AVR
        self._replies: collections.deque[float] = collections.deque(maxlen=history)     # AVR -> host
        # the host's CLOCK_MONOTONIC (time.monotonic()) at those two events, to split a round trip
        self._delimiter_walls: collections.deque[float] = collections.deque(maxlen=history)
        self._reply_walls: collections.deque[float] = collections.deque(maxlen=history)
        self._sim_time = 0.0             # latest simulated time seen (s)
        self._wall_time = 0.0            # wall time at that point since start (s)
        self._proc: subprocess.Popen | None = None
        self._out = None                 # the harness's stdout: a file, read on demand
        self._out_path: str | None = None
        self._partial = b""
        self._lock = threading.Lock()

    # ------------------------------------------------------------ life cycle
    def start(self, timeout: float = 15.0) -> "FirmwareSim":
        if self.build or _build_is_stale(self.board):
            build_firmware()
        cmd = [str(HARNESS), str(elf_path(self.board)), "--board", self.board]
        if self.fast:
            cmd.append("--fast")
        if self.trace:
            cmd.append("--trace")
        if self.link:
            cmd += ["--link", self.link]
        if self.eeprom:
            cmd += ["--eeprom", self.eeprom]
        if self.rt_priority:
            cmd.append("--rt-priority")
        fd, self._out_path = tempfile.mkstemp(prefix=f"brave-sim-{self.board}-", suffix=".trace")
        with os.fdopen(fd, "wb") as sink:
            self._proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.DEVNULL)
        self._out = open(self._out_path, "rb")
        deadline = time.monotonic() + timeout
        line = b""
        while time.monotonic() < deadline:
            self._partial += self._out.read()
            if b"\n" in self._partial or self._proc.poll() is not None:
                break
            time.sleep(0.005)
        line, _, self._partial = self._partial.partition(b"\n")
        line = line.decode(errors="replace").strip()
        if not line.startswith("/dev/"):
            self.stop()
            raise BraveError(f"The simulated {self.board} board did not start (got {line!r}).")
        self.port = line
        return self

    def stop(self) -> None:
        """SIGTERM the harness (it ends at once with _exit), SIGKILL if it must."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=3)
        self._refresh()
        out, self._out = self._out, None
        if out is not None:
            out.close()
        if self._out_path:
            try:
                os.unlink(self._out_path)
            except OSError:
                pass
            self._out_path = None

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def __enter__(self):
        return self.start() if self._proc is None else self

    def __exit__(self, *exc):
        self.stop()

    # ------------------------------------------------------------ events
    def _refresh(self) -> None:
        """Parse whatever trace lines the harness has written since the last call."""
        with self._lock:
            if self._out is None:
                return
            data = self._out.read()
            if not data:
                return
            data = self._partial + data
            cut = data.rfind(b"\n") + 1
            self._partial = data[cut:]
            for line in data[:cut].decode(errors="replace").splitlines():
                self._parse(line.split())

    def _parse(self, parts: list[str]) -> None:
        if len(parts) < 2:
            return
        try:
            kind, t = parts[0], int(parts[1]) * 1e-9
            self._sim_time = max(self._sim_time, t)
            if kind == "W":
                self._frames.append(PulseFrame(t, tuple(int(w) / 1000.0 for w in parts[2:])))
            elif kind == "R":
                self._delimiters.append(t)
                self._delimiter_walls.append(int(parts[2]) * 1e-9 if len(parts) > 2 else float("nan"))
            elif kind == "T":
                self._replies.append(t)
                self._reply_walls.append(int(parts[2]) * 1e-9 if len(parts) > 2 else float("nan"))
            elif kind == "P":
                self._changes.append(PulseChange(t, int(parts[2]) * 1e-9, int(parts[3]), int(parts[4]) / 1000.0))
            elif kind == "Z":
                self._wall_zero = int(parts[2]) * 1e-9
            elif kind == "L":
                self._led.append((t, int(parts[2])))
            elif kind == "S":
                self._wall_time = int(parts[2]) * 1e-9
        except (ValueError, IndexError):
            return

    # the trace, read up to now
    @property
    def sim_time(self) -> float:
        """Latest simulated time the trace has reached (s)."""
        self._refresh()
        return self._sim_time

    @property
    def wall_time(self) -> float:
        self._refresh()
        return self._wall_time

    @property
    def frames(self) -> collections.deque:
        self._refresh()
        return self._frames

    @property
    def delimiters(self) -> collections.deque:
        """Simulated times at which a frame delimiter from the host reached the AVR's UART."""
        self._refresh()
        return self._delimiters

    @property
    def replies(self) -> collections.deque:
        """Simulated times at which the AVR's UART sent a frame delimiter."""
        self._refresh()
        return self._replies

    @property
    def pulse_changes(self) -> collections.deque:
        """Every servo pulse-width change (PulseChange) seen so far, the first pulse of each
        servo included."""
        self._refresh()
        return self._changes

    @property
    def wall_zero(self) -> float | None:
        """The host's time.monotonic() at simulated time 0: in real time the board's simulated t
        happens at wall_zero + t (None before the trace says)."""
        self._refresh()
        return self._wall_zero

    @property
    def led(self) -> list:
        self._refresh()
        return self._led

    def wait_until(self, sim_time: float, timeout: float = 30.0) -> bool:
        """Block until the simulation has reached `sim_time` (s); False on timeout."""
        deadline = time.monotonic() + timeout
        while self.sim_time < sim_time:
            if time.monotonic() >= deadline or not self.running:
                return False
            time.sleep(0.005)
        return True

    def settle(self, seconds: float, timeout: float = 30.0) -> bool:
        """Let `seconds` of simulated time pass from now."""
        return self.wait_until(self.sim_time + seconds, timeout)

    def frames_since(self, t: float) -> list[PulseFrame]:
        return [f for f in self.frames if f.t >= t]

    def latest_widths(self) -> tuple[float, ...] | None:
        frames = self.frames
        return frames[-1].widths_us if frames else None

    def firmware_round_trips(self, since: float = 0.0) -> list[float]:
        """Simulated seconds from each request's delimiter reaching the AVR to its reply's last
        byte leaving it: the board's side of the round trip, whatever the host's load."""
        requests = [t for t in self.delimiters if t >= since]
        replies = sorted(t for t in self.replies if t >= since)
        out, j = [], 0
        for t in requests:
            while j < len(replies) and replies[j] <= t:
                j += 1
            if j < len(replies):
                out.append(replies[j] - t)
        return out

    def uart_walls(self, since: float = 0.0) -> tuple[list[float], list[float]]:
        """Host wall times (time.monotonic()) at which each request's delimiter reached the AVR
        and each reply's left it, for the events from simulated time `since` on."""
        self._refresh()
        requests = [w for t, w in zip(self._delimiters, self._delimiter_walls) if t >= since]
        replies = [w for t, w in zip(self._replies, self._reply_walls) if t >= since]
        return requests, replies

    def last_delimiter(self) -> float | None:
        delimiters = self.delimiters
        return delimiters[-1] if delimiters else None

    def led_edges(self) -> list[tuple[float, int]]:
        return list(self.led)
