"""A Ray cluster on this machine, started the way users start one, for tests and benchmarks.

`ray start --head`, then `ray start --address=HEAD` for each further node, every node with its
own CPUs, ports and a private temp dir: the cluster neither joins nor is joined by any other Ray
on the machine (no /tmp/ray/ray_current_cluster is written), and `stop()` ends only its own
processes (`ray stop` would end every Ray process on the machine, other users' included).
Token authentication is on, with a token of its own (`auth_env`: what a driver needs to join):
left unset, a head enables it whenever ~/.ray/auth_token exists, and a joining node does not.
"""
from __future__ import annotations

import os
import random
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Worker ports each node may hand out (one per worker process, the driver's included).
WORKER_PORTS_PER_NODE = 24


def ray_binary(python: str | None = None) -> str:
    """The `ray` command beside `python` (default: this interpreter), as the venv installs it."""
    return str(Path(python or sys.executable).parent / "ray")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def free_port_range(count: int) -> int:
    """First port of `count` consecutive ports that are free now."""
    for _ in range(200):
        base = random.randrange(20000, 60000 - count)
        try:
            for port in range(base, base + count):
                with socket.socket() as s:
                    s.bind(("", port))
            return base
        except OSError:
            continue
    raise RuntimeError(f"no {count} consecutive free ports found")


class LocalCluster:
    """`nodes` Ray nodes of `cpus` CPUs each on this machine; use as a context manager."""

    def __init__(self, nodes: int = 2, cpus: int = 1, ray: str | None = None,
                 env: dict | None = None, token: str | None = None, timeout_s: float = 90.0):
        self.nodes, self.cpus, self.timeout_s = nodes, cpus, timeout_s
        self.ray = ray or ray_binary()
        self.env = dict(os.environ if env is None else env)
        self.env.pop("RAY_ADDRESS", None)
        self.env.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        # a driver process must have these before it imports ray (the token is read once)
        self.auth_env = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": token or secrets.token_hex(32)}
        self.env.update(self.auth_env)
        # short: Ray's unix socket paths under it must stay below 108 characters
        self.temp_dir = tempfile.mkdtemp(prefix="r", dir="/tmp")
        self.address = ""
        self._procs: list[subprocess.Popen] = []

    def __enter__(self) -> "LocalCluster":
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _node_args(self) -> list[str]:
        base = free_port_range(WORKER_PORTS_PER_NODE)
        return ["--block", "--temp-dir", self.temp_dir,
                "--num-cpus", str(self.cpus), "--num-gpus", "0",
                "--node-manager-port", str(free_port()), "--object-manager-port", str(free_port()),
                "--min-worker-port", str(base), "--max-worker-port", str(base + WORKER_PORTS_PER_NODE - 1),
                "--metrics-export-port", str(free_port()),
                "--dashboard-agent-listen-port", str(free_port()),
                "--dashboard-agent-grpc-port", str(free_port()),
                "--runtime-env-agent-port", str(free_port()),
                "--object-store-memory", str(100 * 1024 * 1024), "--disable-usage-stats"]

    def _launch(self, args: list[str], name: str) -> None:
        log = open(Path(self.temp_dir) / f"{name}.log", "w")
        proc = subprocess.Popen([self.ray, "start", *args], stdout=log, stderr=subprocess.STDOUT,
                                env=self.env, cwd=self.temp_dir, start_new_session=True)
        self._procs.append(proc)
        deadline = time.monotonic() + self.timeout_s
        while "Ray runtime started" not in self.log(name):
            if proc.poll() is not None:
                raise RuntimeError(f"`ray start` for {name} exited {proc.returncode}:\n{self.log(name)[-3000:]}"
                                   f"\nhead log:\n{self.log('head')[-3000:]}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"`ray start` for {name} not up in {self.timeout_s:.0f} s:\n"
                                   f"{self.log(name)[-3000:]}")
            time.sleep(0.2)

    def log(self, name: str) -> str:
        path = Path(self.temp_dir) / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def start(self) -> str:
        self._launch(["--head", "--port", str(free_port()), "--include-dashboard=false",
                      *self._node_args()], "head")
        # the address `ray start --head` prints for joining nodes, as users copy it
        self.address = (Path(self.temp_dir) / "ray_current_cluster").read_text().strip()
        for i in range(1, self.nodes):
            self._launch([f"--address={self.address}", *self._node_args()], f"node{i}")
        return self.address

    def stop(self) -> None:
        """SIGTERM each `ray start --block` (it stops its node's processes), then kill what is
        left of this cluster only: its process groups and any process naming its temp dir."""
        for proc in reversed(self._procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 20.0
        for proc in self._procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(proc.pid, signal.SIGKILL)  # the group is this node's alone (new session)
            except (ProcessLookupError, PermissionError):
                pass
            proc.wait()
        for pid in self.leftover_pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self._procs.clear()
        shutil.rmtree(self.temp_dir, ignore_errors=True)

    def leftover_pids(self) -> list[int]:
        """Processes still alive whose command line names this cluster's temp dir."""
        pids = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit() or int(entry.name) == os.getpid():
                continue
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if f"{self.temp_dir}/" in cmdline or f"{self.temp_dir} " in cmdline:
                pids.append(int(entry.name))
        return pids
