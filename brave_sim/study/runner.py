"""Run a list of episode specs serially or as Ray tasks; either way rows come back in spec order.

Each task is a pure function of (job, spec): the job carries the scenario, the spec the gains,
seed and subject, so a Ray run gives the same rows as a serial run for the same seeds.
"""
from __future__ import annotations

import os
import time
import traceback
from typing import Callable, Iterable

from brave_sim.errors import BraveError
from brave_sim.study.grid import EpisodeSpec

#: Threads each episode may use: the sweep parallelises over episodes, not inside one.
SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1", "RAY_USAGE_STATS_ENABLED": "0",
}


def _one_thread() -> None:
    for key, value in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(key, value)
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import torch
        torch.set_num_threads(1)
    except Exception:  # torch absent or already parallel-initialised: the env vars still hold
        pass


def run_guarded(job: Callable[[EpisodeSpec], dict], spec: EpisodeSpec) -> dict:
    """Run one episode; a crash becomes a row with `error` set instead of stopping the sweep."""
    _one_thread()
    started = time.perf_counter()
    try:
        row = dict(job(spec))
        row.setdefault("error", "")
    except BraveError as exc:
        row = {"error": str(exc)}
    except Exception as exc:  # noqa: BLE001 - reported per row, the sweep goes on
        last = traceback.extract_tb(exc.__traceback__)[-1]
        row = {"error": f"{type(exc).__name__}: {exc} ({os.path.basename(last.filename)}:{last.lineno})"}
    row.update(spec.as_dict())
    row["episode_wall_s"] = time.perf_counter() - started
    return row


def run_serial(job, specs: Iterable[EpisodeSpec], on_result=None) -> list[dict]:
    """Every episode in this process, one after the other."""
    rows = []
    for spec in specs:
        row = run_guarded(job, spec)
        rows.append(row)
        if on_result:
            on_result(row)
    return rows


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail in seconds, with one sentence, when a host:port cluster address does not answer
    (ray.init would retry for minutes). "auto" and "local" are left to Ray."""
    import socket

    target = address.split("://", 1)[-1]
    if target in ("auto", "local") or ":" not in target:
        return
    host, _, port = target.rpartition(":")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except (OSError, ValueError) as exc:
        raise BraveError(f"the Ray cluster at {address!r} does not answer ({exc}).") from None


def start_ray(workers: int | None = None, address: str | None = None) -> bool:
    """Connect to a cluster (`address`) or start local Ray with `workers` CPUs; True if we started it.

    Local Ray is asked for by name (`address="local"`): a bare ray.init() would join any cluster
    that `ray start` left on this machine (or RAY_ADDRESS names) and then refuse num_cpus.
    """
    for key, value in SINGLE_THREAD_ENV.items():  # inherited by local worker processes
        os.environ.setdefault(key, value)
    import ray

    if ray.is_initialized():
        return False
    kwargs = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
    if not address:
        ray.init(address="local", num_cpus=int(workers or os.cpu_count() or 1), **kwargs)
        return True
    check_reachable(address)
    try:
        ray.init(address=address, **kwargs)
    except Exception as exc:  # noqa: BLE001 - refused connection, version mismatch, no ray[client]
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise BraveError(f"could not join the Ray cluster at {address!r} ({reason}); a cluster with "
                         "token authentication also needs RAY_AUTH_MODE=token and its token here "
                         "(RAY_AUTH_TOKEN or ~/.ray/auth_token).") from None
    return True


def check_nodes(job, address: str, timeout_s: float = 180.0) -> list[dict]:
    """Ask every node with CPUs, before any episode, whether it can run `job` (brave_sim
    importable at this driver's version, the scenario's files present); one sentence if not."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    import brave_sim
    from brave_sim.study import node_check

    nodes = [n for n in ray.nodes() if n.get("Alive") and n.get("Resources", {}).get("CPU", 0) >= 1]
    if not nodes:
        raise BraveError(f"the Ray cluster at {address!r} has no live node with a CPU to run episodes on.")
    ray.cloudpickle.register_pickle_by_value(node_check)  # runs where brave_sim does not import
    remote = ray.remote(num_cpus=0, max_retries=0)(node_check.node_facts)
    blob = ray.cloudpickle.dumps(job)
    refs = [remote.options(scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False))
            .remote(blob) for n in nodes]
    ready, late = ray.wait(refs, num_returns=len(refs), timeout=timeout_s)
    if late:
        raise BraveError(f"{len(late)} of the {len(nodes)} nodes of the Ray cluster at {address!r} "
                         f"did not run a check task within {timeout_s:.0f} s.")
    mine = brave_sim.__version__
    report, problems = [], []
    for node, ref in zip(nodes, refs):
        try:
            facts = ray.get(ref)
        except ray.exceptions.RayError as exc:
            facts = {"python": "?", "problem": f"could not run a check task ({type(exc).__name__})"}
        if not facts["problem"] and facts["version"] != mine:
            facts["problem"] = f"has brave-sim {facts['version']} at {facts['path']}, this driver {mine}"
        facts["node"] = f"{node['NodeManagerAddress']}/{node['NodeID'][:8]}"
        report.append(facts)
        if facts["problem"]:
            problems.append(facts)
    if problems:
        first = problems[0]
        more = f" (and {len(problems) - 1} more of the {len(nodes)} nodes)" if len(problems) > 1 else ""
        raise BraveError(
            f"Ray node {first['node']} (Python {first['python']}) {first['problem']}{more}: every "
            f"node of the cluster at {address!r} needs this project (brave-sim {mine}) installed in "
            f"the Python it runs, and the scenario's files at the same paths.")
    return report


def run_on_node(job: Callable[[EpisodeSpec], dict], spec: EpisodeSpec) -> dict:
    """run_guarded as a Ray task, the row marked (private `_node`) with the node that ran it."""
    import ray

    row = run_guarded(job, spec)
    ctx = ray.get_runtime_context()
    row["_node"] = ctx.get_node_id()[:8]
    return row


def run_ray(job, specs: Iterable[EpisodeSpec], workers: int | None = None,
            address: str | None = None, on_result=None) -> list[dict]:
    """Every episode as a one-CPU Ray task; local processes unless `address` names a cluster."""
    import ray

    specs = list(specs)
    started_here = start_ray(workers, address)
    try:
        if address:
            check_nodes(job, address)
        remote = ray.remote(num_cpus=1, max_retries=0)(run_on_node)
        job_ref = ray.put(job)
        pending = {remote.remote(job_ref, spec): spec.index for spec in specs}
        by_spec = {spec.index: spec for spec in specs}
        by_index: dict[int, dict] = {}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                index = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died (crash, OOM kill)
                    row = {"error": f"ray worker lost: {type(exc).__name__}", **by_spec[index].as_dict()}
                by_index[index] = row
                if on_result:
                    on_result(row)
        return [by_index[spec.index] for spec in specs]
    finally:
        if started_here:
            ray.shutdown()
