"""What one Ray node can run, reported by the node itself before a cluster sweep starts.

`node_facts` runs as a Ray task on every node. It imports nothing of the project at module
level and is shipped by value, so it still runs, and says what is missing, on a node whose
Python cannot import brave_sim (where an episode task would fail with a Ray traceback).
"""
from __future__ import annotations


def node_facts(job_blob: bytes) -> dict:
    """This node's Python, its brave_sim version and path, and the first problem found
    (brave_sim not importable, the sweep's job not loadable, a scenario file missing), or ""."""
    import os
    import pickle
    import socket
    import sys

    facts = {"host": socket.gethostname(), "python": sys.executable, "version": None,
             "path": None, "problem": ""}
    try:
        import brave_sim
    except Exception as exc:  # noqa: BLE001 - reported to the driver as the node's problem
        facts["problem"] = f"cannot import brave_sim ({type(exc).__name__}: {exc})"
        return facts
    facts["version"] = getattr(brave_sim, "__version__", None)
    facts["path"] = os.path.dirname(os.path.abspath(brave_sim.__file__))
    try:
        job = pickle.loads(job_blob)
    except Exception as exc:  # noqa: BLE001
        facts["problem"] = f"cannot load the sweep's episode job ({type(exc).__name__}: {exc})"
        return facts
    scenario = getattr(job, "scenario", None)
    if scenario is None:
        return facts
    from brave_sim.errors import BraveError
    from brave_sim.scenario import check_files

    try:
        for extra in getattr(job, "subject_overrides", None) or [{}]:
            check_files(scenario.with_overrides(**extra) if extra else scenario, "the scenario")
    except BraveError as exc:
        facts["problem"] = f"lacks a file the sweep needs ({exc})"
    return facts
