"""`brave sweep --ray-address` on a Ray cluster started the way users start one.

A head (`ray start --head`) and a second node (`ray start --address=HEAD`) on this machine, one
CPU each, with their own ports and a private temp dir (tests.helpers.local_cluster), so no
other Ray on the machine is joined or disturbed; both are stopped at the end, even on failure.
The sweep runs as a `brave sweep` subprocess from a folder outside the repo, so the nodes must
import the project themselves (Ray puts the driver's working folder on its workers' path).
"""
import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

import brave_sim
from brave_sim.cli import main
from tests.helpers.local_cluster import LocalCluster, free_port
from brave_sim.study.sweep import WALL_CLOCK_COLUMNS, read_csv

REPO = Path(__file__).resolve().parents[2]
CI = str(REPO / "scenarios" / "sweep_ci.toml")

pytestmark = pytest.mark.slow


def project_env() -> dict:
    """This process's environment with the repo importable (as the editable install makes it)."""
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    return env


def brave(args, cwd, cluster=None):
    """`brave ARGS` as a user runs it, with the cluster's token when one is given."""
    env = project_env() | (cluster.auth_env if cluster else {})
    return subprocess.run([sys.executable, "-m", "brave_sim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def comparable(rows):
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_COLUMNS} for r in rows]


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(nodes=2, cpus=1, env=project_env()) as c:
        yield c
    assert not c.leftover_pids()


def test_cluster_sweep_matches_serial_on_both_nodes(cluster, tmp_path, capsys):
    assert main(["sweep", CI, "--serial", "--out", str(tmp_path / "serial")]) == 0
    capsys.readouterr()
    done = brave(["sweep", CI, "--ray-address", cluster.address, "--out", str(tmp_path / "ray")],
                 cwd=tmp_path, cluster=cluster)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    rows = read_csv(tmp_path / "ray" / "sweep.csv")
    assert len(rows) == 4 and not any(r["error"] for r in rows), [r["error"] for r in rows]
    assert comparable(rows) == comparable(read_csv(tmp_path / "serial" / "sweep.csv"))
    summary = json.loads((tmp_path / "ray" / "summary.json").read_text())
    assert summary["mode"] == f"ray {cluster.address}"
    per_node = summary["episodes_per_node"]
    assert len(per_node) == 2 and sum(per_node.values()) == 4, per_node   # both nodes ran episodes
    # the cluster's address went to its own temp dir, never to the machine-wide file that a
    # bare ray.init() on this machine would follow
    default = Path("/tmp/ray/ray_current_cluster")
    assert not default.exists() or default.read_text().strip() != cluster.address


def test_local_sweep_ignores_a_running_cluster(cluster, tmp_path, monkeypatch):
    """Local Ray is asked for by name: RAY_ADDRESS naming a live cluster does not capture it."""
    monkeypatch.setenv("RAY_ADDRESS", cluster.address)
    from brave_sim.study.runner import start_ray

    import ray
    assert start_ray(workers=1)
    try:
        assert ray.cluster_resources().get("CPU") == 1 and len(ray.nodes()) == 1
        assert ray.get_runtime_context().gcs_address != cluster.address
    finally:
        ray.shutdown()


def error_sentence(done) -> str:
    """The one `brave: ...` line a failed command ends with (no traceback before it)."""
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-3000:]
    assert [line for line in lines if line.startswith("brave: ")] == lines[-1:], done.stderr[-3000:]
    return lines[-1]


def test_closed_port_is_one_sentence(tmp_path, capsys):
    address = f"127.0.0.1:{free_port()}"   # nothing listens there
    assert main(["sweep", CI, "--ray-address", address, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"brave: the Ray cluster at {address!r} does not answer ([Errno 111] Connection refused)."
    assert not (tmp_path / "sweep.csv").exists()


def python_without_project(root: Path) -> Path:
    """A Python environment with Ray (this venv's site-packages as a plain path entry) but no
    brave_sim: the editable install's import hook is a .pth file, which a path entry does not run."""
    import ray

    venv.create(root, with_pip=False, symlinks=True)
    site = next((root / "lib").glob("python*/site-packages"))
    (site / "this_venv.pth").write_text(str(Path(ray.__file__).resolve().parents[1]) + "\n")
    ray_command = root / "bin" / "ray"
    ray_command.write_text(f"#!{root / 'bin' / 'python'}\nimport sys\n"
                           "from ray.scripts.scripts import main\nsys.exit(main())\n")
    ray_command.chmod(0o755)
    return ray_command


def test_cluster_without_the_project_is_named(tmp_path):
    ray_command = python_without_project(tmp_path / "env")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "RAY_ADDRESS")}
    python = str(ray_command.parent / "python")
    probe = subprocess.run([python, "-c", "import ray\nimport brave_sim"], cwd=tmp_path, env=env,
                           capture_output=True, text=True)
    assert "No module named 'brave_sim'" in probe.stderr, probe.stderr   # Ray yes, project no
    with LocalCluster(nodes=1, cpus=1, ray=str(ray_command), env=env) as bare:
        done = brave(["sweep", CI, "--ray-address", bare.address, "--out", str(tmp_path / "out")],
                     cwd=tmp_path, cluster=bare)
    assert not bare.leftover_pids()
    message = error_sentence(done)
    assert "cannot import brave_sim" in message and python in message
    assert f"brave-sim {brave_sim.__version__}" in message
    assert not (tmp_path / "out" / "sweep.csv").exists()


def test_node_check_names_a_missing_scenario_file(tmp_path):
    """What each node runs before a cluster sweep, here in this process: a scenario file that
    is not on the node is named."""
    import pickle
    import shutil

    from brave_sim.study.episode import EpisodeJob
    from brave_sim.study.node_check import node_facts
    from brave_sim.study.sweep_file import load_sweep_file

    scenario = load_sweep_file(CI)[0]
    durations = tmp_path / "word_durations.json"
    shutil.copy(scenario.resolve(scenario.voice.durations_file), durations)
    job = EpisodeJob(scenario.with_overrides(voice__durations_file=str(durations)))
    facts = node_facts(pickle.dumps(job))
    assert facts["problem"] == "" and facts["version"] == brave_sim.__version__
    durations.unlink()
    problem = node_facts(pickle.dumps(job))["problem"]
    assert problem.startswith("lacks a file the sweep needs") and str(durations) in problem
