"""SerialBackend against the compiled firmware in simavr: the ArmBackend contract, faults."""
import time

import numpy as np
import pytest

from brave_sim.backends import protocol as p
from brave_sim.backends.firmware_sim import FirmwareSim, build_firmware
from brave_sim.backends.serial_backend import SerialBackend
from brave_sim.clock import WallClock
from brave_sim.errors import BraveError

pytestmark = pytest.mark.hardware


@pytest.fixture(scope="module")
def board():
    build_firmware()
    with FirmwareSim("uno", build=False) as sim:
        yield sim


def run_for(backend, sim, targets, seconds, period=0.02, deadline_s=60.0):
    """Command `targets` at 50 Hz for `seconds` of the firmware's simulated time: a busy host
    slows simavr below real time, which must make the test slower, not the servos late."""
    end, deadline = sim.sim_time + seconds, time.monotonic() + deadline_s
    while sim.sim_time < end and time.monotonic() < deadline:
        backend.command(targets)
        backend.advance(period)
        time.sleep(period)


def test_missing_port_is_one_sentence():
    with pytest.raises(BraveError, match=r"^Serial port /dev/brave-nowhere does not exist"):
        SerialBackend("/dev/brave-nowhere")


def test_busy_port_is_one_sentence(board):
    first = SerialBackend(board.port)
    try:
        with pytest.raises(BraveError, match="is busy"):
            SerialBackend(board.port)
    finally:
        first.close()


def test_no_firmware_answering_is_one_sentence(tmp_path):
    import os
    import pty
    master, slave = pty.openpty()
    try:
        with pytest.raises(BraveError, match="No BRAVE firmware answered"):
            SerialBackend(os.ttyname(slave), handshake_timeout=0.5)
    finally:
        os.close(master)
        os.close(slave)


def test_commands_radians_and_reads_them_back(board):
    with SerialBackend(board.port, clock=WallClock()) as arm:
        assert arm.name == "serial"
        targets = np.array([0.4, 0.6, 0.3, 0.5, 0.7, 0.9, 1.1])
        run_for(arm, board, targets, 0.7)
        state = arm.read()
        assert state.ok and state.flags["connected"] and not state.flags["moving"]
        np.testing.assert_allclose(state.positions, targets, atol=np.radians(0.1))
        assert state.positions.shape == state.velocities.shape == (7,)


def test_faults_are_counted_in_stats(board):
    # a reply window of 1 s, not the loop's 0.1 s: timeouts == 0 below means no reply was lost
    # to the garbage, not that a busy host always answered within 100 ms
    with SerialBackend(board.port, timeout=1.0) as arm:
        run_for(arm, board, np.zeros(7), 0.1)
        arm.command(np.array([np.nan, 0, 0, 0, 0, 0, 0]))                # kept at the last value
        arm.command(np.array([0.0, 2.0, 0, 0, 0, 0, 0]))                  # elbow past its limit
        arm._serial.write(b"\x01\x02\x03\x00" + bytes(range(1, 200)) + b"\x00")   # garbage
        bad = bytearray(p.set_targets(99, [900] * 7))
        bad[5] ^= 0xFF
        arm._serial.write(bytes(bad))
        time.sleep(0.05)
        run_for(arm, board, np.zeros(7), 0.1)
        stats = arm.stats()
        assert stats["non_finite_targets"] == 1
        assert stats["fw_out_of_range"] >= 1
        assert stats["fw_framing_errors"] >= 2 and stats["fw_crc_errors"] >= 1
        assert stats["acks"] >= 5 and stats["timeouts"] == 0
        assert stats["rtt_ms"]["p50"] > 0 and stats["board"] == "uno"


def test_a_late_reply_to_an_earlier_request_is_dropped(board):
    """Every reply echoes its request's seq: one left over from an earlier request is counted
    and skipped, never taken for the answer to the current one."""
    with SerialBackend(board.port) as arm:
        run_for(arm, board, np.zeros(7), 0.05)
        before = arm.stats()["stale_replies"]
        arm._serial.write(p.set_targets((arm._seq + 100) & 0xFF, [900] * 7))   # its TELEMETRY comes first
        assert arm.ping(b"after")
        assert arm.stats()["stale_replies"] == before + 1


def test_keepalive_prevents_the_watchdog(board):
    with SerialBackend(board.port, keepalive_s=0.1) as arm:
        arm.command(np.zeros(7))
        end = time.monotonic() + 1.0
        while time.monotonic() < end:          # the loop idles: only advance() is called
            arm.advance(0.05)
            time.sleep(0.05)
        assert not arm.read().flags["watchdog"]


def test_watchdog_is_reported_when_the_host_goes_quiet(board):
    with SerialBackend(board.port) as arm:
        arm.command(np.zeros(7))
        assert board.settle(0.7)
        arm.ping()
        status = arm.status()
        assert status.flags & p.FLAG_WATCHDOG
        arm.command(np.zeros(7))
        assert not arm.read().flags["watchdog"] and arm.read().ok


def test_unplug_and_replug(tmp_path):
    build_firmware()
    link = tmp_path / "ttyBRAVE"
    first = FirmwareSim("uno", build=False, trace=False, link=link).start()
    arm = SerialBackend(str(link), reconnect_interval=0.2)
    try:
        arm.command(np.zeros(7))
        assert arm.read().ok
        first.stop()                                   # the cable is pulled
        for _ in range(5):
            arm.command(np.zeros(7))                   # never raises
            arm.advance(0.02)
        state = arm.read()
        assert not arm.connected and not state.flags["connected"] and state.ok   # recorded, not a crash
        stats = arm.stats()
        assert stats["disconnects"] == 1 and stats["commands_skipped"] >= 4
        second = FirmwareSim("uno", build=False, trace=False, link=link).start()   # plugged back
        try:
            deadline = time.monotonic() + 10
            while not arm.connected and time.monotonic() < deadline:
                arm.command(np.zeros(7))
                time.sleep(0.05)
            arm.command(np.full(7, 0.2))
            assert arm.connected and arm.read().flags["connected"]
            assert arm.stats()["reconnects"] == 1
            assert [e["event"] for e in arm.events] == ["serial_disconnected", "serial_reconnected"]
        finally:
            second.stop()
    finally:
        arm.close()
        first.stop()
