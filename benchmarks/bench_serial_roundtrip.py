"""Round trip host -> firmware -> acknowledgement at 115200 baud, the compiled firmware in
simavr throttled to real time: p50/p99, and the highest sustained SET_TARGETS rate.

    .venv/bin/python benchmarks/bench_serial_roundtrip.py [--board mega|uno] [--n 500]
        [--repeat 3] [--board-priority normal|rt]

Prints figures; not a test. The wire alone costs (request + reply bytes) x 10 bits / baud;
the simulator's UART at UBRR 16 with U2X runs at 117647 baud, as the real board does.
`--repeat` measures the round trip that many times (each `--n` frames) on the same board and
prints each run with the host's load average then. `--board-priority rt` runs the simulated
board SCHED_FIFO (root only): a real board has a CPU of its own, and on a host shared with
other work this separates the host's own jitter from the simulator being descheduled.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from brave_sim.backends import protocol as p
from brave_sim.backends.firmware_sim import FirmwareSim, build_firmware
from brave_sim.backends.serial_backend import SerialBackend

BAUD_ON_BOARD = 16e6 / (8 * (16 + 1))   # 115200 requested: UBRR 16, double speed


def round_trips(backend: SerialBackend, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Round trips (ms) and their (start, end) host times (time.monotonic(), s)."""
    spans = []
    rng = np.random.default_rng(0)
    for _ in range(n):
        tenths = rng.integers(300, 1500, size=7)
        t0 = time.monotonic()
        reply = backend._exchange(lambda seq: p.set_targets(seq, tenths))
        if isinstance(reply, p.Telemetry):
            spans.append((t0, time.monotonic()))
    spans = np.asarray(spans)
    return (spans[:, 1] - spans[:, 0]) * 1e3, spans


def split(sim: FirmwareSim, since: float, spans: np.ndarray) -> str:
    """Where the wall time of each round trip went: host write -> request in the simulated UART,
    -> reply out of it (the simulated board, in wall time), -> reply decoded on the host."""
    sim.settle(0.03)                                  # the trace comes in 10 ms batches
    requests, replies = (np.asarray(w[-len(spans):]) for w in sim.uart_walls(since))
    if len(requests) != len(spans) or len(replies) != len(spans) or np.any(requests > replies):
        return "  (no split: the trace does not pair up with the round trips)"
    parts = np.stack([requests - spans[:, 0], replies - requests, spans[:, 1] - replies]) * 1e3
    names = ("host write -> request in the UART", "board (wall time)", "reply out -> host decoded")
    return "\n".join(f"  {name}: p50 {np.percentile(x, 50):.2f} ms, p99 {np.percentile(x, 99):.2f} ms"
                     for name, x in zip(names, parts))


def sustained(backend: SerialBackend, rate_hz: float, seconds: float = 3.0) -> tuple[float, int, int]:
    """Send SET_TARGETS at `rate_hz` without waiting for each ack; count the acks that come back."""
    ser, reader = backend._serial, p.FrameReader()
    sent, acked, seq = 0, 0, 0
    period = 1.0 / rate_hz
    start = time.perf_counter()
    next_send = start
    while time.perf_counter() - start < seconds:
        now = time.perf_counter()
        if now >= next_send:
            seq = (seq + 1) & 0xFF
            ser.write(p.set_targets(seq, [900] * 7))
            sent += 1
            next_send += period
        data = backend._read_some(max(0.0, min(next_send - time.perf_counter(), 0.002)))
        acked += sum(1 for f in reader.feed(data) if f.type == p.TELEMETRY)
    end = time.perf_counter() + 0.1
    while time.perf_counter() < end:
        acked += sum(1 for f in reader.feed(backend._read_some(0.01)) if f.type == p.TELEMETRY)
    return sent / seconds, sent, acked


def watchdog_latency(sim: FirmwareSim, backend: SerialBackend) -> float:
    for _ in range(10):
        backend.command(np.zeros(7))
        time.sleep(0.02)
    edges = len(sim.led_edges())
    sim.settle(0.8)
    trip = next(t for t, v in sim.led_edges()[edges:] if v == 1)
    return (trip - max(t for t in sim.delimiters if t < trip)) * 1e3


