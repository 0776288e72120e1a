"""The BRAVE wire protocol, host side: frames, messages and the radians <-> servo mapping.

`firmware/PROTOCOL.md` is the spec; `firmware/core/brave_proto.c` is the firmware side.
A frame is COBS(type, seq, body, CRC-16/CCITT-FALSE little-endian) followed by a 0x00
delimiter, so any byte value survives and a receiver resynchronises at the next zero.
"""
from __future__ import annotations

import binascii
import math
import struct
from dataclasses import dataclass, field

import numpy as np

from brave_sim.interfaces import JOINTS

PROTOCOL_VERSION = 3
N_SERVOS = len(JOINTS)
U11_BYTES = (11 * N_SERVOS + 7) // 8                   # seven 11-bit angles: 10 bytes
TELEMETRY_BODY_LEN = 1 + U11_BYTES + 3                  # flags, 7 packed angles, 3 counters
SET_TARGETS_BODY_LEN = U11_BYTES                        # protocol 3: 7 packed targets
TARGET_BELOW = 0x7FF      # a SET_TARGETS value below 0 (reads as -1: below every limit)
TARGET_WIRE_MAX = 2046    # larger targets go as this (beyond every limit all the same)
MAX_PAYLOAD = 64          # decoded type + seq + body + crc, either direction
MAX_RX_PAYLOAD = 24       # the firmware's receive limit
PING_MAX = 16

# host -> firmware
HELLO, PING, SET_TARGETS, ESTOP, RESUME, STATUS, CAL_READ, CAL_WRITE = (
    0x01, 0x02, 0x10, 0x11, 0x12, 0x13, 0x20, 0x21)
# firmware -> host
VERSION, PONG, TELEMETRY, STATUS_REPLY, CAL, NACK = 0x81, 0x82, 0x90, 0x91, 0xA0, 0xFF

NACK_CODES = {1: "unknown message", 2: "bad length", 3: "protocol version mismatch",
              4: "bad argument", 5: "not linked (no handshake yet)"}

FLAG_ESTOP, FLAG_WATCHDOG, FLAG_PARKED, FLAG_CLAMPED = 0x01, 0x02, 0x04, 0x08
FLAG_MOVING, FLAG_LINKED, FLAG_CAL_DEFAULT = 0x10, 0x20, 0x40
FLAG_NAMES = {FLAG_ESTOP: "estop", FLAG_WATCHDOG: "watchdog", FLAG_PARKED: "parked",
              FLAG_CLAMPED: "clamped", FLAG_MOVING: "moving", FLAG_LINKED: "linked",
              FLAG_CAL_DEFAULT: "cal_default"}
BOARDS = {0: "host", 1: "uno", 2: "mega"}

# servo pulse: 0..180 deg -> 544..2400 us (the Arduino Servo convention)
PULSE_MIN_US, PULSE_MAX_US, ANGLE_MAX_TENTHS = 544, 2400, 1800


