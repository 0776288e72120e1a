"""A private PulseAudio server with a null sink: the live voice path heard through a real
sound server on a machine without a microphone (the tests, benchmarks/bench_voice_live.py).

What is played into the sink (`play` a file with paplay, `player()` a pacat pipe for clips
at known times) comes back out of the sink's monitor source, which is the server's default
input. PortAudio reaches it through ALSA's pulse plugin (Debian libasound2-plugins): set
`env` (PULSE_SERVER, PULSE_SOURCE) before PortAudio starts in a process. The server runs as
the calling user with its own runtime folder (root too: no --system, no D-Bus, no cookie).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice._audio import SAMPLE_RATE

SINK = "brave_sink"


class SoundServer:
    """`with SoundServer(folder) as server:` a running PulseAudio with the null sink SINK."""

    def __init__(self, folder: str | os.PathLike, sink: str = SINK):
        self.folder = Path(folder)
        self.sink = sink
        self.socket = self.folder / "native"
        self.process: subprocess.Popen | None = None
        self.log_path = self.folder / "pulseaudio.log"

    @property
    def env(self) -> dict:
        """What a client needs in its environment to use this server and hear the sink."""
        return {"PULSE_SERVER": f"unix:{self.socket}", "PULSE_SOURCE": f"{self.sink}.monitor",
                "PULSE_SINK": self.sink, "XDG_RUNTIME_DIR": str(self.folder / "run"),
                "HOME": str(self.folder / "home")}

    def _client_env(self) -> dict:
        return {**os.environ, **self.env}

    def start(self, timeout_s: float = 15.0) -> "SoundServer":
        exe = shutil.which("pulseaudio")
        if exe is None:
            raise BraveError("pulseaudio is not installed (apt-get install pulseaudio pulseaudio-utils).")
        for sub in ("run", "home"):
            (self.folder / sub).mkdir(parents=True, exist_ok=True, mode=0o700)
        script = self.folder / "server.pa"
        script.write_text(
            f"load-module module-native-protocol-unix socket={self.socket} auth-anonymous=1\n"
            f"load-module module-null-sink sink_name={self.sink} "
            f"sink_properties=device.description={self.sink}\n"
            f"set-default-sink {self.sink}\nset-default-source {self.sink}.monitor\n")
        with open(self.log_path, "ab") as log:
            self.process = subprocess.Popen(
                [exe, "--daemonize=no", "--exit-idle-time=-1", "--use-pid-file=no", "--disallow-exit",
                 "--log-target=stderr", "-n", "-F", str(script)],
                stdout=log, stderr=log, env=self._client_env(), start_new_session=True)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                break
            if self.pactl("info", check=False).returncode == 0:
                return self
            time.sleep(0.1)
        self.stop()
        tail = self.log_path.read_text(errors="replace").strip().splitlines()[-3:]
        raise BraveError(f"PulseAudio did not start ({' / '.join(tail) or 'no output'}).")

    def pactl(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        result = subprocess.run(["pactl", *args], capture_output=True, text=True, env=self._client_env(),
                                timeout=10)
        if check and result.returncode != 0:
            raise BraveError(f"pactl {' '.join(args)} failed: {result.stderr.strip()}.")
        return result

    def play(self, path: str | os.PathLike) -> None:
        """Play a sound file into the sink, to its end."""
        subprocess.run(["paplay", f"--device={self.sink}", str(path)], check=True, env=self._client_env(),
                       timeout=30)

    def player(self) -> "Player":
        return Player(self)

    def unload_sink(self) -> None:
        """The device goes away: the null sink and its monitor source are removed."""
        for line in self.pactl("list", "short", "modules").stdout.splitlines():
            index, name = line.split("\t")[:2]
            if name == "module-null-sink":
                self.pactl("unload-module", index)

    def stop(self) -> None:
        """Kill the server (as a crash would)."""
        if self.process is not None and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(10)
        self.process = None

    def __enter__(self) -> "SoundServer":
        return self.start() if self.process is None else self

    def __exit__(self, *exc) -> None:
        self.stop()


class Player:
    """A pacat pipe into the sink, kept open: `play(samples)` starts a clip at once, so the time
    it was handed to the server is known (the spawning of a paplay per clip is not in it)."""

    def __init__(self, server: SoundServer):
        self.process = subprocess.Popen(
            ["pacat", "--playback", f"--device={server.sink}", "--raw", "--format=s16le",
             f"--rate={SAMPLE_RATE}", "--channels=1", "--latency-msec=20"],
            stdin=subprocess.PIPE, env=server._client_env())

    def play(self, samples: np.ndarray) -> None:
        self.process.stdin.write(np.asarray(samples, "<i2").tobytes())
        self.process.stdin.flush()

    def close(self) -> None:
        if self.process.stdin:
            self.process.stdin.close()
        try:
            self.process.wait(5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(5)
