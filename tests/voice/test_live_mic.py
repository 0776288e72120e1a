"""The live microphone path through a real sound server: a private PulseAudio with a null sink.

Real clips are played into the sink; `brave listen --mic` and a `brave run` with
voice.input = "mic" hear them from its monitor source through PortAudio and ALSA's pulse
plugin. Skipped only when PulseAudio cannot start on the machine.
"""
import json
import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from brave_sim.errors import BraveError
from tests.helpers.soundserver import SoundServer

ROOT = Path(__file__).resolve().parents[2]
WORDS = ("yes", "stop", "no")


def _server(folder: Path) -> SoundServer:
    try:
        return SoundServer(folder).start()
    except BraveError as exc:
        pytest.skip(f"the sound server cannot start on this machine: {exc}")


@pytest.fixture(scope="module")
def sound_server(tmp_path_factory):
    server = _server(tmp_path_factory.mktemp("pulse"))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def clips(heldout_clips):
    """One held-out clip per word that the default back-end gets right offline, cut by the
    endpointer from the clip between silences as the live path cuts it."""
    import numpy as np

    from brave_sim.clock import SimClock
    from brave_sim.voice import CommandRecognizer
    from brave_sim.voice._audio import SAMPLE_RATE, read_wav
    from brave_sim.voice.listener import Endpointer, VoiceListener

    recognizer = CommandRecognizer()

    def heard(path):
        silence = np.zeros(SAMPLE_RATE, np.int16)
        audio = np.concatenate([silence, read_wav(path), silence])
        endpointer, listener = Endpointer(recognizer.vad), VoiceListener(recognizer, SimClock())
        for i in range(0, len(audio), 1024):
            for utterance in endpointer.feed(audio[i:i + 1024], (i + 1024) / SAMPLE_RATE):
                listener.hear(utterance)
        return [word for _, word, _, _ in listener.log]

    chosen = {}
    for word in WORDS:
        for path in heldout_clips(word, 10):
            if heard(path) == [word] and recognizer.recognize(read_wav(path)) is not None:
                chosen[word] = path
                break
        assert word in chosen, f"the default back-end gets none of 10 held-out {word!r} clips right"
    return chosen


class _Brave:
    """`brave ARGS` in a subprocess on the server's environment, its output read line by line."""

    def __init__(self, server: SoundServer | None, *args, env: dict | None = None):
        full_env = {**os.environ, "PYTHONPATH": str(ROOT), **(server.env if server else {}), **(env or {})}
        self.process = subprocess.Popen([sys.executable, "-m", "brave_sim.cli", *args], cwd=ROOT,
                                        env=full_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)
        self.lines: list[str] = []
        self._new: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))
            self._new.put(line)

    def wait_for(self, text: str, timeout: float = 180.0, start: int = 0) -> int:
        """The index of the first line from `start` on that holds `text`, once printed."""
        deadline = time.monotonic() + timeout
        while True:
            found = [i for i, line in enumerate(self.lines[start:], start) if text in line]
            if found:
                return found[0]
            if self.process.poll() is not None and self._new.empty():
                raise AssertionError(f"brave ended before printing {text!r}: {self.process.stderr.read()}")
            try:
                self._new.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"brave printed no {text!r} in {timeout:.0f} s: {self.lines}") from None

    def finish(self, timeout: float = 180.0) -> tuple[int, str]:
        rc = self.process.wait(timeout)
        return rc, self.process.stderr.read()


def _wait_for_file_event(path: Path, name: str, process, timeout: float = 240.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        if path.exists():
            for line in path.read_text().splitlines():
                if line.strip() and json.loads(line).get("event") == name:
                    return json.loads(line)
        time.sleep(0.2)
    raise AssertionError(f"no {name!r} event in {path} (brave ended: {process.poll() is not None})")


def test_list_devices_shows_the_sound_server(sound_server):
    brave = _Brave(sound_server, "listen", "--list-devices")
    rc, err = brave.finish()
    assert rc == 0, err
    assert any("pulse" in line for line in brave.lines), brave.lines


def test_listen_hears_clips_played_into_the_sound_server(sound_server, clips):
    brave = _Brave(sound_server, "listen", "--mic", "--device", "pulse", "--seconds", "14")
    brave.wait_for("level")  # audio is coming in from the monitor source
    for word in WORDS:
        sound_server.play(clips[word])
        time.sleep(1.2)
    rc, err = brave.finish()
    assert rc == 0, err
    heard = [line.split()[3] for line in brave.lines if "-> " in line and "latency" in line]
    assert heard == list(WORDS), brave.lines


def test_unknown_device_is_one_sentence(sound_server):
    rc, err = _Brave(sound_server, "listen", "--mic", "--device", "no-such-device").finish()
    assert rc == 2
    assert err.strip().splitlines()[-1].startswith("brave: no input device is called 'no-such-device'")
    assert "Traceback" not in err


def test_no_device_is_one_sentence(tmp_path):
    """No sound server and no sound card: PortAudio lists no input at all."""
    env = {"PULSE_SERVER": f"unix:{tmp_path / 'nothing-here'}", "HOME": str(tmp_path)}
    listing = _Brave(None, "listen", "--list-devices", env=env)
    rc, err = listing.finish()
    if rc == 0:
        pytest.skip(f"this machine has an input device without a sound server: {listing.lines}")
    rc, err = _Brave(None, "listen", "--mic", "--seconds", "1", env=env).finish()
    assert rc == 2
    assert err.strip().splitlines()[-1].startswith("brave: no audio input device found")
    assert "Traceback" not in err


def test_device_gone_mid_run_holds_voice_and_the_loop_goes_on(tmp_path, clips):
    """A run on the live device; the sink (the device) is unloaded mid-run: the run finishes,
    no word is heard after the fault, decisions go on, and the fault is logged and counted."""
    server = _server(tmp_path / "pulse")
    scenario = tmp_path / "live.toml"
    scenario.write_text((ROOT / "scenarios" / "grasp_live_mic.toml").read_text()
                        .replace("timeout_s = 120.0", "timeout_s = 14.0")
                        .replace('# device = "pulse"', 'device = "pulse"'))
    out = tmp_path / "run"
    try:
        brave = _Brave(server, "run", str(scenario), "--out", str(out), "--quiet")
        _wait_for_file_event(out / "events.jsonl", "voice_level", brave.process)
        server.play(clips["yes"])  # heard while the device works
        time.sleep(1.0)
        server.unload_sink()
        fault = _wait_for_file_event(out / "events.jsonl", "voice_fault", brave.process)
        rc, err = brave.finish(timeout=240)
    finally:
        server.stop()
    assert rc in (0, 1), err  # 1: no grasp in 14 s, which is not what this test is about
    summary = json.loads((out / "summary.json").read_text())
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines() if line]
    assert summary["voice_faults"] >= 1 and summary["error"] is None
    assert [e["word"] for e in events if e["event"] == "voice"] == ["yes"]
    assert not [e for e in events if e["event"] == "voice" and e["t"] > fault["t"]]
    assert [e for e in events if e["event"] == "decision" and e["t"] > fault["t"] + 1.0]
    assert any(e["event"] == "voice_level" for e in events)