def pulse_errors(sim: FirmwareSim, backend: SerialBackend) -> np.ndarray:
    """|measured - expected| pulse width (us) over every frame once each pose has settled."""
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(8):
        tenths = rng.integers(250, 1550, size=7)
        for _ in range(30):                          # 0.6 s: every servo reaches its target
            backend._exchange(lambda seq: p.set_targets(seq, tenths))
            time.sleep(0.02)
        t0 = sim.sim_time
        sim.settle(0.2)
        frames = np.array([f.widths_us for f in sim.frames_since(t0)])
        errors.append(np.abs(frames - p.pulse_us(tenths)).ravel())
    return np.concatenate(errors)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", default="mega", choices=("mega", "uno"))
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--board-priority", default="normal", choices=("normal", "rt"))
    args = ap.parse_args()
    build_firmware()
    request = len(p.set_targets(1, [900] * 7))
    reply = len(p.encode_frame(p.TELEMETRY, 1, bytes(p.TELEMETRY_BODY_LEN)))
    wire_ms = (request + reply) * 10 / BAUD_ON_BOARD * 1e3
    print(f"board {args.board}, 115200 baud ({BAUD_ON_BOARD:.0f} on the board), simulator throttled "
          f"to real time, protocol {p.PROTOCOL_VERSION}, simulated board at {args.board_priority} priority")
    print(f"frame sizes: SET_TARGETS {request} B, TELEMETRY {reply} B; wire time alone {wire_ms:.2f} ms")
    with FirmwareSim(args.board, build=False, rt_priority=args.board_priority == "rt") as sim:
        backend = SerialBackend(sim.port, timeout=0.1)
        p99s = []
        for run in range(args.repeat):
            load = os.getloadavg()
            wall0, sim0 = time.monotonic(), sim.sim_time
            rtt, spans = round_trips(backend, args.n)
            factor = (sim.sim_time - sim0) / (time.monotonic() - wall0)
            board_side = np.asarray(sim.firmware_round_trips(since=sim0)) * 1e3
            p99s.append(np.percentile(rtt, 99))
            print(f"run {run + 1}: round trip over {rtt.size} SET_TARGETS: p50 {np.percentile(rtt, 50):.2f} ms, "
                  f"p99 {p99s[-1]:.2f} ms, max {rtt.max():.2f} ms (goal p99 < 5 ms); "
                  f"load average {load[0]:.2f} on {os.cpu_count()} cores; simulated/wall time {factor:.2f}")
            print(f"  board side of it (simulated time, request delimiter in -> reply delimiter out): "
                  f"p50 {np.percentile(board_side, 50):.2f} ms, p99 {np.percentile(board_side, 99):.2f} ms, "
                  f"max {board_side.max():.2f} ms over {board_side.size}")
            print(split(sim, sim0, spans))
        if args.repeat > 1:
            print(f"p99 over the {args.repeat} runs: " + ", ".join(f"{v:.2f}" for v in p99s) + " ms")
        print(f"closed-loop rate (one request in flight): {1e3 / rtt.mean():.0f} frames/s")
        best = None
        for rate in (50, 100, 200, 300, 400, 500):
            achieved, sent, acked = sustained(backend, rate)
            ok = acked >= 0.99 * sent
            print(f"  pipelined at {rate:3d}/s: sent {sent}, acknowledged {acked} ({100 * acked / sent:.1f} %)")
            if ok:
                best = rate
        print(f"highest sustained target rate with >= 99 % acknowledged: {best} frames/s (goal >= 50)")
        err = pulse_errors(sim, backend)
        print(f"servo pulse width vs commanded angle over {err.size} pulses: median error "
              f"{np.median(err):.2f} us, p99 {np.percentile(err, 99):.2f} us, max {err.max():.2f} us")
        print(f"watchdog: trips {watchdog_latency(sim, backend):.1f} ms after the last frame "
              f"(simulated time; spec 500 +- 50 ms)")
        backend.close()


if __name__ == "__main__":
    main()
