"""A Ray cluster on this machine, started the way users start one, for tests and benchmarks.

`ray start --head`, then `ray start --address=HEAD` for each further node, every node with its
own CPUs, ports and a private temp dir: the cluster neither joins nor is joined by any other Ray
on the machine (no /tmp/ray/ray_current_cluster is written), and `stop()` ends only its own
processes (`ray stop` would end every Ray process on the machine, other users' included).
Every port the cluster binds by number comes from one block (tests.helpers.ports: outside the
kernel's ephemeral range, bind-tested, none twice); a `ray start` that still finds one taken is
tried again on a new block.
Token authentication is on, with a token of its own (`auth_env`: what a driver needs to join):
left unset, a head enables it whenever ~/.ray/auth_token exists, and a joining node does not.
"""
from __future__ import annotations

import importlib.util
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tests.helpers.ports import CHUNK, PortAllocator

#: The head's port options besides its node's (`LocalCluster.head_port_flags`).
HEAD_PORTS = ("--port", "--dashboard-port")
#: Worker ports each node may hand out (one per worker process, the driver's included).
WORKER_PORTS_PER_NODE = 24
#: Ports a node binds by number besides its workers' (node manager, object manager, metrics,
#: dashboard agent listen and gRPC, runtime-env agent).
NODE_PORTS = 6
#: How often `ray start` is tried, each time on a new port block, when Ray reports a port in use.
START_ATTEMPTS = 3
#: What Ray's start-up log says when a port it was given is taken.
PORT_CONFLICT = re.compile(r"used by other components|already in use|already occupied|"
                           r"failed to bind|address in use|EADDRINUSE", re.IGNORECASE)


class RayStartFailed(RuntimeError):
    """`ray start` exited or did not come up; `log` holds what it said."""

    def __init__(self, message: str, log: str):
        super().__init__(message)
        self.log = log


def ray_client_installed() -> bool:
    """Whether Ray's client dependencies are installed (Ray's own test: grpc imports)."""
    return importlib.util.find_spec("grpc") is not None


def ray_binary(python: str | None = None) -> str:
    """The `ray` command beside `python` (default: this interpreter), as the venv installs it."""
    return str(Path(python or sys.executable).parent / "ray")


def free_port() -> int:
    """A port that nothing listens on now (the OS's choice), e.g. to test a refused connection."""
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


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
        self.temp_dir = self._new_temp_dir()
        self.address = ""
        self.ports: PortAllocator | None = None
        self._procs: list[subprocess.Popen] = []

    @staticmethod
    def _new_temp_dir() -> str:
        # short: Ray's unix socket paths under it must stay below 108 characters
        return tempfile.mkdtemp(prefix="r", dir="/tmp")

    def ports_needed(self) -> int:
        """Every port the cluster may bind by number: the head's (`HEAD_PORTS`, with the Ray
        Client server's where ray[client] is installed), and each node's own and worker ports."""
        return len(self.head_port_flags()) + self.nodes * (NODE_PORTS + WORKER_PORTS_PER_NODE)

    @staticmethod
    def head_port_flags() -> tuple[str, ...]:
        """The head's own port options: GCS, the dashboard's (given though the dashboard is
        off, so Ray reserves none of its defaults), and the Ray Client server's when ray[client]
        is installed (`ray start --head` then starts one; without it Ray refuses the option)."""
        return HEAD_PORTS + (("--ray-client-server-port",) if ray_client_installed() else ())

    def __enter__(self) -> "LocalCluster":
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _node_args(self, ports: PortAllocator) -> list[str]:
        own = iter(ports.take(NODE_PORTS))
        workers = ports.take(WORKER_PORTS_PER_NODE)
        return ["--block", "--temp-dir", self.temp_dir,
                "--num-cpus", str(self.cpus), "--num-gpus", "0",
                "--node-manager-port", str(next(own)), "--object-manager-port", str(next(own)),
                "--worker-port-list", ",".join(map(str, workers)),
                "--metrics-export-port", str(next(own)),
                "--dashboard-agent-listen-port", str(next(own)),
                "--dashboard-agent-grpc-port", str(next(own)),
                "--runtime-env-agent-port", str(next(own)),
                "--object-store-memory", str(100 * 1024 * 1024), "--disable-usage-stats"]

    def _launch(self, args: list[str], name: str) -> None:
        log = open(Path(self.temp_dir) / f"{name}.log", "w")
        proc = subprocess.Popen([self.ray, "start", *args], stdout=log, stderr=subprocess.STDOUT,
                                env=self.env, cwd=self.temp_dir, start_new_session=True)
        self._procs.append(proc)
        deadline = time.monotonic() + self.timeout_s
        while "Ray runtime started" not in self.log(name):
            if proc.poll() is not None:
                raise RayStartFailed(f"`ray start` for {name} exited {proc.returncode}:\n"
                                     f"{self.log(name)[-3000:]}\nhead log:\n{self.log('head')[-3000:]}",
                                     self.log(name) + self.log("head"))
            if time.monotonic() > deadline:
                raise RayStartFailed(f"`ray start` for {name} not up in {self.timeout_s:.0f} s:\n"
                                     f"{self.log(name)[-3000:]}", self.log(name) + self.log("head"))
            time.sleep(0.2)

    def log(self, name: str) -> str:
        path = Path(self.temp_dir) / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def start(self) -> str:
        """Start the head, then the other nodes, all on ports of one new block; when Ray says a
        port is taken (another program bound it after the check), again on a new block."""
        for attempt in range(1, START_ATTEMPTS + 1):
            # slack for ports found busy in the block
            self.ports = PortAllocator(self.ports_needed() + CHUNK)
            try:
                return self._start_on(self.ports)
            except RayStartFailed as exc:
                if attempt == START_ATTEMPTS or not PORT_CONFLICT.search(exc.log):
                    raise
            self._end_processes()
            self.ports.release()
            shutil.rmtree(self.temp_dir, ignore_errors=True)
            self.temp_dir = self._new_temp_dir()
        raise AssertionError("unreachable")

    def _start_on(self, ports: PortAllocator) -> str:
        head = [a for flag in self.head_port_flags() for a in (flag, str(ports.port()))]
        self._launch(["--head", *head, "--include-dashboard=false", *self._node_args(ports)], "head")
        # the address `ray start --head` prints for joining nodes, as users copy it
        self.address = (Path(self.temp_dir) / "ray_current_cluster").read_text().strip()
        for i in range(1, self.nodes):
            self._launch([f"--address={self.address}", *self._node_args(ports)], f"node{i}")
        return self.address

    def stop(self) -> None:
        """End this cluster's processes (`_end_processes`), give its ports back and remove its
        temp dir."""
        self._end_processes()
        if self.ports is not None:
            self.ports.release()
        shutil.rmtree(self.temp_dir, ignore_errors=True)

    def _end_processes(self) -> None:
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
