"""Realtime factor of the whole loop: 60 s simulated grasp episodes on one core.

For the demo scenario (grasp_synthetic.toml) with its real pipeline (synthetic EEG -> filters ->
ICA -> the decoder bundle models/default, or --bundle), for the controller-only scenario
(grasp_simulated_decoder.toml: the simulated decoder on synthetic EEG), and for that one with
no EEG at all; then the twin's physics alone for the same simulated time (the floor: the arm at
rest), and the same physics replaying each real-pipeline episode's own commands (the arm moving
and touching as it did in the loop).
Each episode is forced to run the full 60 s (linger). Prints medians over seeds of

- wall: simulated s / wall s (what `summary.json` calls realtime_factor), and
- cpu: simulated s / CPU s of this process in the loop (`loop_cpu_s`), which is what one
  core gives when the machine is not shared (on a loaded machine wall time also counts the time other processes hold the core).

Then the ratio of each loop's wall factor to the physics alone at the scenario's physics_dt
(one line per configuration). Both leave out the episode's set-up (`setup_s`: building the twin, loading the bundle). Pinned
to one core, numpy / torch on one thread, after one warm-up episode (imports and first-call
costs are paid once per process, not per episode). Not a test.
Usage: .venv/bin/python benchmarks/bench_loop.py [--seeds 3] [--rerun] [--bundle PATH]
       .venv/bin/python benchmarks/bench_loop.py --grasp-rate 6   (the demo's success over seeds)
"""
from __future__ import annotations

import argparse
import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


