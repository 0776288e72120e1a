"""Hardware in the loop: the whole controller (`run_episode`, as `brave run` calls it) driving
the compiled firmware in simavr through SerialBackend, with the MuJoCo twin as a shadow.

`with_shadow` wraps the loop's own factory (which gives the serial back-end its shadow twin
too) to record every command and to choose what `read()` observes.
"""
import json
import threading
import time

import numpy as np
import pytest

from brave_sim.loop import episode
from brave_sim.backends import protocol as p
from brave_sim.backends.firmware_sim import FirmwareSim
from brave_sim.backends.mujoco_backend import MujocoBackend
from brave_sim.backends.serial_backend import SerialBackend
from brave_sim.cli import main
from brave_sim.clock import SimClock
from brave_sim.paths import SCENARIOS
from brave_sim.record import recorded_entities
from brave_sim.scenario import load_scenario

pytestmark = [pytest.mark.hardware, pytest.mark.slow]
SMOKE = SCENARIOS / "ci_smoke.toml"


@pytest.fixture
def with_shadow(monkeypatch):
    """The loop's serial back-end with a shadow twin of the same scene; records every command."""
    made, streams = [], {"sim": [], "serial": []}
    factory = episode.make_backend

    def make_backend(kind, scenario, seed, port=None, clock=None):
        if kind == "serial":
            twin = factory("sim", scenario, seed)
            backend = SerialBackend(port=port, clock=clock, shadow=twin, observe=made_observe[0])
        else:
            backend = factory(kind, scenario, seed, port, clock)
        made.append(backend)
        return backend

    made_observe = ["telemetry"]
    sim_command, serial_command = MujocoBackend.command, SerialBackend.command

    def record_sim(self, targets):
        if not any(getattr(b, "shadow", None) is self for b in made):
            streams["sim"].append(np.array(targets, float))
        return sim_command(self, targets)

    def record_serial(self, targets):
        streams["serial"].append(np.array(targets, float))
        return serial_command(self, targets)

    monkeypatch.setattr(episode, "make_backend", make_backend)
    monkeypatch.setattr(MujocoBackend, "command", record_sim)
    monkeypatch.setattr(SerialBackend, "command", record_serial)
    return made, streams, made_observe


def test_brave_run_grasps_on_the_simulated_board(mega, with_shadow, tmp_path):
    made, streams, _ = with_shadow
    scenario = tmp_path / "grasp.toml"
    scenario.write_text(SMOKE.read_text().replace("[task]\n", "[task]\nlinger_s = 0.5\n", 1))
    out = tmp_path / "run"
    code = main(["run", str(scenario), "--backend", "serial", "--port", mega.port, "--out", str(out),
                 "--seed", "1", "--rerun", "--quiet"])
    end = mega.sim_time
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0 and summary["backend"] == "serial" and summary["error"] is None
    assert summary["success"], summary["reason"]
    backend = made[-1]
    stats = backend.stats()
    assert stats["acks"] > 100 and stats["fw_crc_errors"] == 0 and stats["disconnects"] == 0
    # the last commanded angles, as the firmware clamps them, against the pins: the servos
    # reach them within a slew step and hold them until the watchdog trips 500 ms later
    final = np.clip(p.DEFAULT_MAPPING.to_tenths(streams["serial"][-1]),
                    [0, 200, 50, 50, 50, 50, 50], [1800, 1600, 1750, 1750, 1750, 1750, 1750])
    assert mega.wait_until(end + 0.45)
    frames = np.array([f.widths_us for f in mega.frames_since(end + 0.06) if f.t <= end + 0.45])
    assert len(frames) >= 10
    assert np.abs(np.median(frames, axis=0) - p.pulse_us(final)).max() <= 10.0
    assert np.abs(frames - p.pulse_us(final)).max() <= 10.0
    # the shadow twin drew the commanded arm in the recording
    entities = recorded_entities(out / "recording.rrd")
    assert {"/world/base", "/world/forearm", "/world/hand"} <= entities


