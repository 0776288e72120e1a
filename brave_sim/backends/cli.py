"""`brave firmware build` and `brave firmware sim [--board mega|uno]`."""
from __future__ import annotations

import os
import signal
import sys
import threading

from brave_sim.backends.firmware_sim import BOARDS, FirmwareSim, build_firmware


def register(subparsers) -> None:
    fw = subparsers.add_parser("firmware", help="build the Arduino firmware or run it in simavr")
    sub = fw.add_subparsers(dest="firmware_command", metavar="ACTION", required=True)

    build = sub.add_parser("build", help="make -C firmware: both boards, host tests, simavr harness")
    build.set_defaults(func=_build)

    sim = sub.add_parser("sim", help="run the firmware on a simulated board; prints its pty first")
    sim.add_argument("--board", choices=BOARDS, default="mega")
    sim.add_argument("--fast", action="store_true", help="free-running time instead of real time")
    sim.add_argument("--link", help="also make this symlink to the pty (a stable port name)")
    sim.add_argument("--eeprom", help="keep the board's EEPROM (its calibration) in this file")
    sim.add_argument("--rt-priority", action="store_true",
                     help="run the simulated board SCHED_FIFO (root): a busy host then delays only "
                          "the host side of each round trip, as with a real board")
    sim.add_argument("--trace", action="store_true",
                     help="after the pty line, print every servo frame: W <sim s> <7 pulse widths in us>")
    sim.set_defaults(func=_sim)


def _build(args) -> int:
    build_firmware(quiet=False)
    return 0


def _sim(args) -> int:
    board = FirmwareSim(args.board, fast=args.fast, link=args.link, trace=args.trace, eeprom=args.eeprom,
                        rt_priority=args.rt_priority)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    board.start()
    print(board.port, flush=True)
    try:
        printed = -1.0
        while not stop.is_set() and board.running:
            stop.wait(0.2)
            if args.trace:
                for f in board.frames_since(printed + 1e-9):
                    print(f"W {f.t:.6f} " + " ".join(f"{w:.2f}" for w in f.widths_us))
                    printed = f.t
                sys.stdout.flush()
    except BrokenPipeError:  # whoever read our output went away (e.g. `| head`): just stop
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    finally:
        board.stop()
    return 0
