"""The real arm over a serial port (an Arduino running firmware/, or the simulated board).

Speaks the BRAVE wire protocol (firmware/PROTOCOL.md): a version handshake, then one
SET_TARGETS per `command()` answered by a TELEMETRY acknowledgement. Model radians become
tenths of a servo degree through `protocol.JointMapping`. The firmware enforces limits, slew
and its own 500 ms watchdog; this side counts every fault for summary.json and survives the
cable being pulled: it stops commanding, records it, and reconnects when the port returns.

With `shadow=` (a MujocoBackend of the same scene) the twin receives every command too, so a
run on the real arm can show the commanded arm in 3D (`.physics`); `observe="shadow"` makes
`read()` report the twin's joints (hardware telemetry stays in `flags`), which makes a run on
the real arm follow the same deterministic path as on the twin for one seed.
"""
from __future__ import annotations

import os
import select
import time

import numpy as np
import serial

from brave_sim.backends import protocol as p
from brave_sim.backends.base import ArmBackend
from brave_sim.errors import BraveError
from brave_sim.interfaces import JOINTS, ArmState


class SerialBackend(ArmBackend):
    """ArmBackend on a serial port: `SerialBackend("/dev/ttyACM0")`."""

    name = "serial"

    def __init__(self, port: str, baud: int = 115200, timeout: float = 0.1, clock=None,
                 mapping: p.JointMapping = p.DEFAULT_MAPPING, handshake_timeout: float = 3.0,
                 reconnect_interval: float = 0.5, keepalive_s: float = 0.2,
                 shadow: ArmBackend | None = None, observe: str = "telemetry"):
        if observe not in ("telemetry", "shadow") or (observe == "shadow" and shadow is None):
            raise BraveError("observe must be 'telemetry', or 'shadow' together with a shadow twin.")
        self.shadow, self.observe = shadow, observe
        self.port, self.baud, self.timeout = port, int(baud), float(timeout)
        self.clock, self.mapping = clock, mapping
        self.handshake_timeout = float(handshake_timeout)
        self.reconnect_interval = float(reconnect_interval)
        self.keepalive_s = float(keepalive_s)
        self._serial: serial.Serial | None = None
        self._fd: int | None = None
        self.low_latency = False          # ASYNC_LOW_LATENCY granted by the port's driver
        self._reader = p.FrameReader()
        self._seq = 0
        self._resync = False
        self._last_targets: np.ndarray | None = None
        self._last_send = -1e9
        self._last_attempt = -1e9
        self._telemetry: p.Telemetry | None = None
        self._prev_positions: tuple[float, np.ndarray] | None = None
        self._velocities = np.zeros(len(JOINTS))
        self._rtts: list[float] = []
        self._fw_counter_base: tuple[int, int, int] | None = None
        self._fw_counters = [0, 0, 0]
        self.events: list[dict] = []
        self.version: p.Version | None = None
        self._counts = dict(frames_sent=0, acks=0, timeouts=0, nacks=0, stale_replies=0,
                            non_finite_targets=0, disconnects=0, reconnects=0,
                            commands_skipped=0, estops=0, watchdog_reports=0)
        if not os.path.exists(port):
            raise BraveError(f"Serial port {port} does not exist (is the board plugged in?).")
        try:
            self._open()
        except (OSError, serial.SerialException) as exc:
            if "lock" in str(exc).lower() or "busy" in str(exc).lower():
                raise BraveError(f"Serial port {port} is busy: another program has it open.") from None
            raise BraveError(f"Serial port {port} cannot be opened ({_reason(exc)}).") from None
        try:
            self.version = self._handshake()
        except (OSError, serial.SerialException) as exc:
            self._drop(exc)
            raise BraveError(f"Serial port {port} failed during the handshake ({_reason(exc)}).") from None
        if self.version is None:
            self._close_port()
            raise BraveError(f"No BRAVE firmware answered on {port} within {handshake_timeout:g} s.")
        self.status()                     # the pose the board is in, before the first command

    # ------------------------------------------------------------ port
    def _open(self) -> None:
        ser = serial.Serial()
        ser.port, ser.baudrate, ser.timeout = self.port, self.baud, self.timeout
        ser.write_timeout = 1.0
        ser.exclusive = True              # a second user of the port is "busy", not silent chaos
        ser.open()
        ser.reset_input_buffer()
        self.low_latency = _ask_low_latency(ser)
        self._serial = ser
        self._fd = getattr(ser, "fd", None)   # POSIX ports: read straight from the descriptor
        self._reader = p.FrameReader()
        self._resync = True

    def _close_port(self) -> None:
        ser, self._serial, self._fd = self._serial, None, None
        if ser is not None:
            try:
                ser.close()
            except (OSError, serial.SerialException):
                pass

    def _now(self) -> float:
        return self.clock.now() if self.clock is not None else time.monotonic()

    def _event(self, kind: str, **info) -> None:
        self.events.append(dict(t=round(self._now(), 4), event=kind, **info))

    def _drop(self, exc: Exception) -> None:
        if self._serial is not None:
            self._counts["disconnects"] += 1
            self._event("serial_disconnected", port=self.port, reason=_reason(exc))
        self._close_port()
        self._last_attempt = time.monotonic()

    @property
    def connected(self) -> bool:
        return self._serial is not None

    def _try_reconnect(self) -> bool:
        if time.monotonic() - self._last_attempt < self.reconnect_interval:
            return False
        self._last_attempt = time.monotonic()
        if not os.path.exists(self.port):
            return False
        try:
            self._open()
            version = self._handshake()
        except (OSError, serial.SerialException):
            self._close_port()
            return False
        if version is None:
            self._close_port()
            return False
        self.version = version
        self._fw_counter_base = None     # a re-plugged board counts from its own boot
        self._counts["reconnects"] += 1
        self._event("serial_reconnected", port=self.port, firmware=version.firmware, board=version.board)
        return True

    # ------------------------------------------------------------ request / reply
    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFF
        return self._seq

    def _request(self, frame: bytes, seq: int, timeout: float | None = None):
        """Send one frame, return the reply with the same seq (None on timeout)."""
        ser = self._serial
        if self._resync:                  # a lone delimiter flushes a half frame on the board
            frame = b"\x00" + frame
            self._resync = False
        t0 = time.perf_counter()
        self._write(ser, frame)
        self._counts["frames_sent"] += 1
        deadline = t0 + (self.timeout if timeout is None else timeout)
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                self._counts["timeouts"] += 1
                self._resync = True
                return None
            data = self._read_some(left)
            if not data:
                continue
            for fr in self._reader.feed(data):
                try:
                    reply = p.parse_reply(fr)
                except p.ProtocolError:
                    self._reader.framing_errors += 1
                    continue
                if reply.seq != seq:
                    self._counts["stale_replies"] += 1
                    continue
                self._rtts.append(time.perf_counter() - t0)
                if isinstance(reply, p.Nack):
                    self._counts["nacks"] += 1
                    self._event("firmware_nack", request=reply.request, reason=reply.reason)
                return reply

    def _write(self, ser, frame: bytes) -> None:
        """One os.write on the descriptor (a frame always fits a port's buffer); pyserial's write,
        which also waits for the port to be writable again, only for what did not fit."""
        if self._fd is not None:
            try:
                n = os.write(self._fd, frame)
            except BlockingIOError:
                n = 0
            frame = frame[n:]
            if not frame:
                return
        ser.write(frame)

    def _read_some(self, timeout: float) -> bytes:
        """Whatever the port holds within `timeout` s, in one select and one read (a reply comes
        in one burst). pyserial's read would reconfigure the port for every new timeout (two
        termios calls) and read in pieces; it is the fallback for ports without a descriptor."""
        if self._fd is None:
            ser = self._serial
            ser.timeout = timeout
            return ser.read(max(1, ser.in_waiting))
        ready, _, _ = select.select([self._fd], [], [], max(0.0, timeout))
        if not ready:
            return b""
        try:
            data = os.read(self._fd, 4096)
        except (BlockingIOError, InterruptedError):
            return b""
        if not data:                      # readable but empty: the other end is gone
            raise serial.SerialException("the port returned no data (device disconnected?)")
        return data

    def _handshake(self) -> p.Version | None:
        deadline = time.monotonic() + self.handshake_timeout
        while time.monotonic() < deadline:
            seq = self._next_seq()
            reply = self._request(p.hello(seq), seq, timeout=min(0.25, self.handshake_timeout))
            if isinstance(reply, p.Version):
                if reply.protocol != p.PROTOCOL_VERSION or reply.n_servos != len(JOINTS):
                    self._close_port()
                    raise BraveError(f"The firmware on {self.port} speaks protocol {reply.protocol} with "
                                     f"{reply.n_servos} servos; this host needs protocol "
                                     f"{p.PROTOCOL_VERSION} with {len(JOINTS)}.")
                return reply
            if isinstance(reply, p.Nack) and reply.code == 3:
                self._close_port()
                raise BraveError(f"The firmware on {self.port} refused protocol version {p.PROTOCOL_VERSION}.")
        return None

    def _take_telemetry(self, reply) -> None:
        if isinstance(reply, p.Telemetry):
            self._counts["acks"] += 1
        elif isinstance(reply, p.Status):   # same readings, whole counters: keep their low bytes
            reply = p.Telemetry(reply.seq, reply.flags, reply.applied, reply.crc_errors & 0xFF,
                                reply.framing_errors & 0xFF, reply.out_of_range & 0xFF)
        else:
            return
        raw = (reply.crc_errors, reply.framing_errors, reply.out_of_range)
        if self._fw_counter_base is None:
            self._fw_counter_base = raw
        for i, (now, base) in enumerate(zip(raw, self._fw_counter_base)):
            self._fw_counters[i] += (now - base) & 0xFF
        self._fw_counter_base = raw
        prev = self._telemetry
        if reply.flags & p.FLAG_WATCHDOG and not (prev and prev.flags & p.FLAG_WATCHDOG):
            self._counts["watchdog_reports"] += 1
            self._event("firmware_watchdog", flags=reply.flag_dict())
        positions = self.mapping.to_radians(reply.applied)
        t = self._now()
        if self._prev_positions is not None and t > self._prev_positions[0]:
            self._velocities = (positions - self._prev_positions[1]) / (t - self._prev_positions[0])
        self._prev_positions = (t, positions)
        self._telemetry = reply

    def _exchange(self, frame_of_seq) -> object | None:
        """One request on a live (or revived) link; a dead port is recorded, never raised."""
        if self._serial is None and not self._try_reconnect():
            self._counts["commands_skipped"] += 1
            return None
        seq = self._next_seq()
        try:
            reply = self._request(frame_of_seq(seq), seq)
        except (OSError, serial.SerialException) as exc:
            self._drop(exc)
            self._counts["commands_skipped"] += 1
            return None
        self._take_telemetry(reply)
        return reply

    # ------------------------------------------------------------ ArmBackend
    def command(self, targets: np.ndarray) -> None:
        targets = np.asarray(targets, dtype=float).reshape(len(JOINTS))
        if not np.all(np.isfinite(targets)):
            self._counts["non_finite_targets"] += 1
            if self._last_targets is None:
                return
            targets = np.where(np.isfinite(targets), targets, self._last_targets)
        self._last_targets = targets.copy()
        if self.shadow is not None:
            self.shadow.command(targets)
        tenths = self.mapping.to_tenths(targets)
        self._last_send = time.monotonic()
        self._exchange(lambda seq: p.set_targets(seq, tenths))

    def advance(self, dt: float) -> None:
        """Nothing to step on real hardware (the shadow twin steps); keeps the firmware's watchdog
        fed while the loop idles."""
        if self.shadow is not None:
            self.shadow.advance(dt)
        if self._last_targets is not None and time.monotonic() - self._last_send > self.keepalive_s:
            self.command(self._last_targets)

    def read(self) -> ArmState:
        tel = self._telemetry
        if tel is None:
            positions = np.full(len(JOINTS), np.nan)
            flags = {}
        else:
            positions = self.mapping.to_radians(tel.applied)
            flags = tel.flag_dict()
        flags.update(connected=self.connected, applied_tenths=list(tel.applied) if tel else None,
                     fw_crc_errors=self._fw_counters[0], fw_framing_errors=self._fw_counters[1],
                     fw_out_of_range=self._fw_counters[2])
        # Only an e-stop is a fault for the loop: a pulled cable or a watchdog trip is recorded
        # (flags, events, stats) and heals itself on the next command.
        ok = not (tel is not None and tel.flags & p.FLAG_ESTOP)
        velocities = self._velocities.copy()
        if self.observe == "shadow":
            twin = self.shadow.read()
            flags["hardware_positions"] = positions.tolist()
            positions, velocities = twin.positions, twin.velocities
        return ArmState(t=self._now(), positions=positions, velocities=velocities, ok=ok, flags=flags)

    @property
    def physics(self):
        """The shadow twin's physics (AttributeError without a shadow, so getattr(.., None) works)."""
        if self.shadow is None or not hasattr(self.shadow, "physics"):
            raise AttributeError("physics")
        return self.shadow.physics

    def pop_events(self) -> list[dict]:
        """Disconnects, reconnects, watchdog reports, NACKs since the last call (for events.jsonl)."""
        events, self.events = self.events, []
        return events

    def safe(self) -> None:
        """E-stop: the firmware freezes every servo where it is until `resume()`."""
        if self.shadow is not None:
            self.shadow.safe()
        self._counts["estops"] += 1
        self._event("estop_sent")
        self._until_acknowledged(p.estop)

    def resume(self) -> None:
        """Leave an e-stop (or a watchdog park) holding where the arm is."""
        self._until_acknowledged(p.resume)

    def _until_acknowledged(self, frame_of_seq, tries: int = 5) -> bool:
        """E-stop and resume matter too much to lose to one dropped frame: resend until acked."""
        for _ in range(tries):
            if isinstance(self._exchange(frame_of_seq), p.Telemetry):
                return True
        return False

    def status(self) -> p.Status | None:
        reply = self._exchange(p.status)
        return reply if isinstance(reply, p.Status) else None

    def read_calibration(self, servo: int) -> p.Calibration | None:
        reply = self._exchange(lambda seq: p.cal_read(seq, servo))
        return reply.calibration if isinstance(reply, p.CalibrationReply) else None

    def write_calibration(self, servo: int, cal: p.Calibration) -> bool:
        reply = self._exchange(lambda seq: p.cal_write(seq, servo, cal))
        return isinstance(reply, p.CalibrationReply) and reply.calibration == cal

    def ping(self, data: bytes = b"") -> bool:
        reply = self._exchange(lambda seq: p.ping(seq, data))
        return isinstance(reply, p.Pong) and reply.data == data

    def stats(self) -> dict:
        """Counters for summary.json: host-side faults, the firmware's own counters, round trips."""
        rtt = np.asarray(self._rtts) * 1e3
        out = dict(self._counts)
        out.update(host_crc_errors=self._reader.crc_errors, host_framing_errors=self._reader.framing_errors,
                   fw_crc_errors=self._fw_counters[0], fw_framing_errors=self._fw_counters[1],
                   fw_out_of_range=self._fw_counters[2], connected=self.connected,
                   firmware=self.version.firmware if self.version else None,
                   board=self.version.board if self.version else None,
                   rtt_ms={"p50": float(np.percentile(rtt, 50)) if rtt.size else None,
                           "p99": float(np.percentile(rtt, 99)) if rtt.size else None,
                           "n": int(rtt.size)})
        return out

    def close(self) -> None:
        self._close_port()
        if self.shadow is not None:
            self.shadow.close()


def _ask_low_latency(ser) -> bool:
    """ASYNC_LOW_LATENCY on a real serial port: an FTDI adapter then hands received bytes over
    after 1 ms instead of its default 16 ms latency timer. A pty (the simulated board) or a
    driver without it refuses, which changes nothing."""
    try:
        ser.set_low_latency_mode(True)
        return True
    except (AttributeError, ValueError, OSError, NotImplementedError):
        return False


def _reason(exc: Exception) -> str:
    text = str(exc).strip().rstrip(".") or type(exc).__name__
    return text.splitlines()[0]
