"""End-to-end latency on the real parts: an EEG sample pulled from the LSL inlet -> the servo
pulse width changing on the simulated board, at 15 Hz decisions, on one core.

    .venv/bin/python benchmarks/bench_end_to_end_latency.py [--seconds 60]
        [--file ../shared/data/eeg/eegmmidb16/S002/S002R12.edf] [--bundle models/eegmmidb_cohort]

Prints figures; not a test. What runs (docs/latency.md has the definitions and the figures):

- another process: `brave stream --source replay:FILE` (the project's streamer) plays a real
  16-channel 125 Hz EEGMMIDB recording as an LSL outlet, in real time;
- this process, pinned to one core, one tick of brave_sim/loop/episode.py with the real stage objects:
  LSLSource (quality-monitored) -> StreamingFilter (the bundle's band and notch) ->
  OnlineDecoder (the bundle's ONNX member in onnxruntime + its tangent-space member) ->
  DecisionStage -> ControlStage (HITL law, ruckig) -> ArmStage -> SerialBackend (SET_TARGETS,
  waiting for the acknowledgement), every 10 ms, decisions at 15 Hz; the simulated user, voice,
  twin and recording are not on this path and are left out;
- the repository's firmware for the Mega in simavr, throttled to real time (`FirmwareSim`),
  on the other core(s), with its trace: each request's delimiter reaching the board's UART (R)
  and each servo pulse-width change read from the Timer1 compare (P).

Definition. Start: the moment the pull that returned the decision's newest sample came back
from the inlet (`LSLSource.on_pull`). Ends: (a) the decision's own command (the SET_TARGETS sent
in the same tick, after it) in the board's UART: the computational figure, host + link; (b) for
a decision whose own command moved a servo, the first pulse-width change of a moved servo after
that command reached the board whose width is that command's or a later one's (the firmware
applies its newest target at its 20 ms slew step; a servo sees a pulse every 20 ms); (c) the
pulse of the first command the decision changed (a copy of ruckig stepped toward the targets
before the decision would have given other tenths of a degree), ruckig's ramp included.
"""
from __future__ import annotations

import argparse
import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import uuid  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

WARMUP_S = 3.0  # the decoder's first window (1.2 s), ONNX's first runs, the stream settling


def _now() -> tuple[float, float]:
    """(time.monotonic(), this thread's CPU time): wall time, and the part this thread computed
    (on a shared machine wall time also counts the other processes holding the core)."""
    return time.monotonic(), time.thread_time()


class _Timed:
    """Wraps one bound method and keeps the _now() before and after its last call."""

    def __init__(self, fn):
        self.fn, self.span = fn, None

    def __call__(self, *a, **kw):
        t0 = _now()
        out = self.fn(*a, **kw)
        self.span = (t0, _now())
        return out


def _clone_smoother(smoother):
    """A copy of ruckig's state (the ruckig objects do not copy): steps like the original."""
    from brave_sim.control import TrajectorySmoother

    twin = TrajectorySmoother(smoother.limits, smoother.period_s, smoother.position)
    for name in ("current_velocity", "current_acceleration", "target_position"):
        setattr(twin._inp, name, list(getattr(smoother._inp, name)))
    twin._last_target, twin._at_rest = np.array(smoother._last_target), smoother._at_rest
    return twin


def _wait_for_stream(name: str, timeout: float = 90.0) -> None:
    import pylsl

    if not pylsl.resolve_byprop("name", name, 1, timeout):
        raise SystemExit(f"the LSL stream {name!r} did not appear within {timeout:g} s")


def _stats(ms) -> str:
    x = np.asarray(ms, float)
    if not x.size:
        return "n 0"
    p = np.percentile(x, [50, 95, 99])
    return (f"p50 {p[0]:7.3f}  p95 {p[1]:7.3f}  p99 {p[2]:7.3f}  min {x.min():7.3f}  max {x.max():7.3f} ms"
            f"  (n {x.size})")


