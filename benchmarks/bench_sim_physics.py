"""Speed of the MuJoCo twin: raw physics steps/s, and the realtime factor of a 60 s episode.

The episode is the scripted grasp (research.twin.scripted) followed by holding the object
until t = 60 s, driven through MujocoBackend at the control loop's 15 Hz tick with a read()
every tick: the physics share of a `brave run`. Times are CPU seconds of this process
(time.process_time), so other jobs on a shared machine inflate them less than wall time.

    nice -n 10 .venv/bin/python benchmarks/bench_sim_physics.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import copy
import statistics
import sys
import time
from pathlib import Path

import mujoco

from brave_sim.backends.mujoco_backend import MujocoBackend
from brave_sim.sim import load_physics
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # research/
from research.twin.scripted import STAGES, run_scripted_grasp  # noqa: E402

TICK = 1 / 15
EPISODE_S = 60.0


def raw_steps_per_s(object: str, dt: float, holding: bool, repeats: int) -> float:
    """mj_step rate (one C call for 2 s of physics) with the arm free or holding the object."""
    backend = MujocoBackend(object, seed=0, physics_dt=dt)
    if holding:
        run_scripted_grasp(backend)
    else:
        backend.physics.set_object_pose((-0.3, 0.3))  # out of reach: no arm contacts
    m, d0 = backend.physics.model.ptr, backend.physics.data.ptr
    n = int(2.0 / dt)
    rates = []
    for _ in range(repeats):
        d = copy.copy(d0)
        t0 = time.process_time()
        mujoco.mj_step(m, d, nstep=n)
        rates.append(n / (time.process_time() - t0))
    return statistics.median(rates)


def episode_realtime_factor(object: str, dt: float, seed: int) -> tuple[float, dict]:
    backend = MujocoBackend(object, seed=seed, physics_dt=dt, time_limit=EPISODE_S + 1)
    t0 = time.process_time()
    status = run_scripted_grasp(backend, on_tick=lambda b: b.read())
    while backend.time < EPISODE_S - 1e-9:  # keep holding, as a run would, until 60 s
        backend.advance(TICK)
        backend.read()
    cpu = time.process_time() - t0
    return backend.time / cpu, status


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    probe = load_physics("cup")
    print(f"model: nbody={probe.model.nbody} ngeom={probe.model.ngeom} nv={probe.model.nv} "
          f"nu={probe.model.nu}; MuJoCo {mujoco.__version__}")
    print("\nraw physics, mj_step steps per CPU second (median of repeats):")
    for dt in (0.002, 0.005):
        for object in ("cup", "box"):
            free = raw_steps_per_s(object, dt, holding=False, repeats=args.repeats)
            held = raw_steps_per_s(object, dt, holding=True, repeats=args.repeats)
            print(f"  dt={dt * 1e3:.0f} ms {object:4s} free arm {free:9,.0f}/s ({free * dt:5.0f}x realtime)"
                  f"   holding {held:9,.0f}/s ({held * dt:5.0f}x realtime)")
    print(f"\n{EPISODE_S:.0f} s scripted grasp episode through MujocoBackend at a {1 / TICK:.0f} Hz tick "
          f"(stages {', '.join(s for s, _ in STAGES)}, then hold):")
    for dt in (0.002, 0.004, 0.005):
        for object in ("cup", "box"):
            factors, ok = [], 0
            for seed in range(args.repeats):
                factor, status = episode_realtime_factor(object, dt, seed)
                factors.append(factor)
                ok += bool(status["success"])
            print(f"  dt={dt * 1e3:.0f} ms {object:4s} realtime factor median {statistics.median(factors):6.0f}x "
                  f"(min {min(factors):4.0f}x, max {max(factors):4.0f}x) over {len(factors)} seeds; "
                  f"grasp success {ok}/{len(factors)}")


if __name__ == "__main__":
    main()
