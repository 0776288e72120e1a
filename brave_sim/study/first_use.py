"""Bundles a study scenario needs, built on first use: the study's bundles are not shipped
(tens of MB, rebuilt from the shipped recordings in minutes), so `brave sweep` runs the
scenario's `decoder.bundle_command` once, from the repository root, when any is missing."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.paths import REPO_ROOT


def needed_bundles(path: Path, data: dict) -> list[Path]:
    """Every decoder bundle the scenario file's tables name (its own and each subject's)."""
    base = Path(path).resolve().parent
    names = [(data.get("decoder") or {}).get("bundle")]
    if (data.get("decoder") or {}).get("kind", "bundle") != "bundle":
        names = []
    for override in (data.get("sweep") or {}).get("subject_overrides") or []:
        names.append(override.get("decoder__bundle"))
    return [(base / n).resolve() for n in names if n]


def build_missing_bundles(path: Path, log=print) -> bool:
    """Run the scenario's `bundle_command` when a bundle it names is missing; True if it ran.

    The command runs in the repository root with this interpreter first on PATH (so `python`
    is the one running brave); its failure, or a bundle still missing after it, is one sentence.
    """
    from brave_sim.scenario import read_scenario_toml

    path = Path(path)
    data = read_scenario_toml(path)
    missing = [b for b in needed_bundles(path, data) if not b.exists()]
    command = (data.get("decoder") or {}).get("bundle_command")
    if not missing or not command:
        return False  # nothing to build, or nothing to build it with (check_files says so)
    log(f"{path.name}: {len(missing)} decoder bundle(s) missing ({missing[0]} ...); building them "
        f"once (first use, may take minutes): {command}")
    env = dict(os.environ, PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
               PYTHONPATH=str(REPO_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    done = subprocess.run(["bash", "-c", command], cwd=REPO_ROOT, env=env)
    if done.returncode != 0:
        raise BraveError(f"building the bundles of {path.name} failed (exit {done.returncode}): {command}")
    still = [b for b in missing if not b.exists()]
    if still:
        raise BraveError(f"{path.name}'s bundle_command ran but {still[0]} still does not exist.")
    return True