def test_missing_port_exits_2_with_one_sentence(capsys):
    assert main(["run", str(SMOKE), "--backend", "serial", "--port", "/dev/brave-nowhere", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "does not exist" in err


def test_busy_port_exits_2_with_one_sentence(mega, capsys):
    holder = SerialBackend(mega.port)
    try:
        assert main(["run", str(SMOKE), "--backend", "serial", "--port", mega.port, "--quiet"]) == 2
    finally:
        holder.close()
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "is busy" in err


def test_line_faults_are_counted_in_summary_json(mega, monkeypatch, tmp_path):
    """Garbage, a corrupted frame and an out-of-range target during a run reach summary.json."""
    sent = [0]
    command = SerialBackend.command

    def faulty_command(self, targets):
        sent[0] += 1
        if sent[0] == 20:
            self._serial.write(b"\x01\x02\x03\x00" + bytes(range(1, 40)) + b"\x00")  # garbage
            bad = bytearray(p.set_targets(7, [900] * 7))
            bad[4] ^= 0x10
            self._serial.write(bytes(bad))                                       # a CRC error
            targets = np.array(targets, float)
            targets[1] = 2.0                                 # elbow beyond the firmware limit
        return command(self, targets)

    monkeypatch.setattr(SerialBackend, "command", faulty_command)
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=2.0)
    episode.run_episode(scenario, tmp_path, seed=2, backend="serial", port=mega.port)
    link = json.loads((tmp_path / "summary.json").read_text())["arm_link"]
    assert sent[0] > 20
    assert link["fw_framing_errors"] >= 2 and link["fw_crc_errors"] >= 1 and link["fw_out_of_range"] >= 1
    assert link["host_crc_errors"] == 0 and link["timeouts"] == 0 and link["acks"] >= sent[0] - 2


def test_unplugged_mid_run_the_loop_carries_on_and_reconnects(with_shadow, tmp_path, firmware_built):
    made, streams, _ = with_shadow
    link = tmp_path / "ttyBRAVE"
    board = FirmwareSim("uno", build=False, trace=False, link=link).start()
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=6.0)
    result = {}
    run = threading.Thread(target=lambda: result.update(
        summary=episode.run_episode(scenario, None, seed=1, backend="serial", port=str(link))))
    try:
        run.start()
        deadline = time.monotonic() + 60
        while not made and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.5)
        board.stop()                                  # pulled out
        time.sleep(1.0)
        board = FirmwareSim("uno", build=False, trace=False, link=link).start()   # plugged back
        run.join(timeout=120)
    finally:
        board.stop()
    assert not run.is_alive() and result["summary"]["error"] is None
    stats = made[-1].stats()
    assert stats["disconnects"] == 1 and stats["reconnects"] == 1 and stats["commands_skipped"] > 10
    assert stats["acks"] > 100


def test_sim_and_serial_backends_receive_the_same_target_stream(mega, with_shadow, monkeypatch):
    made, streams, observe = with_shadow
    init = SerialBackend.__init__

    def without_keepalive(self, *args, **kwargs):
        init(self, *args, **kwargs)
        # a keep-alive resends the last targets when wall time stalls (a loaded test machine,
        # while the run keeps simulated time): a frame the loop did not send, so not compared
        self.keepalive_s = float("inf")

    monkeypatch.setattr(SerialBackend, "__init__", without_keepalive)
    observe[0] = "shadow"                       # the user watches the twin: a deterministic path
    monkeypatch.setattr(episode, "WallClock", SimClock)  # and the run keeps simulated time
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=6.0)
    episode.run_episode(scenario, None, seed=3, backend="sim")
    episode.run_episode(scenario, None, seed=3, backend="serial", port=mega.port)
    sim, serial = np.array(streams["sim"]), np.array(streams["serial"])
    assert len(sim) == len(serial) > 500
    assert np.array_equal(sim, serial)
    assert np.ptp(serial, axis=0).max() > 0.1   # the arm really moved
    assert made[-1].stats()["acks"] >= len(serial) - 5