def _run(args, sim, name: str) -> tuple[list[dict], list[tuple[float, float]], float]:
    """The loop's stages on the live parts for `args.seconds`; one record per tick."""
    from brave_sim.clock import Every, WallClock
    from brave_sim.control.designs import make_design
    from brave_sim.eeg.lsl import LSLSource
    from brave_sim.loop.arm_stage import ArmStage
    from brave_sim.loop.control_stage import ControlStage
    from brave_sim.loop.decision_stage import DecisionStage
    from brave_sim.loop.eeg_stage import EEGStage
    from brave_sim.loop.parts import (joint_limits_for, make_backend, make_controller, make_decoder,
                                      make_eeg_source, make_filter)
    from brave_sim.paths import SCENARIOS
    from brave_sim.record import EventLog
    from brave_sim.scenario import load_scenario

    sc = load_scenario(SCENARIOS / "grasp_synthetic.toml").with_overrides(
        eeg__source=f"lsl:{name}", decoder__bundle=str(Path(args.bundle).resolve()),
        record__rerun=False, record__video=False)
    clock = WallClock()
    backend = make_backend("serial", sc, 0, port=sim.port, clock=clock, shadow=False)
    source = make_eeg_source(sc, clock, 0)
    inlet = source.source if not isinstance(source, LSLSource) else source
    pulls: list[tuple[float, int]] = []
    inlet.on_pull = lambda t, n: pulls.append((t, n))
    decoder = make_decoder(sc, np.random.default_rng(0))
    filt = make_filter(sc, source, decoder)
    limits = joint_limits_for(backend)
    controller, smoother = make_controller(sc, limits, backend.read().positions)
    events = EventLog(None)
    design = make_design(sc.control, decoder, events, "latency benchmark")
    eeg_in = EEGStage(source, filt, events)
    decisions = DecisionStage(decoder, events, threshold=sc.decoder.threshold, design=design)
    control = ControlStage(controller, smoother, events, design=design)
    arm = ArmStage(backend, events)
    due = Every(1.0 / sc.control.decision_rate_hz, skip_missed=True)
    dt = sc.control.control_period_s
    read_source = source.read

    def read_and_note():                 # the newest sample's own time, for its age at the pull
        chunk = read_source()
        if chunk.n_samples:
            newest.append(clock._t0 + float(chunk.timestamps[-1]))
        return chunk

    newest: list[float] = []
    source.read = read_and_note
    filt.process = t_filter = _Timed(filt.process)
    decoder.push = t_push = _Timed(decoder.push)
    writes: list[tuple] = []
    raw_write = backend._write

    def write(ser, frame):
        t0 = _now()
        raw_write(ser, frame)
        writes.append((t0, _now()))

    backend._write = write
    ticks: list[dict] = []
    pending: list[tuple[dict, object, np.ndarray]] = []  # decisions whose effect is not seen yet
    state = arm.read()
    start = clock.now()
    while clock.now() - start < args.seconds:
        t = clock.now()
        rec = {"t": t - start, "decision": None, "k": len(ticks), "due": False}
        twin = None
        if due.due(t):
            rec["due"] = True
            before_targets, twin = controller.targets.copy(), _clone_smoother(smoother)
            n_pulls = len(pulls)
            rec["read0"] = _now()
            eeg = eeg_in.read(t)
            rec["pull"] = pulls[-1][0] if len(pulls) > n_pulls else None
            rec["sample_t"] = newest[-1] if newest else None
            rec["filter"] = t_filter.span
            t0 = _now()
            decision = decisions.decide(t, eeg, "idle", control.mode)  # pushes the chunk first
            rec["push"] = t_push.span
            rec["decide"] = (t_push.span[1], _now())
            if decision is not None:
                t0 = _now()
                control.step(decision, "idle")
                rec["step"] = (t0, _now())
                rec["decision"] = decision.label
        t0 = _now()
        targets, smoothed = control.command()
        rec["ruckig"] = (t0, _now())
        n_writes = len(writes)
        t0 = _now()
        arm.command(smoothed, dt)
        rec["arm"] = (t0, _now())
        rec["write"] = writes[n_writes] if len(writes) > n_writes else None
        # what follows is bookkeeping, outside every measured span
        rec["tenths"] = backend.mapping.to_tenths(smoothed)
        if rec["decision"] is not None:
            pending = [(rec, twin, before_targets)]  # an older one not seen by now: mixed, dropped
        for item in list(pending):       # without that decision, would this command differ?
            first, alone, old = item
            differs = np.flatnonzero(backend.mapping.to_tenths(alone.update(old)) != rec["tenths"])
            if differs.size:
                first["caused"] = (rec["k"], differs.tolist())
                pending.remove(item)
        ticks.append(rec)
        clock.sleep_until(t + dt)
        state = arm.read()
        arm.check(state, t)
    elapsed = clock.now() - start
    source.close()
    backend.close()
    return ticks, writes, elapsed


