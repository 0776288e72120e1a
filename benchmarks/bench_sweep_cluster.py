"""Sweep throughput on a real Ray cluster: serial, then a cluster of 1 and of 2 nodes (1 CPU each).

Each cluster is started the way users start one (`ray start --head`, then `ray start
--address=HEAD` for the second node; tests.helpers.local_cluster: private temp dir, ports and
token), and this process joins it as `brave sweep --ray-address` does (start_ray, check_nodes,
run_ray). Real episodes of scenarios/sweep_ci.toml (MuJoCo twin, simulated decoder and voice).
Cluster start-up and one warm-up episode per node are timed apart from the episodes. Both nodes
run on this machine, so 2 nodes can at best use 2 of its cores; on a machine shared with other
jobs the figures say what it did at that moment, not what it could do alone.

    python benchmarks/bench_sweep_cluster.py [--episodes 8] [--scenario scenarios/sweep_ci.toml]
"""
from __future__ import annotations

import os
import secrets
import sys
import time
from collections import Counter

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
# this process joins both clusters: one token for both, set before ray is imported (read once)
os.environ.update(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=secrets.token_hex(32))

from bench_sweep import REPO, serial_baseline, timed  # noqa: E402

sys.path.insert(0, str(REPO))  # the test helpers' cluster
from tests.helpers.local_cluster import LocalCluster  # noqa: E402
from brave_sim.study.runner import run_ray, start_ray  # noqa: E402


def main(argv=None) -> int:
    import ray

    job, specs, results = serial_baseline("bench_sweep_cluster", __doc__.splitlines()[0], argv)
    n = len(specs)
    # every node imports the project as the editable install does for this process
    path = [str(REPO)] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(path))
    for nodes in (1, 2):
        t0 = time.perf_counter()
        with LocalCluster(nodes=nodes, cpus=1, env=env, token=os.environ["RAY_AUTH_TOKEN"]) as cluster:
            up = time.perf_counter() - t0
            start_ray(address=cluster.address)
            try:
                run_ray(job, specs[:nodes], address=cluster.address)  # warm a worker on every node
                print(f"  {nodes} node(s) at {cluster.address}: ray start {up:.1f} s, join + check + "
                      f"warm-up {time.perf_counter() - t0 - up:.1f} s")
                rows = []

                def sweep():
                    rows[:] = run_ray(job, specs, address=cluster.address)
                    return rows

                results.append(timed(f"cluster, {nodes} node(s) x 1 CPU", sweep, n))
                print(f"  episodes per node: {dict(Counter(r.get('_node') for r in rows))}")
            finally:
                ray.shutdown()
    one, two = results[1]["eps_per_min"], results[2]["eps_per_min"]
    print(f"scaling 1 -> 2 nodes: x{two / one:.2f} (efficiency {100 * two / (2 * one):.0f}%); "
          f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
