"""`brave session-report DIR`: build a session folder's HTML report (brave_sim.session.report)."""
from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "session-report", help="write a session folder's report.html (mne.Report)",
        description="Build DIR/report.html from whatever the session folder holds: signal check, "
                    "calibration figures, decoder and operating point, runs. A step not done yet "
                    "is a sentence in the report.")
    parser.add_argument("folder", type=Path, metavar="DIR",
                        help="session folder (the one holding session.json), e.g. sessions/NAME")
    parser.set_defaults(func=report_command)


def report_command(args) -> int:
    import matplotlib

    matplotlib.use("Agg")  # figures go into the page, never onto a screen
    from brave_sim.session.folder import SessionFolder
    from brave_sim.session.report import build_report

    path = build_report(SessionFolder.open(args.folder))
    print(f"wrote {path}")
    return 0
