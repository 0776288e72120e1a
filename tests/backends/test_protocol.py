"""The wire protocol's host side: framing round trips, corruption, resynchronisation, messages."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from brave_sim.backends import protocol as p

bodies = st.binary(max_size=p.MAX_PAYLOAD - 4)


@given(st.binary(max_size=600))
def test_cobs_round_trip_and_no_zero(data):
    encoded = p.cobs_encode(data)
    assert 0 not in encoded
    assert len(encoded) <= len(data) + len(data) // 254 + 1
    assert p.cobs_decode(encoded) == data


@given(st.integers(0, 255), st.integers(0, 255), bodies)
def test_frame_round_trip(msg_type, seq, body):
    frame = p.encode_frame(msg_type, seq, body)
    assert frame.endswith(b"\x00") and 0 not in frame[:-1]
    assert p.decode_frame(frame[:-1]) == p.Frame(msg_type, seq, body)
    assert p.FrameReader().feed(frame) == [p.Frame(msg_type, seq, body)]


@settings(derandomize=True, max_examples=300)
@given(st.integers(0, 255), bodies, st.data())
def test_any_changed_byte_is_rejected(seq, body, data):
    frame = bytearray(p.encode_frame(p.SET_TARGETS, seq, body))[:-1]
    at = data.draw(st.integers(0, len(frame) - 1))
    value = data.draw(st.integers(1, 255).filter(lambda v: v != frame[at]))
    frame[at] = value
    with pytest.raises(p.ProtocolError):
        p.decode_frame(bytes(frame))


@settings(derandomize=True, max_examples=200)
@given(st.integers(0, 255), bodies, st.data())
def test_truncated_frame_is_rejected(seq, body, data):
    frame = p.encode_frame(p.SET_TARGETS, seq, body)[:-1]
    cut = data.draw(st.integers(0, len(frame) - 1))
    reader = p.FrameReader()
    assert reader.feed(frame[:cut] + b"\x00") == []
    assert reader.framing_errors + reader.crc_errors == (1 if cut else 0)


@settings(derandomize=True, max_examples=200)
@given(st.binary(max_size=300), st.integers(0, 255), bodies)
def test_resynchronises_after_garbage(garbage, seq, body):
    good = p.encode_frame(p.TELEMETRY, seq, body)
    reader = p.FrameReader()
    frames = reader.feed(garbage + b"\x00" + good)
    assert frames[-1] == p.Frame(p.TELEMETRY, seq, body)
    assert reader.feed(good) == [p.Frame(p.TELEMETRY, seq, body)]


def test_crc_is_ccitt_false():
    assert p.crc16(b"123456789") == 0x29B1


def test_garbage_is_counted():
    reader = p.FrameReader()
    assert reader.feed(b"\x05\x01\x00" + b"\xff" * 400 + b"\x00" + b"\x00\x00") == []
    assert reader.framing_errors == 2 and reader.crc_errors == 0
    bad = bytearray(p.encode_frame(p.PONG, 1, b"abc"))
    bad[3] ^= 0x40
    reader.feed(bytes(bad))
    assert reader.crc_errors == 1


@given(st.lists(st.integers(-3000, 3000), min_size=7, max_size=7))
def test_packed_angles_round_trip(values):
    packed = p.pack_u11(values)
    assert len(packed) == 10 and packed[-1] >> 5 == 0
    assert p.unpack_u11(packed, 7) == tuple(min(max(v, 0), 2047) for v in values)


def test_telemetry_is_twenty_bytes_on_the_wire():
    """Flags, seven 11-bit angles and three counters: 4 bytes less than seven i16s."""
    frame = p.encode_frame(p.TELEMETRY, 255, p.telemetry_body(0x7F, [1800] * 7, 255, 255, 255))
    assert len(frame) <= 20


@given(st.lists(st.integers(-32768, 32767), min_size=7, max_size=7), st.integers(0, 255))
def test_set_targets_layout(values, seq):
    """Protocol 3: seven 11-bit targets; in-range ones exact, below 0 as -1, above as 2046."""
    wire = p.set_targets(seq, values)
    assert len(wire) == 16
    frame = p.decode_frame(wire[:-1])
    assert frame.type == p.SET_TARGETS and frame.seq == seq
    assert list(p.parse_set_targets(frame.body)) == [-1 if v < 0 else min(v, 2046) for v in values]


@given(st.lists(st.integers(0, 1800), min_size=7, max_size=7))
def test_set_targets_carries_every_servo_angle_exactly(values):
    assert list(p.parse_set_targets(p.decode_frame(p.set_targets(1, values)[:-1]).body)) == values


def test_reply_parsing():
    body = p.telemetry_body(p.FLAG_LINKED | p.FLAG_CLAMPED, range(100, 107), 1, 2, 3)
    assert len(body) == p.TELEMETRY_BODY_LEN == 14
    tel = p.parse_reply(p.Frame(p.TELEMETRY, 9, body))
    assert tel == p.Telemetry(9, p.FLAG_LINKED | p.FLAG_CLAMPED, tuple(range(100, 107)), 1, 2, 3)
    assert tel.flag_dict()["clamped"] and not tel.flag_dict()["estop"]
    version = p.parse_reply(p.Frame(p.VERSION, 1, bytes([1, 1, 0, 2, 7])))
    assert version == p.Version(1, 1, "1.0", "mega", 7)
    assert p.parse_reply(p.Frame(p.NACK, 3, bytes([p.SET_TARGETS, 5]))).reason.startswith("not linked")
    with pytest.raises(p.ProtocolError):
        p.parse_reply(p.Frame(p.TELEMETRY, 1, b"short"))
    with pytest.raises(p.ProtocolError):
        p.parse_reply(p.Frame(0x55, 1, b""))


@given(st.lists(st.floats(-1.5, 1.5), min_size=7, max_size=7))
def test_mapping_round_trip(radians):
    tenths = p.DEFAULT_MAPPING.to_tenths(radians)
    back = p.DEFAULT_MAPPING.to_radians(tenths)
    gain = np.asarray(p.DEFAULT_MAPPING.gain)
    assert np.all(np.abs(back - radians) <= np.radians(0.05) / gain + 1e-12)


def test_mapping_and_pulses_follow_the_documented_convention():
    tenths = p.DEFAULT_MAPPING.to_tenths([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.radians(40)])
    assert tenths.tolist() == [900, 900, 100, 100, 100, 100, 700]
    assert p.pulse_us([0, 900, 1800, -5, 2500]).tolist() == [544.0, 1472.0, 2400.0, 544.0, 2400.0]