def test_listen_reopens_the_device_when_the_server_comes_back(tmp_path, clips):
    server = _server(tmp_path / "pulse")
    try:
        brave = _Brave(server, "listen", "--mic", "--device", "pulse", "--seconds", "30")
        brave.wait_for("level")
        server.stop()  # the sound server crashes
        brave.wait_for("input device lost")
        server.start()  # and is back, on the same socket
        back = brave.wait_for("input device back")
        brave.wait_for("level", start=back)
        server.play(clips["yes"])
        brave.wait_for("-> confirm", timeout=20, start=back)
        brave.process.terminate()
        brave.finish()
    finally:
        server.stop()


def test_mic_input_needs_the_speech_channel():
    from brave_sim.scenario import scenario_from_dict

    with pytest.raises(BraveError, match="'voice.input' belongs to voice kind = 'speech', not to kind = 'simulated'"):
        scenario_from_dict({"name": "x", "voice": {"kind": "simulated", "input": "mic"}}, "test")
    live = scenario_from_dict({"name": "x", "voice": {"kind": "speech", "input": "mic", "device": 3}}, "test")
    assert live.voice.device == 3


def test_record_returns_what_was_played(sound_server, clips):
    """microphone.record (e.g. for enrolment clips): 16 kHz int16 of the device, with the speech."""
    code = (
        "import subprocess, sys, threading, time\n"
        "import numpy as np\n"
        "from brave_sim.voice.microphone import level_db, record\n"
        "def play():\n"
        "    for _ in range(4):\n"
        "        subprocess.run(['paplay', sys.argv[1]]); time.sleep(0.3)\n"
        "threading.Thread(target=play, daemon=True).start()\n"
        "x = record(5.0, 'pulse')\n"
        "print(x.dtype, len(x), max(level_db(x[i:i + 1024]) for i in range(0, len(x), 1024)))\n")
    result = subprocess.run([sys.executable, "-c", code, str(clips["yes"])], cwd=ROOT, capture_output=True,
                            text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT), **sound_server.env})
    assert result.returncode == 0, result.stderr
    dtype, n, loudest = result.stdout.split()
    assert dtype == "int16" and int(n) == 5 * 16000
    assert float(loudest) > -40.0  # the clip's speech peaks near -10 dBFS; silence is -96


def test_mic_input_loads_the_scenario_profile(tmp_path, monkeypatch):
    """voice.input = "mic" with voice.profile: the live channel's recogniser gets the profile."""
    import numpy as np

    from brave_sim.loop import parts
    from brave_sim.clock import WallClock
    from brave_sim.scenario import scenario_from_dict
    from brave_sim.voice import live

    made = {}

    class Recorder:
        def __init__(self, clock, device=None, **kwargs):
            made.update(kwargs, device=device)

    monkeypatch.setattr(live, "LiveVoiceChannel", Recorder)
    scenario = scenario_from_dict({"name": "x", "base_dir": str(tmp_path),
                                   "voice": {"kind": "speech", "input": "mic", "profile": "ana"}}, "test")
    parts.make_voice(scenario, np.random.default_rng(0), WallClock())
    assert made.get("profile") == str(tmp_path / "ana")


def test_live_channel_hands_its_profile_to_the_recognizer(monkeypatch):
    from brave_sim.clock import WallClock
    from brave_sim.voice import live

    class Stop(Exception):
        pass

    def recognizer(backend, profile=None):
        raise Stop((backend, profile))

    monkeypatch.setattr(live, "CommandRecognizer", recognizer)
    with pytest.raises(Stop) as got:
        live.LiveVoiceChannel(WallClock(), profile="/p")
    assert got.value.args[0] == (live.DEFAULT_BACKEND, "/p")
