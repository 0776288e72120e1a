"""The `brave` command. Each part of the system registers its own sub-commands.

A module listed in SUBCOMMAND_MODULES exposes `register(subparsers)`, which adds parsers whose
`func(args) -> int` does the work. Bad input raises `BraveError`: one sentence, exit code 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from brave_sim.errors import BraveError

SUBCOMMAND_MODULES = (
    "brave_sim.run_cli",          # run
    "brave_sim.eeg.cli",          # synth, stream
    "brave_sim.decode.cli",       # train
    "brave_sim.session.calibrate_cli",  # calibrate
    "brave_sim.decode.evaluation.cli",  # eval
    "brave_sim.voice.cli",        # voice-eval, listen
    "brave_sim.voice.enrol_cli",  # voice-enroll
    "brave_sim.backends.cli",     # firmware
    "brave_sim.study.cli",        # sweep
    "brave_sim.session.report_cli",  # session-report
    "brave_sim.session.signal_check_cli",  # signal-check
    "brave_sim.session.cli",      # session
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="brave", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # that part is not built yet
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except BraveError as exc:
        print(f"brave: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("brave: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