class ProtocolError(ValueError):
    """A frame that cannot be accepted; `kind` is "framing" (garbage) or "crc"."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


# ---------------------------------------------------------------- framing
def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF), as avr-libc's _crc_xmodem_update from 0xFFFF."""
    return binascii.crc_hqx(bytes(data), 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing: the result holds no zero byte."""
    out = bytearray([0])
    code_at, code = 0, 1
    for byte in data:
        if byte == 0:
            out[code_at] = code
            code_at, code = len(out), 1
            out.append(0)
        else:
            out.append(byte)
            code += 1
            if code == 0xFF:
                out[code_at] = code
                code_at, code = len(out), 1
                out.append(0)
    out[code_at] = code
    return bytes(out)


def cobs_decode(block: bytes) -> bytes:
    """Inverse of cobs_encode; raises ProtocolError("framing") on a malformed block."""
    out = bytearray()
    i, n = 0, len(block)
    while i < n:
        code = block[i]
        i += 1
        if code == 0 or i + code - 1 > n:
            raise ProtocolError("framing", "malformed COBS block")
        chunk = block[i:i + code - 1]
        if 0 in chunk:
            raise ProtocolError("framing", "zero byte inside a COBS block")
        out += chunk
        i += code - 1
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


@dataclass(frozen=True)
class Frame:
    type: int
    seq: int
    body: bytes


def encode_frame(msg_type: int, seq: int, body: bytes = b"") -> bytes:
    """A whole frame, delimiter included."""
    raw = bytes([msg_type & 0xFF, seq & 0xFF]) + bytes(body)
    if len(raw) + 2 > MAX_PAYLOAD:
        raise ValueError(f"body of {len(body)} bytes is too long for one frame")
    raw += struct.pack("<H", crc16(raw))
    return cobs_encode(raw) + b"\x00"


def decode_frame(block: bytes) -> Frame:
    """Decode one block (the bytes between two delimiters, without them)."""
    raw = cobs_decode(block)
    if len(raw) < 4:
        raise ProtocolError("framing", f"frame of {len(raw)} bytes is too short")
    if len(raw) > MAX_PAYLOAD:
        raise ProtocolError("framing", f"frame of {len(raw)} bytes is too long")
    (want,) = struct.unpack_from("<H", raw, len(raw) - 2)
    if crc16(raw[:-2]) != want:
        raise ProtocolError("crc", "CRC mismatch")
    return Frame(raw[0], raw[1], raw[2:-2])


@dataclass
class FrameReader:
    """Splits a byte stream into frames; counts what it had to throw away."""

    max_block: int = 2 * MAX_PAYLOAD
    framing_errors: int = 0
    crc_errors: int = 0
    _buf: bytearray = field(default_factory=bytearray)
    _overflow: bool = False

    def feed(self, data: bytes) -> list[Frame]:
        frames = []
        for byte in data:
            if byte:
                if len(self._buf) < self.max_block:
                    self._buf.append(byte)
                else:
                    self._overflow = True
                continue
            block, overflow = bytes(self._buf), self._overflow
            self._buf.clear()
            self._overflow = False
            if not block and not overflow:
                continue                      # empty frame: a resynchronising delimiter
            if overflow:
                self.framing_errors += 1
                continue
            try:
                frames.append(decode_frame(block))
            except ProtocolError as exc:
                if exc.kind == "crc":
                    self.crc_errors += 1
                else:
                    self.framing_errors += 1
        return frames


# ---------------------------------------------------------------- messages
@dataclass(frozen=True)
class Calibration:
    """One servo's calibration, tenths of a servo degree (stored in the board's EEPROM)."""

    offset: int = 0
    min: int = 0
    max: int = ANGLE_MAX_TENTHS
    park: int = 900

    def pack(self) -> bytes:
        return struct.pack("<hhhh", self.offset, self.min, self.max, self.park)


@dataclass(frozen=True)
class Telemetry:
    """The acknowledgement of SET_TARGETS / ESTOP / RESUME."""

    seq: int
    flags: int
    applied: tuple[int, ...]      # tenths of a servo degree, JOINTS order
    crc_errors: int               # low byte of the firmware's counters (they wrap at 256)
    framing_errors: int
    out_of_range: int

    def flag_dict(self) -> dict[str, bool]:
        return {name: bool(self.flags & bit) for bit, name in FLAG_NAMES.items()}


@dataclass(frozen=True)
class Status:
    seq: int
    flags: int
    applied: tuple[int, ...]
    target: tuple[int, ...]
    crc_errors: int
    framing_errors: int
    out_of_range: int
    watchdog_trips: int
    frames_ok: int
    uptime_ms: int


@dataclass(frozen=True)
class Version:
    seq: int
    protocol: int
    firmware: str
    board: str
    n_servos: int


@dataclass(frozen=True)
class CalibrationReply:
    seq: int
    servo: int
    calibration: Calibration


@dataclass(frozen=True)
class Nack:
    seq: int
    request: int
    code: int

    @property
    def reason(self) -> str:
        return NACK_CODES.get(self.code, f"code {self.code}")


@dataclass(frozen=True)
class Pong:
    seq: int
    data: bytes


def hello(seq: int, version: int = PROTOCOL_VERSION) -> bytes:
    return encode_frame(HELLO, seq, bytes([version]))


def ping(seq: int, data: bytes = b"") -> bytes:
    return encode_frame(PING, seq, data)


def target_to_wire(tenths: int) -> int:
    """A target as SET_TARGETS carries it: 0..2046 as is, above as 2046, below 0 as TARGET_BELOW.
    The firmware clamps and counts each exactly as it would the value itself."""
    return TARGET_BELOW if tenths < 0 else min(int(tenths), TARGET_WIRE_MAX)


def target_from_wire(value: int) -> int:
    return -1 if value == TARGET_BELOW else value


def set_targets(seq: int, tenths) -> bytes:
    """SET_TARGETS, protocol 3: seven 11-bit targets in 10 bytes, 16 bytes on the wire."""
    values = [int(v) for v in tenths]
    if len(values) != N_SERVOS:
        raise ValueError(f"SET_TARGETS needs {N_SERVOS} values, got {len(values)}")
    return encode_frame(SET_TARGETS, seq, pack_u11([target_to_wire(v) for v in values]))


def parse_set_targets(body: bytes) -> tuple[int, ...]:
    """The targets of a SET_TARGETS body as the firmware reads them (tests, tools)."""
    if len(body) != SET_TARGETS_BODY_LEN:
        raise ProtocolError("framing", "SET_TARGETS body has a bad length")
    return tuple(target_from_wire(v) for v in unpack_u11(body, N_SERVOS))


def estop(seq: int) -> bytes:
    return encode_frame(ESTOP, seq)


def resume(seq: int) -> bytes:
    return encode_frame(RESUME, seq)


def status(seq: int) -> bytes:
    return encode_frame(STATUS, seq)


def cal_read(seq: int, servo: int) -> bytes:
    return encode_frame(CAL_READ, seq, bytes([servo]))


def cal_write(seq: int, servo: int, cal: Calibration) -> bytes:
    return encode_frame(CAL_WRITE, seq, bytes([servo]) + cal.pack())


def pack_u11(values) -> bytes:
    """Angles in 11 bits each (value i in bits 11i..11i+10 of a little-endian bit string),
    clamped to 0..2047: TELEMETRY's and SET_TARGETS' seven take 10 bytes instead of 14
    (brave_pack_u11 in C)."""
    acc = 0
    for i, v in enumerate(values):
        acc |= min(max(int(v), 0), 2047) << (11 * i)
    return acc.to_bytes((11 * len(values) + 7) // 8, "little")


def unpack_u11(data: bytes, n: int) -> tuple[int, ...]:
    acc = int.from_bytes(data, "little")
    return tuple((acc >> (11 * i)) & 0x7FF for i in range(n))


def telemetry_body(flags: int, applied, crc_errors: int, framing_errors: int, out_of_range: int) -> bytes:
    """A TELEMETRY body as the firmware builds it (tests, benchmarks)."""
    return bytes([flags]) + pack_u11(applied) + bytes([crc_errors & 0xFF, framing_errors & 0xFF,
                                                      out_of_range & 0xFF])


def parse_reply(frame: Frame):
    """Turn a firmware frame into its message object; ProtocolError("framing") if it is malformed."""
    b, seq = frame.body, frame.seq
    try:
        if frame.type == TELEMETRY:
            if len(b) != TELEMETRY_BODY_LEN:
                raise struct.error("TELEMETRY body")
            return Telemetry(seq, b[0], unpack_u11(b[1:11], N_SERVOS), b[11], b[12], b[13])
        if frame.type == STATUS_REPLY:
            v = struct.unpack("<B7h7h5HI", b)
            return Status(seq, v[0], tuple(v[1:8]), tuple(v[8:15]), *v[15:21])
        if frame.type == VERSION:
            proto, major, minor, board, n = struct.unpack("<5B", b)
            return Version(seq, proto, f"{major}.{minor}", BOARDS.get(board, str(board)), n)
        if frame.type == CAL:
            servo, *cal = struct.unpack("<B4h", b)
            return CalibrationReply(seq, servo, Calibration(*cal))
        if frame.type == NACK:
            request, code = struct.unpack("<2B", b)
            return Nack(seq, request, code)
        if frame.type == PONG:
            return Pong(seq, b)
    except struct.error as exc:
        raise ProtocolError("framing", f"reply 0x{frame.type:02x} has a bad length") from exc
    raise ProtocolError("framing", f"unknown reply type 0x{frame.type:02x}")


# ---------------------------------------------------------------- angles
@dataclass(frozen=True)
class JointMapping:
    """servo degrees = neutral_deg + gain * degrees(model radians), per joint (JOINTS order).

    Base: model 0 rad (straight ahead) is the servo's centre; the twin's +-1.57 rad of yaw span
    servo 0..180 deg. Elbow: model 0 rad (forearm level) is servo 90 deg; the twin's +-1.2 rad
    are servo 21..159 deg (firmware limits 20..160). Fingers (0 rad open, positive closing):
    a tendon linkage, servo 10 deg when open and 1.5 servo degrees per finger degree, so the
    twin's 0..1.9 rad are servo 10..173 deg (firmware limits 5..175).
    """

    neutral_deg: tuple[float, ...] = (90.0, 90.0, 10.0, 10.0, 10.0, 10.0, 10.0)
    gain: tuple[float, ...] = (1.0, 1.0, 1.5, 1.5, 1.5, 1.5, 1.5)

    def to_tenths(self, radians) -> np.ndarray:
        """Model radians -> integer tenths of a servo degree (not clamped: the firmware clamps)."""
        rad = np.asarray(radians, dtype=float)
        deg = np.asarray(self.neutral_deg) + np.asarray(self.gain) * np.degrees(rad)
        return np.clip(np.rint(deg * 10.0), -32768, 32767).astype(np.int64)

    def to_radians(self, tenths) -> np.ndarray:
        deg = np.asarray(tenths, dtype=float) / 10.0
        return np.radians((deg - np.asarray(self.neutral_deg)) / np.asarray(self.gain))


DEFAULT_MAPPING = JointMapping()


def pulse_us(tenths) -> np.ndarray:
    """The pulse width the firmware makes for a servo angle (tenths, clamped to 0..180 deg)."""
    t = np.clip(np.asarray(tenths, dtype=float), 0, ANGLE_MAX_TENTHS)
    half_us = 2 * PULSE_MIN_US + np.floor((t * 2 * (PULSE_MAX_US - PULSE_MIN_US) + 900) / 1800)
    return half_us / 2.0


def is_finite_targets(targets) -> bool:
    return all(math.isfinite(float(x)) for x in np.asarray(targets, dtype=float).ravel())
