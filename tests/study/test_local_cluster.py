"""LocalCluster's ports and its retry, with a stand-in `ray` command (no Ray started): every
port it passes comes from one block, none twice, none in the ephemeral range; a port conflict
that Ray reports is tried again on a new block, any other failure is not."""
import json
import os
import re
import subprocess
import sys
import textwrap

import pytest

from tests.helpers.local_cluster import (NODE_PORTS, WORKER_PORTS_PER_NODE, LocalCluster,
                                           RayStartFailed, ray_binary, ray_client_installed)
from tests.helpers.ports import ephemeral_range

PORT_FLAGS = ("--port", "--dashboard-port", "--ray-client-server-port", "--node-manager-port", "--object-manager-port",
              "--metrics-export-port", "--dashboard-agent-listen-port",
              "--dashboard-agent-grpc-port", "--runtime-env-agent-port")


def fake_ray(tmp_path, fail_first_with: str | None):
    """A `ray` that logs its arguments, fails its first call with `fail_first_with` (if any),
    and otherwise comes up as `ray start --block` does until SIGTERM."""
    calls = tmp_path / "calls.jsonl"
    script = tmp_path / "ray"
    script.write_text(f"#!{sys.executable}\n" + textwrap.dedent(f"""
        import json, signal, sys, time
        from pathlib import Path
        args = sys.argv[1:]
        calls = Path({str(calls)!r})
        n = len(calls.read_text().splitlines()) if calls.exists() else 0
        with open(calls, "a") as f:
            f.write(json.dumps(args) + "\\n")
        fail = {fail_first_with!r}
        if n == 0 and fail:
            print(fail, flush=True)
            sys.exit(1)
        temp = args[args.index("--temp-dir") + 1]
        if "--head" in args:
            Path(temp, "ray_current_cluster").write_text("127.0.0.1:" + args[args.index("--port") + 1])
        signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))
        print("Ray runtime started.", flush=True)
        time.sleep(600)
        """))
    script.chmod(0o755)
    return str(script), calls


def ports_of(args: list[str]) -> list[int]:
    ports = [int(args[args.index(f) + 1]) for f in PORT_FLAGS if f in args]
    return ports + [int(p) for p in args[args.index("--worker-port-list") + 1].split(",")]


def calls_of(path) -> list[list[str]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_every_port_of_a_cluster_comes_from_one_block_once(tmp_path):
    ray, calls = fake_ray(tmp_path, None)
    with LocalCluster(nodes=3, cpus=1, ray=ray, env=dict(os.environ)) as cluster:
        block = range(cluster.ports.first, cluster.ports.last + 1)
        assert cluster.address == f"127.0.0.1:{calls_of(calls)[0][calls_of(calls)[0].index('--port') + 1]}"
    runs = calls_of(calls)
    assert len(runs) == 3 and "--head" in runs[0] and runs[1][1].startswith("--address=")
    ports = [p for args in runs for p in ports_of(args)]
    head = len(LocalCluster.head_port_flags())
    assert len(ports) == head + 3 * (NODE_PORTS + WORKER_PORTS_PER_NODE) == len(set(ports))
    assert cluster.ports_needed() == len(ports)
    first, last = ephemeral_range()
    assert all(p in block and not first <= p <= last for p in ports)
    assert not cluster.leftover_pids() and not os.path.exists(cluster.temp_dir)


def test_a_port_conflict_is_tried_again_on_a_new_block(tmp_path):
    ray, calls = fake_ray(tmp_path, "ValueError: Ray component worker_ports is trying to use a port "
                                    "number 40001 that is used by other components.")
    with LocalCluster(nodes=1, cpus=1, ray=ray, env=dict(os.environ)) as cluster:
        assert cluster.address
    failed, started = calls_of(calls)
    assert set(ports_of(failed)).isdisjoint(ports_of(started))
    assert failed[failed.index("--temp-dir") + 1] != started[started.index("--temp-dir") + 1]
    assert not cluster.leftover_pids()


def test_another_failure_is_not_retried(tmp_path):
    ray, calls = fake_ray(tmp_path, "RuntimeError: the object store cannot be created")
    with pytest.raises(RayStartFailed, match="exited 1"):
        with LocalCluster(nodes=1, cpus=1, ray=ray, env=dict(os.environ)):
            pass
    assert len(calls_of(calls)) == 1


def test_every_port_option_of_ray_start_is_pinned(tmp_path):
    """Each *port* option the installed `ray start` has is one the cluster passes, so no port is
    left to Ray's defaults or its own choice (min/max worker ports: the worker port list
    overrides them; the client server's: only where ray[client] is there to start one)."""
    ray_help = subprocess.run([ray_binary(), "start", "--help"], capture_output=True, text=True,
                              timeout=120, env=dict(os.environ, RAY_USAGE_STATS_ENABLED="0"))
    assert ray_help.returncode == 0, ray_help.stderr
    options = set(re.findall(r"--[a-z-]*port[a-z-]*", ray_help.stdout))
    assert "--node-manager-port" in options and "--worker-port-list" in options
    ray, calls = fake_ray(tmp_path, None)
    with LocalCluster(nodes=2, cpus=1, ray=ray, env=dict(os.environ)):
        pass
    head, node = calls_of(calls)
    given = {a.split("=")[0] for a in head if a.startswith("--") and "port" in a}
    not_needed = {"--min-worker-port", "--max-worker-port"} | (
        set() if ray_client_installed() else {"--ray-client-server-port"})
    assert options - not_needed <= given
    assert {a for a in node if a.startswith("--") and "port" in a} == \
        given - set(LocalCluster.head_port_flags())