def _episode(run_episode, scenario, seed: int, rerun: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        return run_episode(scenario, tmp if rerun else None, seed=seed)


def _physics_alone(dt: float, seconds: float = 60.0) -> tuple[float, float]:
    from brave_sim.backends.mujoco_backend import MujocoBackend

    backend = MujocoBackend(object="cup", seed=0, physics_dt=dt)
    start = backend.read().positions
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(int(round(seconds / 0.01))):
        backend.command(start)
        backend.advance(0.01)
        backend.read()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    backend.close()
    return seconds / wall, seconds / cpu


def _recorded(run) -> tuple[dict, list]:
    """Run `run()` and return the MuJoCo back-end's constructor arguments and the sequence of
    its command / advance calls (the loop's own arm traffic, to replay without the loop)."""
    import numpy as np

    from brave_sim.backends import mujoco_backend as mb

    made, calls = {}, []
    init, command, advance = mb.MujocoBackend.__init__, mb.MujocoBackend.command, mb.MujocoBackend.advance

    def rec_init(self, *a, **kw):
        made.clear()
        calls.clear()
        made.update(kw)
        init(self, *a, **kw)

    def rec_command(self, targets):
        calls.append(("command", np.array(targets, dtype=float)))
        command(self, targets)

    def rec_advance(self, dt):
        calls.append(("advance", float(dt)))
        advance(self, dt)

    mb.MujocoBackend.__init__, mb.MujocoBackend.command, mb.MujocoBackend.advance = rec_init, rec_command, rec_advance
    try:
        run()
    finally:
        mb.MujocoBackend.__init__, mb.MujocoBackend.command, mb.MujocoBackend.advance = init, command, advance
    return made, calls


def _physics_replayed(made: dict, calls: list) -> tuple[float, float]:
    """The twin's physics alone for the same episode: a fresh back-end replays the loop's
    commands and advances (one read after each), so the arm moves and touches as it did."""
    from brave_sim.backends.mujoco_backend import MujocoBackend

    backend = MujocoBackend(**made)
    seconds = sum(v for kind, v in calls if kind == "advance")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for kind, value in calls:
        if kind == "command":
            backend.command(value)
        else:
            backend.advance(value)
            backend.read()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    backend.close()
    return seconds / wall, seconds / cpu


def _eeg_parts(bundle: Path | None, n: int = 900) -> None:
    """CPU ms per decision tick (15 Hz, ~8 samples) of each part of the EEG path."""
    import numpy as np

    from brave_sim.clock import SimClock
    from brave_sim.eeg.filters import StreamingFilter
    from brave_sim.eeg.sources import make_source
    from brave_sim.interfaces import Chunk

    def per_read(monitor: bool) -> tuple[float, list]:
        clock = SimClock()
        source = make_source("synthetic", clock=clock, seed=0, monitor=monitor)
        clock.advance(0.1)
        source.read()
        chunks, cpu0 = [], time.process_time()
        for _ in range(n):
            clock.advance(1 / 15)
            chunks.append(source.read())
        return (time.process_time() - cpu0) / n * 1e3, chunks

    bare, chunks = per_read(False)
    monitored, _ = per_read(True)
    filt = StreamingFilter(125.0, 16)
    cpu0 = time.process_time()
    filtered = [Chunk(np.asarray(filt.process(c.data), np.float32), c.timestamps, {}) for c in chunks]
    filter_ms = (time.process_time() - cpu0) / n * 1e3
    line = (f"EEG path per decision (CPU ms): synthetic source {bare:.3f}, quality monitor "
            f"{monitored - bare:.3f}, streaming filter {filter_ms:.3f}")
    if bundle is not None:
        from brave_sim.decode.online import OnlineDecoder

        decoder = OnlineDecoder.from_bundle(bundle)
        cpu0 = time.process_time()
        for k, chunk in enumerate(filtered):
            decoder.push(chunk)
            decoder.decide(k / 15)
        line += f", decoder push + decide {(time.process_time() - cpu0) / n * 1e3:.3f}"
    print(line)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rerun", action="store_true", help="also write the rerun recording")
    parser.add_argument("--bundle", default=None, help="decoder bundle (default: models/default)")
    parser.add_argument("--grasp-rate", type=int, default=0, metavar="N",
                        help="instead: grasp success of the demo as shipped over seeds 0..N-1, "
                             "with and without decoder.adapt")
    args = parser.parse_args()
    try:
        import torch
        torch.set_num_threads(1)
    except ImportError:
        pass
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    from brave_sim.loop import run_episode
    from brave_sim.paths import MODELS, SCENARIOS
    from brave_sim.scenario import load_scenario

    if args.grasp_rate:
        shipped = load_scenario(SCENARIOS / "grasp_synthetic.toml").with_overrides(
            record__rerun=False, record__video=False, task__linger_s=0.0)
        for label, scenario in (("demo as shipped", shipped),
                                ("demo, decoder.adapt = true", shipped.with_overrides(decoder__adapt=True))):
            runs = [run_episode(scenario, None, seed=seed) for seed in range(args.grasp_rate)]
            print(f"{label}: {sum(r['success'] for r in runs)}/{len(runs)} grasped within "
                  f"{scenario.task.timeout_s:g} s; times "
                  f"{[r['time_to_grasp_s'] for r in runs]}; online accuracy "
                  f"{[round(r['online_accuracy'] or 0, 3) for r in runs]}; rejections "
                  f"{[r['rejections'] for r in runs]}; adaptations {[r['adaptations'] for r in runs]}")
        return
    demo = load_scenario(SCENARIOS / "grasp_synthetic.toml").with_overrides(
        task__timeout_s=60.0, task__linger_s=60.0, record__rerun=args.rerun, record__video=False)
    bundle = Path(args.bundle) if args.bundle else MODELS / "default"
    configs = []
    if (bundle / "manifest.json").exists():
        configs.append((f"real pipeline: synthetic EEG -> filters -> ICA -> bundle {bundle.name}",
                        demo.with_overrides(decoder__kind="bundle", decoder__bundle=str(bundle.resolve()))))
    else:
        print(f"(no bundle at {bundle}: the real-pipeline row is left out)")
    simulated = load_scenario(SCENARIOS / "grasp_simulated_decoder.toml").with_overrides(
        task__timeout_s=60.0, task__linger_s=60.0, record__rerun=args.rerun, record__video=False)
    configs.append(("synthetic EEG + filters, simulated decoder (model)", simulated))
    configs.append(("no EEG, simulated decoder (model)", simulated.with_overrides(eeg__source="none")))

    for _, scenario in configs:  # warm-up: imports, first calls, ONNX session
        _episode(run_episode, scenario.with_overrides(task__timeout_s=3.0, task__linger_s=0.0), 0, False)
    print(f"60 s episodes, physics_dt {demo.task.physics_dt * 1000:g} ms, control period "
          f"{demo.control.control_period_s * 1000:g} ms, {args.seeds} seed(s), one core "
          f"[goal >= 30x]; rerun={'on' if args.rerun else 'off'}")
    medians, replays = {}, []
    for label, scenario in configs:
        wall, cpu, lat50, lat99, outcome = [], [], [], [], []
        for seed in range(args.seeds):
            summary = _episode(run_episode, scenario, seed, args.rerun)
            if label.startswith("real pipeline"):  # recorded again, untimed, then replayed
                made, calls = _recorded(lambda: _episode(run_episode, scenario, seed, False))
                replays.append(_physics_replayed(made, calls)[0])
            wall.append(summary["realtime_factor"])
            cpu.append(summary["sim_time_s"] / summary["loop_cpu_s"])
            lat50.append(summary["latency_ms"]["p50"] or 0.0)
            lat99.append(summary["latency_ms"]["p99"] or 0.0)
            outcome.append(f"{'ok' if summary['success'] else 'fail'}"
                           f"@{summary['time_to_grasp_s'] or '-'}")
        print(f"{label}:\n    wall {statistics.median(wall):.1f}x (min {min(wall):.1f}x), "
              f"cpu {statistics.median(cpu):.1f}x (min {min(cpu):.1f}x); decision latency "
              f"p50 {statistics.median(lat50):.3f} ms, p99 {statistics.median(lat99):.3f} ms; "
              f"grasps {' '.join(outcome)}")
        medians[label] = statistics.median(wall)
    _eeg_parts(bundle.resolve() if (bundle / "manifest.json").exists() else None)
    alone = {}
    for dt in sorted({demo.task.physics_dt, 0.002}, reverse=True):
        wall, cpu = _physics_alone(dt)
        alone[dt] = wall
        print(f"physics alone at {dt * 1000:g} ms (MujocoBackend command/advance/read, no loop): "
              f"wall {wall:.1f}x, cpu {cpu:.1f}x")
    physics = alone[demo.task.physics_dt]
    for label, wall in medians.items():
        print(f"ratio to physics alone ({label.split(':')[0]}): {wall / physics:.2f} "
              f"({wall:.1f}x / {physics:.1f}x) [goal for the real pipeline >= 0.5]")
    if replays:
        replayed = statistics.median(replays)
        label = next(lbl for lbl in medians if lbl.startswith("real pipeline"))
        print(f"physics alone replaying the real pipeline's own episodes (same commands, the arm moving "
              f"and touching; median of {len(replays)}): wall {replayed:.1f}x; ratio of the real pipeline "
              f"to it: {medians[label] / replayed:.2f}")
    print(f"load average now: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