def _pulse_of(k: int, ticks: list[dict], changes, r_sim: float, moved) -> float | None:
    """Simulated time of the first pulse change of a moved servo after `r_sim` whose width is
    command k's or a later command's (None: none matched)."""
    from brave_sim.backends import protocol as p

    best = None
    for i in moved:
        widths = {float(p.pulse_us([ticks[j]["tenths"][i]])[0]) for j in range(k, min(k + 6, len(ticks)))}
        for c in changes:
            if c.servo == i and c.t > r_sim and any(abs(c.width_us - w) < 0.26 for w in widths):
                best = c.t if best is None else min(best, c.t)
                break
    return best


def main() -> None:
    from brave_sim.backends.firmware_sim import FirmwareSim, build_firmware
    from brave_sim.paths import MODELS, shared_data_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--file", default=str(shared_data_dir() / "eeg" / "eegmmidb16" / "S002" / "S002R12.edf"))
    ap.add_argument("--bundle", default=str(MODELS / "eegmmidb_cohort"))
    ap.add_argument("--priority", default="normal", choices=("normal", "rt"),
                    help="rt: the measured process and the simulated board SCHED_FIFO (root), so the "
                         "other work on a shared machine does not preempt them")
    args = ap.parse_args()
    cores = sorted(os.sched_getaffinity(0))
    mine, others = {cores[0]}, set(cores[1:]) or {cores[0]}
    build_firmware()
    name = f"brave-latency-{uuid.uuid4().hex[:8]}"
    streamer = subprocess.Popen(
        [sys.executable, "-m", "brave_sim.cli", "stream", "--source", f"replay:{args.file}",
         "--name", name, "--duration", str(args.seconds + 120)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=dict(os.environ))
    os.sched_setaffinity(streamer.pid, others)
    try:
        with FirmwareSim("mega", build=False, rt_priority=args.priority == "rt") as sim:
            os.sched_setaffinity(sim._proc.pid, others)
            os.sched_setaffinity(0, mine)
            if args.priority == "rt":
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            try:
                import torch
                torch.set_num_threads(1)
            except ImportError:
                pass
            _wait_for_stream(name)
            load0 = os.getloadavg()
            ticks, writes, elapsed = _run(args, sim, name)
            load1 = os.getloadavg()
            sim.settle(0.1)
            delims = list(sim.delimiters)
            requests, _ = sim.uart_walls(0.0)
            changes, zero = list(sim.pulse_changes), sim.wall_zero
    finally:
        streamer.terminate()
        streamer.wait(timeout=10)
    _report(args, ticks, writes, delims, requests, changes, zero, elapsed, load0, load1, mine)


def _report(args, ticks, writes, delims, requests, changes, zero, elapsed, load0, load1, mine) -> None:
    # each write -> the first request delimiter the board's UART got after it began (wall time)
    board_of, j = {}, 0
    for w0, w1 in writes:
        while j < len(requests) and requests[j] < w0[0]:
            j += 1
        if j < len(requests):
            board_of[(w0, w1)] = (requests[j], delims[j])
            j += 1
    decided = [k for k, r in enumerate(ticks) if r["decision"] is not None and r["t"] >= WARMUP_S]
    wall = {key: [] for key in ("pull", "quality", "filter", "push", "decide", "step", "ruckig", "encode",
                                "host", "link", "ack", "computational", "board", "pulse", "ramp", "caused", "age")}
    cpu = {key: [] for key in ("filter", "push", "decide", "step", "ruckig", "host")}
    moved_n = matched_n = caused_n = caused_matched = 0
    labels: dict[str, int] = {}

    def span(key, a, b):
        wall[key].append((b[0] - a[0]) * 1e3)
        if key in cpu:
            cpu[key].append((b[1] - a[1]) * 1e3)

    for k in decided:
        r = ticks[k]
        labels[r["decision"]] = labels.get(r["decision"], 0) + 1
        if r["pull"] is None or r["write"] is None:
            continue
        pull = (r["pull"], None)
        if r["sample_t"] is not None:
            wall["age"].append((r["pull"] - r["sample_t"]) * 1e3)
        wall["pull"].append((r["pull"] - r["read0"][0]) * 1e3)
        wall["quality"].append((r["filter"][0][0] - r["pull"]) * 1e3)
        span("filter", *r["filter"])
        span("push", *r["push"])
        span("decide", *r["decide"])
        span("step", *r["step"])
        span("ruckig", *r["ruckig"])
        wall["encode"].append((r["write"][0][0] - r["arm"][0][0]) * 1e3)
        wall["host"].append((r["write"][0][0] - r["pull"]) * 1e3)
        cpu["host"].append((r["write"][0][1] - r["read0"][1]) * 1e3)
        wall["ack"].append((r["arm"][1][0] - r["write"][0][0]) * 1e3)
        got = board_of.get(r["write"])
        if got is None:
            continue
        r_wall, r_sim = got
        wall["link"].append((r_wall - r["write"][0][0]) * 1e3)
        wall["computational"].append((r_wall - pull[0]) * 1e3)
        moved = [i for i in range(7) if r["tenths"][i] != ticks[k - 1]["tenths"][i]]
        if moved:
            moved_n += 1
            t_pulse = _pulse_of(k, ticks, changes, r_sim, moved)
            if t_pulse is not None and zero is not None:
                matched_n += 1
                wall["board"].append((zero + t_pulse - r_wall) * 1e3)
                wall["pulse"].append((zero + t_pulse - pull[0]) * 1e3)
        if "caused" in r:                 # the first command this decision changed, and its pulse
            caused_n += 1
            kc, servos = r["caused"]
            c = ticks[kc]
            got = board_of.get(c["write"]) if c["write"] is not None else None
            t_pulse = _pulse_of(kc, ticks, changes, got[1], servos) if got else None
            if t_pulse is not None and zero is not None:
                caused_matched += 1
                wall["ramp"].append((c["write"][0][0] - r["write"][0][0]) * 1e3)
                wall["caused"].append((zero + t_pulse - pull[0]) * 1e3)
    n_dec = sum(1 for r in ticks if r["decision"] is not None)
    print(f"end-to-end latency on the real parts: {args.seconds:g} s of {Path(args.file).name} over LSL "
          f"(another process), bundle {Path(args.bundle).name} (onnxruntime 1 thread), firmware for the "
          f"Mega in simavr in real time ({args.priority} priority); measured process pinned to core "
          f"{sorted(mine)}, nice {os.nice(0)}")
    print(f"load average {load0[0]:.2f} before, {load1[0]:.2f} after, on {os.cpu_count()} cores")
    print(f"decisions: {n_dec} in {elapsed:.1f} s = {n_dec / elapsed:.2f} Hz (asked 15 Hz); after the "
          f"{WARMUP_S:g} s warm-up {len(decided)} = {len(decided) / (elapsed - WARMUP_S):.2f} Hz: {labels}; "
          f"control ticks {len(ticks)} "
          f"({len(ticks) / elapsed:.1f} Hz, asked 100 Hz)")
    gaps = np.diff([r["t"] for r in ticks]) * 1e3
    print(f"control tick to tick (wall): {_stats(gaps)}; gaps of a whole decision period or more: "
          f"{int(np.sum(gaps >= 1e3 / 15))}")
    idle_due = [r for r in ticks if r["due"] and r["decision"] is None]
    print(f"decision ticks due {sum(r['due'] for r in ticks)}, without a decision {len(idle_due)} "
          f"({sum(r['pull'] is None for r in idle_due)} of them had pulled no new sample)")
    print(f"decisions whose own command moved a servo: {moved_n}, its pulse change found: {matched_n}; "
          f"decisions that changed a later command before the next decision: {caused_n}, pulse found: "
          f"{caused_matched}")
    rows = [("pull (inlet pull_chunk returned)", "pull"), ("source: units, quality check", "quality"),
            ("streaming filter", "filter"), ("decoder push (ICA, buffer)", "push"),
            ("decision (decoder: ONNX + ts; DecisionStage)", "decide"), ("HITL control law", "step"),
            ("ruckig smoothing", "ruckig"), ("SET_TARGETS encoded, to the write", "encode"),
            ("END TO END, host: sample pulled -> command write", "host"),
            ("write -> in the board's UART (pty, simulator)", "link"),
            ("END TO END, computational: pulled -> in the board", "computational"),
            ("write -> acknowledgement decoded (round trip)", "ack"),
            ("board: in its UART -> pulse width changed", "board"),
            ("END TO END, to the pulse: pulled -> pulse changed", "pulse"),
            ("ruckig ramp: its own command -> first one it changed", "ramp"),
            ("END TO END, to the pulse it caused (ramp included)", "caused")]
    print(f"  {'wall time, ms':<54} (CPU time of this thread beside it where it is the host's)")
    print(f"  {'(before the start) newest sample: its time -> pulled':<54} {_stats(wall['age'])}")
    for label, key in rows:
        print(f"  {label:<54} {_stats(wall[key])}")
        if key in cpu:
            print(f"  {'   CPU':<54} {_stats(cpu[key])}")
    print("goal: computational end-to-end p99 <= 15 ms on one core (the pulse rows add the firmware's "
          "20 ms slew step and the servo's 20 ms frame; the ramp row ruckig's jerk limit)")


if __name__ == "__main__":
    main()
