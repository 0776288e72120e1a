"""A model of a Cyton (8 channels) on the far end of a pseudo-terminal, for BrainFlow's real
Cyton driver to talk to in tests: it answers `v` and the channel-settings and lead-off
commands, keeps each channel's gain, and streams 33-byte packets at 250 Hz (24-bit counts at
that gain) of white noise, plus, on the channel whose lead-off drive is on, the 31.25 Hz
voltage 6 nA makes across that electrode's impedance and the 2.2 kΩ series resistor.
Not the hardware: the ADS1299's real drive is a square-ish wave with a ±20 % current.
"""
import os
import pty
import threading
import time
import tty

import numpy as np

GAINS = (1, 2, 4, 6, 8, 12, 24)
KEYS = "12345678"


class CytonModel:
    def __init__(self, ohms, noise_uv: float = 5.0, seed: int = 0):
        self._master, slave = pty.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave
        self.ohms, self.noise_uv = list(ohms), noise_uv
        self.gain = [24] * len(KEYS)
        self.drive: set[int] = set()
        self.commands: list[str] = []
        self.streaming = False
        self._alive = True
        self._n = 0
        self._buf = b""
        self._rng = np.random.default_rng(seed)
        self._threads = [threading.Thread(target=f, daemon=True) for f in (self._listen, self._stream)]
        for t in self._threads:
            t.start()

    def close(self) -> None:
        self._alive = False
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def _reply(self, text: bytes) -> None:
        if not self.streaming:
            os.write(self._master, text)

    def _listen(self) -> None:
        while self._alive:
            try:
                self._buf += os.read(self._master, 64)
            except OSError:
                return
            while self._buf:
                head = self._buf[:1]
                if head in (b"x", b"z"):
                    end = self._buf.find(b"X" if head == b"x" else b"Z")
                    if end < 0:
                        break
                    cmd, self._buf = self._buf[:end + 1].decode(), self._buf[end + 1:]
                    self.commands.append(cmd)
                    k = KEYS.index(cmd[1])
                    if head == b"x":
                        self.gain[k] = GAINS[int(cmd[3])]
                    elif cmd[3] == "1":
                        self.drive.add(k)
                    else:
                        self.drive.discard(k)
                    self._reply(b"Success: set$$$")
                    continue
                self._buf = self._buf[1:]
                self.commands.append(head.decode())
                if head == b"v":
                    self._reply(b"OpenBCI V3 8-16 channel\nADS1299 Device ID: 0x3E\nFirmware: v3.1.2\n$$$")
                elif head == b"b":
                    self.streaming = True
                elif head == b"s":
                    self.streaming = False
                else:
                    self._reply(b"Success$$$")

    def _stream(self) -> None:
        t_next = time.monotonic()
        while self._alive:
            if not self.streaming:
                time.sleep(0.01)
                t_next = time.monotonic()
                continue
            packets = b""
            while t_next <= time.monotonic():
                packets += self._packet()
                t_next += 1 / 250
            if packets:
                try:
                    os.write(self._master, packets)
                except OSError:
                    return
            time.sleep(0.004)

    def _packet(self) -> bytes:
        t = self._n / 250.0
        out = bytearray([0xA0, self._n % 256])
        for k in range(len(KEYS)):
            uv = self._rng.normal(0, self.noise_uv)
            if k in self.drive:
                uv += 6e-9 * (self.ohms[k] + 2200.0) * 1e6 * np.sin(2 * np.pi * 31.25 * t)
            counts = int(round(uv * 1e-6 * self.gain[k] * (2 ** 23 - 1) / 4.5))
            out += (counts & 0xFFFFFF).to_bytes(3, "big")
        self._n += 1
        return bytes(out + bytes(6) + bytes([0xC0]))
