"""`brave session`: a new wearer's guided flow, every step also a sub-command, all in one folder
(sessions/<name>/). `new` stores the source and the options; `resume` runs what is left."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from brave_sim.progress import Progress, add_quiet_flag
from brave_sim.session.folder import DEFAULT_ROOT, STEPS, SessionFolder

EXAMPLE = """\
a wearer's session, one command per step (or `resume` for all that is left):
  brave session new ana --source brainflow:cyton_daisy,serial_port=/dev/ttyUSB0
  brave session check ana            # electrodes: go / no-go per channel
  brave session calibrate ana        # cues; EEG and markers on disk as they arrive
  brave session train ana            # the cohort decoder adapted (or trained from scratch)
  brave session operating-point ana  # a second cue session sets the threshold
  brave session enrol ana --voice-words marvin=grip --voice-clips clips/   (optional)
  brave session run ana --backend serial --port /dev/ttyACM0
  brave session report ana           # sessions/ana/report.html
  brave session status ana"""

#: per-step options (flag -> (type or choices, help)); `new` takes them all and stores them
STEP_OPTIONS = {
    "check": {"--check-seconds": (float, "seconds of signal the check looks at"),
              "--accept-no-go": (bool, "go on after a no-go (the operator's call, recorded)")},
    "calibrate": {"--trials": (int, "cues per class"),
                  "--trial-s": (float, "seconds of imagery per cue"),
                  "--rest-s": (float, "seconds of rest after each cue"),
                  "--cues": (("web", "terminal", "none"), "how the wearer sees the cues"),
                  "--cue-wait-s": (float, "--cues web: seconds to wait for the page to open"),
                  "--no-lsl-markers": (bool, "do not publish the cues as the LSL stream brave-cues"),
                  "--classes": (str, "classes to cue (default: the cohort decoder's where the "
                                     "montage fits, else left,right,idle)"),
                  "--subject": (int, "synthetic source: member of the cohort"),
                  "--seed": (int, "seed of the cue order (and a synthetic source)")},
    "train": {"--cohort": (str, "pretrained bundle to adapt where montage, rate and classes "
                                "match (default models/eegmmidb_cohort; none: never)"),
              "--adapt": (str, "adaptation method (brave_sim.decode.transfer)"),
              "--train-options": (str, "training from scratch: `brave train`'s options as "
                                       "NAME=VALUE words, e.g. 'epochs=10 members=cnn,ts "
                                       "ica=false'")},
    "operating-point": {"--operating-trials": (int, "cues per class of the second session"),
                        "--rest-false": (float, "share of rest decisions allowed to move the arm")},
    "enrol": {"--voice-words": (str, "words to enrol, e.g. marvin=grip,sheila=open"),
              "--voice-clips": (str, "folder of word folders DIR/<word>/*.wav"),
              "--mic": (bool, "record the clips from the microphone"),
              "--takes": (int, "--mic: clips per word")},
    "run": {"--scenario": (str, "scenario TOML (default scenarios/grasp_synthetic.toml); its EEG "
                                "and decoder become the session's"),
            "--backend": (("sim", "serial"), "sim (the MuJoCo twin) or serial (the arm)"),
            "--port": (str, "serial port of the arm"),
            "--run-seed": (int, "episode seed (default: the scenario's)"),
            "--timeout-s": (float, "episode time limit (default: the scenario's)")},
    "report": {},
}


def _add_step_options(p, steps) -> None:
    for step in steps:
        for flag, (kind, text) in STEP_OPTIONS[step].items():
            if kind is bool:
                p.add_argument(flag, action="store_true", default=None, help=text)
            elif isinstance(kind, tuple):
                p.add_argument(flag, choices=kind, default=None, help=text)
            else:
                p.add_argument(flag, type=kind, default=None, help=text)


def _overrides(args) -> dict:
    """The step options given on the command line, as SessionOptions fields."""
    out = {}
    for flags in STEP_OPTIONS.values():
        for flag in flags:
            key = flag.lstrip("-").replace("-", "_")
            value = getattr(args, key, None)
            if value is None:
                continue
            if key == "no_lsl_markers":
                key, value = "lsl_markers", not value
            out[key] = value
    return out


def register(subparsers) -> None:
    from brave_sim.session.flow import WITH_PROGRESS

    p = subparsers.add_parser("session", help="a wearer's guided session: check, calibrate, train, "
                                              "operating point, voice, run, report",
                              description=__doc__.splitlines()[0], epilog=EXAMPLE,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="session_command", metavar="STEP", required=True)

    new = sub.add_parser("new", help="start a session folder for a wearer and an EEG source")
    new.add_argument("name")
    new.add_argument("--source", required=True,
                     help="EEG source: brainflow:BOARD[,serial_port=...,file=...], lsl:NAME, synthetic ...")
    _add_root(new)
    _add_step_options(new, STEP_OPTIONS)
    new.set_defaults(func=cmd_new)

    status = sub.add_parser("status", help="the session's steps: done, failed or to do")
    status.add_argument("name")
    _add_root(status)
    status.set_defaults(func=cmd_status)

    resume = sub.add_parser("resume", help="run the steps not done yet, in order, then the report")
    resume.add_argument("name")
    _add_root(resume)
    add_quiet_flag(resume)
    resume.set_defaults(func=cmd_resume)

    for step in (*STEPS, "report"):
        s = sub.add_parser(step, help=f"the {step} step alone")
        s.add_argument("name")
        _add_root(s)
        _add_step_options(s, [step])
        if step == "check":
            s.add_argument("--rerun", action="store_true", help="also a live view (check.rrd)")
        if step in WITH_PROGRESS:
            add_quiet_flag(s)
        s.set_defaults(func=cmd_step, step=step)


def _add_root(p) -> None:
    p.add_argument("--root", type=Path, default=DEFAULT_ROOT,
                   help=f"folder of the sessions (default {DEFAULT_ROOT}/)")


def cmd_new(args) -> int:
    from brave_sim.session.flow import probe_source
    from brave_sim.session.options import SessionOptions

    opts = SessionOptions(**_overrides(args))
    ch_names, sfreq = probe_source(args.source, opts.seed, opts.subject)
    folder = SessionFolder.create(args.name, source=args.source, ch_names=ch_names, sfreq=sfreq,
                                  root=args.root, extra={"options": opts.stored()})
    print(f"session {folder.name} in {folder.path}: {len(ch_names)} channels at {sfreq:g} Hz "
          f"({', '.join(ch_names[:4])}...); next: brave session check {folder.name}")
    return 0


def cmd_status(args) -> int:
    print(status_table(SessionFolder.open(args.name, args.root)))
    return 0


def status_table(folder: SessionFolder) -> str:
    """One row per step: its last status, when, and what it said."""
    from brave_sim.session.flow import FLOW

    rows = [f"session {folder.name} ({folder.path}), source {folder.meta['source']}, "
            f"{len(folder.ch_names)} channels at {folder.sfreq:g} Hz"]
    for step in FLOW:
        last = folder.last(step, status=None)
        if last is None:
            rows.append(f"  {step:<16} to do")
            continue
        said = last["summary"].get("reason") if last["status"] == "failed" else \
            ", ".join(f"{k} {v}" for k, v in last["summary"].items()
                      if not isinstance(v, (dict, list)) and v is not None)
        rows.append(f"  {step:<16} {last['status']:<6} {last['at']}  {said or ''}".rstrip())
    nxt = folder.next_step()
    rows.append(f"next: brave session {nxt} {folder.name}" if nxt else
                f"all steps done; the report: brave session report {folder.name}")
    return "\n".join(rows)


def cmd_resume(args) -> int:
    from brave_sim.session.flow import resume
    from brave_sim.session.options import SessionOptions

    folder = SessionFolder.open(args.name, args.root)
    with Progress(f"brave session resume {folder.name}", quiet=args.quiet) as progress:
        ran = resume(folder, SessionOptions.of(folder), progress=progress)
    print(f"session {folder.name}: ran {', '.join(ran)}")
    run = folder.last("run")
    if run is not None and not run["summary"].get("success"):
        # as `brave run` and `brave session run`: the episode ran, the grasp was not completed
        why = run["summary"].get("reason")
        print(f"session {folder.name}: the run in {run['outputs'].get('run', 'runs/')} did not grasp"
              f"{f' ({why})' if why else ''}; try again with `brave session run {folder.name}`.",
              file=sys.stderr)
        return 1
    return 0


def cmd_step(args) -> int:
    from brave_sim.session.flow import run_step
    from brave_sim.session.options import SessionOptions

    folder = SessionFolder.open(args.name, args.root)
    opts = SessionOptions.of(folder, **_overrides(args))
    kw = {"rerun": args.rerun} if args.step == "check" else {}
    with Progress(f"brave session {args.step}", quiet=getattr(args, "quiet", True)) as progress:
        run_step(args.step, folder, opts, progress=progress, **kw)
    if args.step == "run" and not folder.last("run")["summary"].get("success"):
        return 1   # as `brave run`: the episode ran, the grasp was not completed
    return 0
