"""Ports for a Ray cluster on this machine, every one from one reserved block.

A cluster binds many ports by number (GCS, each node's node and object managers, metrics,
dashboard agent, runtime-env agent, client server, one per worker). They all come from one
block of consecutive ports outside the kernel's ephemeral range, so no port the OS hands out
on its own (an outgoing connection, Ray's included, or a `bind(0)`) can ever be one of them.
Each port is bind-tested just before it is handed out; a busy one is skipped, and none is handed
out twice. A block is held against every other allocator on the machine: in this process by a
table, in other processes by an flock on one file per chunk of the block (released when the
holder ends, however it ends).
"""
from __future__ import annotations

import fcntl
import os
import random
import socket
import tempfile
import threading
from pathlib import Path

#: Blocks start on multiples of CHUNK and cover whole chunks (one lock file each).
CHUNK = 32
#: Ports below this are left to services that expect their usual numbers (Redis, Ray defaults).
LOW = 20000
HIGH = 65535
EPHEMERAL_FILE = "/proc/sys/net/ipv4/ip_local_port_range"
#: Linux's default ephemeral range, used when EPHEMERAL_FILE cannot be read.
EPHEMERAL_DEFAULT = (32768, 60999)


class NoFreePorts(RuntimeError):
    """No block could be reserved, or a block has no free port left."""


def ephemeral_range(path: str = EPHEMERAL_FILE) -> tuple[int, int]:
    """The kernel's ephemeral port range (first, last), or Linux's default if it cannot be read."""
    try:
        first, last = (int(x) for x in Path(path).read_text().split())
    except (OSError, ValueError):
        return EPHEMERAL_DEFAULT
    return first, last


def port_is_free(port: int) -> bool:
    """Whether a TCP socket can bind `port` on every interface now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("", port))
        except OSError:
            return False
    return True


class PortAllocator:
    """A block of `size` ports (rounded up to whole chunks) in `low`..`high`, outside the
    ephemeral range, reserved on construction; `take` hands its free ports out in order.
    `release` (or leaving the `with` block) gives the block back."""

    _held: set[int] = set()        # chunk starts held by allocators of this process
    _table_lock = threading.Lock()

    def __init__(self, size: int, *, low: int = LOW, high: int = HIGH,
                 ephemeral: tuple[int, int] | None = None, lock_dir: str | os.PathLike | None = None,
                 rng: random.Random | None = None):
        if size < 1:
            raise ValueError(f"size must be at least 1, not {size}")
        self.chunks = -(-size // CHUNK)
        self.ephemeral = ephemeral or ephemeral_range()
        self.lock_dir = Path(lock_dir or Path(tempfile.gettempdir()) / "brave-sim-ports")
        self.lock_dir.mkdir(parents=True, exist_ok=True)
        self.skipped: list[int] = []    # ports of the block found busy
        self._fds: list[int] = []
        self._starts: list[int] = []
        candidates = self._candidates(low, high)
        (rng or random.Random()).shuffle(candidates)
        for start in candidates:
            if self._reserve(start):
                break
        else:
            raise NoFreePorts(
                f"no free block of {self.chunks * CHUNK} ports in {low}-{high} outside the "
                f"ephemeral range {self.ephemeral[0]}-{self.ephemeral[1]}: all are held by other "
                "clusters on this machine or too small")
        self.first = self._starts[0]
        self.last = self.first + self.chunks * CHUNK - 1
        self._next = self.first

    def _candidates(self, low: int, high: int) -> list[int]:
        """First ports of every chunk-aligned block inside [low, high] that misses the
        ephemeral range (port 0 and the privileged ports never)."""
        span = self.chunks * CHUNK
        e_first, e_last = self.ephemeral
        out = []
        for start in range(-(-max(low, 1024) // CHUNK) * CHUNK, high - span + 2, CHUNK):
            end = start + span - 1
            if end <= high and (end < e_first or start > e_last):
                out.append(start)
        return out

    def _reserve(self, start: int) -> bool:
        starts = [start + k * CHUNK for k in range(self.chunks)]
        with self._table_lock:
            if any(s in self._held for s in starts):
                return False
            fds = []
            for s in starts:
                fd = os.open(self.lock_dir / f"{s}.lock", os.O_RDWR | os.O_CREAT, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    for held in fds:
                        os.close(held)       # closing drops the lock
                    return False
                fds.append(fd)
            self._held.update(starts)
            self._fds, self._starts = fds, starts
        return True

    def take(self, count: int = 1) -> list[int]:
        """The next `count` ports of the block that bind now (busy ones skipped, in `skipped`)."""
        if not self._fds:
            raise NoFreePorts("this port block was released")
        ports = []
        while len(ports) < count:
            if self._next > self.last:
                raise NoFreePorts(f"the port block {self.first}-{self.last} has no free port left "
                                  f"({len(self.skipped)} busy); reserve a larger one")
            port, self._next = self._next, self._next + 1
            (ports if port_is_free(port) else self.skipped).append(port)
        return ports

    def port(self) -> int:
        """The next free port of the block."""
        return self.take(1)[0]

    def release(self) -> None:
        """Give the block back (idempotent)."""
        with self._table_lock:
            for fd in self._fds:
                os.close(fd)
            self._held.difference_update(self._starts)
            self._fds, self._starts = [], []

    def __enter__(self) -> "PortAllocator":
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self):
        try:
            self.release()
        except Exception:
            pass
