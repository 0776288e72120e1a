"""Sweep throughput: episodes per minute serially, and on local Ray with 1 versus 2 workers.

Runs real episodes of scenarios/sweep_ci.toml (MuJoCo twin, simulated decoder and voice) and
prints episodes/min for each set-up and the scaling efficiency of 2 workers over 1
(eps/min with 2 workers / (2 x eps/min with 1 worker)). Ray start-up is timed apart from the
episodes. The machine may be shared with other jobs while this runs: the figures say what
this machine did at that moment, not what it could do alone.

    python benchmarks/bench_sweep.py [--episodes 8] [--scenario scenarios/sweep_ci.toml]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

from brave_sim.scenario import load_scenario  # noqa: E402
from brave_sim.study.episode import EpisodeJob  # noqa: E402
from brave_sim.study.grid import build_grid  # noqa: E402
from brave_sim.study.runner import run_ray, run_serial, start_ray  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def specs_for(n: int):
    """n episodes: 2 K_a x 2 K_h x ceil(n/4) seeds, cut to n."""
    seeds = max(1, -(-n // 4))
    return build_grid((0.03, 0.05), (0.0, 0.05), seeds, (1,))[:n]


def timed(label: str, fn, n: int) -> dict:
    started = time.perf_counter()
    rows = fn()
    wall = time.perf_counter() - started
    errors = sum(bool(r.get("error")) for r in rows)
    per_episode = [r["episode_wall_s"] for r in rows]
    sim = sum(float(r.get("sim_time_s") or 0.0) for r in rows)
    result = {"label": label, "episodes": n, "wall_s": wall, "eps_per_min": 60.0 * n / wall,
              "episode_p50_s": statistics.median(per_episode), "sim_s": sim, "errors": errors}
    print(f"{label:<28} {n:3d} episodes in {wall:6.1f} s  ->  {result['eps_per_min']:6.1f} episodes/min"
          f"  (episode wall p50 {result['episode_p50_s']:.2f} s, {sim / wall:5.1f}x real time"
          f"{f', {errors} errors' if errors else ''})", flush=True)
    return result


def serial_baseline(name: str, description: str, argv=None):
    """Parse --episodes/--scenario, print the header, time the serial run: (job, specs, [result])."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--scenario", default=str(REPO / "scenarios" / "sweep_ci.toml"))
    args = parser.parse_args(argv)
    scenario = load_scenario_any(args.scenario)
    job = EpisodeJob(scenario, overrides={"record__rerun": False, "record__video": False})
    specs = specs_for(args.episodes)
    n = len(specs)
    print(f"{name}: {n} episodes of {Path(args.scenario).name} per set-up; "
          f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f} at start (shared machine)")
    run_serial(job, specs[:1])  # warm this process (imports, MJCF compile caches)
    return job, specs, [timed("serial (this process)", lambda: run_serial(job, specs), n)]


def main(argv=None) -> int:
    import ray

    job, specs, results = serial_baseline("bench_sweep", __doc__.splitlines()[0], argv)
    n = len(specs)
    for workers in (1, 2):
        t0 = time.perf_counter()
        start_ray(workers=workers)
        run_ray(job, specs[:workers], workers=workers)  # warm every worker process
        print(f"  ray.init + warm-up with {workers} worker(s): {time.perf_counter() - t0:.1f} s")
        results.append(timed(f"ray, {workers} worker(s)", lambda: run_ray(job, specs, workers=workers), n))
        ray.shutdown()
    one, two = results[1]["eps_per_min"], results[2]["eps_per_min"]
    print(f"scaling 1 -> 2 Ray workers: x{two / one:.2f} (efficiency {100 * two / (2 * one):.0f}%); "
          f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


def load_scenario_any(path):
    """A sweep file's scenario (its [sweep] table ignored)."""
    from brave_sim.study.sweep_file import load_sweep_file
    try:
        return load_sweep_file(path)[0]
    except Exception:
        return load_scenario(path)


if __name__ == "__main__":
    sys.exit(main())
