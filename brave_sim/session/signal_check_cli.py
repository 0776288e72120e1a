"""`brave signal-check`: check every electrode before a session; exit 0 on GO, 1 on NO-GO."""
from __future__ import annotations

import sys
from pathlib import Path

from brave_sim.errors import BraveError

EPILOG = ("Exit status: 0 GO (every channel passed), 1 NO-GO (a bad channel or an unfit stream; "
          "the reasons are printed), 2 bad input (e.g. a missing or busy board).")


def cmd_signal_check(args) -> int:
    from brave_sim.eeg.cli import brainflow_options
    from brave_sim.session.signal_check import Thresholds, run_signal_check

    kw = brainflow_options(args)
    th = Thresholds()
    if args.max_impedance_kohm is not None:
        if not args.max_impedance_kohm > 0:
            raise BraveError(f"--max-impedance-kohm must be positive, not {args.max_impedance_kohm:g}")
        th = Thresholds(impedance_kohm=args.max_impedance_kohm)
    result = run_signal_check(args.source, args.seconds, Path(args.out) if args.out else None,
                              rerun=args.rerun, source_kw=kw, impedance=not args.no_impedance,
                              thresholds=th, live=sys.stdout.isatty())
    if args.out:
        wrote = "check.json, table.txt" + (", check.rrd" if args.rerun else "")
        print(f"wrote {wrote} to {args.out}")
    return 0 if result["go"] else 1


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "signal-check", epilog=EPILOG,
        help="check every electrode (railed, flat, line noise, drift, amplitude, impedance): GO / NO-GO",
        description="Read the source for --seconds and judge every channel; on a Cyton or "
                    "Cyton+Daisy also measure each electrode's lead-off impedance.")
    p.add_argument("--source", required=True,
                   help="synthetic | replay:FILE | lsl:NAME | brainflow:BOARD (cyton_daisy, cyton, "
                        "synthetic, playback)")
    p.add_argument("--seconds", type=float, default=10.0, help="how long to read (default 10, at least 2)")
    p.add_argument("--out", default=None, help="folder for check.json, table.txt (and check.rrd)")
    p.add_argument("--rerun", action="store_true", help="also write check.rrd (traces and metrics)")
    p.add_argument("--serial-port", default=None, help="the Cyton dongle's port (brainflow:cyton*)")
    p.add_argument("--file", default=None, help="BrainFlow playback file (brainflow:playback)")
    p.add_argument("--gain", type=int, default=8, help="the Cyton gain to set and restore (default 8)")
    p.add_argument("--no-impedance", action="store_true", help="skip the Cyton's lead-off impedance")
    p.add_argument("--max-impedance-kohm", type=float, default=None,
                   help="impedance above this is bad (default: OpenBCI GUI's 750; gel caps: 10-20)")
    p.set_defaults(func=cmd_signal_check)
