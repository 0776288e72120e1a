"""`brave calibrate`: record a cue-based session from any EEG source, then train a bundle on it
(or adapt a pretrained one with --from), and optionally set its operating point on a second
session. The recording is brave_sim.session.calibration; the training brave_sim.decode."""
from __future__ import annotations

import argparse
from pathlib import Path

from brave_sim.decode.cli import add_training_options, check_from, train_options
from brave_sim.progress import Progress
from brave_sim.session.calibration import record_calibration
from brave_sim.session.cues import CUE_KINDS, calibration_cues, default_cues, needs_wall_clock


def cmd_calibrate(args) -> int:
    """brave calibrate: record a cue session, then train a bundle on it, or with --from BUNDLE
    cue that bundle's classes and adapt it."""
    from brave_sim.decode.operating_point import check_budget

    if args.rest_false is not None:
        check_budget(args.rest_false, args.operating_trials)
    manifest = check_from(args) if args.from_bundle else None
    settings = None if manifest else train_options(args).settings()
    classes = tuple(manifest["classes"]) if manifest else ("left", "right", "idle")
    cues, wall = _cues(args)
    metadata = {"data": {"kind": "calibration session", "source": args.source,
                         "trials_per_class": args.trials, "subject": args.subject,
                         "cohort_seed": args.cohort_seed, "seed": args.seed}}
    with Progress("brave calibrate", quiet=args.quiet) as progress, \
            calibration_cues(cues, args.markers, port=args.cue_port) as observers:
        raw = record_calibration(args.source, args.trials, seed=args.seed, trial_s=args.trial_s,
                                 rest_s=args.rest_s, subject=args.subject, classes=classes,
                                 cohort_seed=args.cohort_seed, progress=progress,
                                 observers=observers, wall_clock=wall)
        if manifest:
            from brave_sim.decode.transfer_bundle import adapt_bundle

            adapt_bundle(args.from_bundle, [raw], {c: c for c in classes}, args.out, args.adapt,
                         metadata=metadata, log=(lambda m: None) if args.quiet else print)
        else:
            from brave_sim.decode.train import train_bundle

            train_bundle([raw], {c: c for c in classes}, args.out, settings, metadata=metadata,
                         progress=progress)
        if args.rest_false is not None:
            set_operating_point(args, Path(args.out), progress=progress, observers=observers,
                                wall_clock=wall)
    return 0


def _cues(args) -> tuple[str, bool]:
    """--cues (default: terminal on wall-clock sources, none on the simulated one) and whether
    a synthetic source must then run on the wall clock."""
    args.cues = getattr(args, "cues", None) or default_cues(args.source)
    args.markers, args.cue_port = getattr(args, "markers", False), getattr(args, "cue_port", 0)
    return args.cues, needs_wall_clock(args.cues, args.markers)


def set_operating_point(args, bundle: Path, log=print, progress=None, observers=None,
                        wall_clock: bool = False) -> dict:
    """A second cue-based session, not trained on, streamed through the new bundle as the loop
    does; the lowest threshold whose false movements at rest stay within --rest-false goes into
    the bundle's manifest (brave_sim.decode.operating_point). `observers`, `wall_clock`: as
    record_calibration's (the same cue display and markers as the first session)."""
    from brave_sim.decode.calibration_choices import choose_operating_point

    log(f"operating point: a second session of {args.operating_trials} cues per class")
    session = record_calibration(args.source, args.operating_trials, seed=args.seed + 1,
                                 trial_s=args.trial_s, rest_s=args.rest_s, subject=args.subject,
                                 cohort_seed=(args.cohort_seed if args.cohort_seed is not None
                                              else args.seed)
                                 if args.source.strip().lower().startswith("synthetic") else None,
                                 log=log, progress=progress, observers=observers,
                                 wall_clock=wall_clock)
    return choose_operating_point(bundle, session, args.rest_false, log=log, source=args.source,
                                  trials_per_class=args.operating_trials, session_seed=args.seed + 1)


CALIBRATE_EXAMPLE = """\
example (a simulated session of subject 3 of the study's cohort, then its operating point):
  brave calibrate --source synthetic --subject 3 --cohort-seed 7 --rest-false 0.05 --out models/s3"""


def register(subparsers) -> None:
    c = subparsers.add_parser("calibrate", help="record a cue-based left/right/rest session, then train",
                              epilog=CALIBRATE_EXAMPLE,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("--source", required=True,
                   help="EEG source: synthetic, lsl:NAME, brainflow:BOARD, replay:FILE ...")
    c.add_argument("--trials", type=int, default=10, help="trials per class")
    c.add_argument("--trial-s", type=float, default=4.0, help="seconds of imagery per cue")
    c.add_argument("--rest-s", type=float, default=2.0, help="seconds of rest after each cue")
    c.add_argument("--subject", type=int, default=0, help="synthetic subject of the cohort")
    c.add_argument("--rest-false", type=float, default=None,
                   help="after training, set the decoder's operating point on a second session: "
                        "the lowest threshold whose decisions at rest move the arm at most this "
                        "share of the time (e.g. 0.05; docs/study.md)")
    c.add_argument("--operating-trials", type=int, default=10,
                   help="with --rest-false: cues per class of that second session")
    c.add_argument("--cohort-seed", type=int, default=None,
                   help="synthetic cohort the subject belongs to (default: --seed), e.g. 7 for "
                        "the study's cohort; --seed then seeds only the session")
    c.add_argument("--cues", choices=CUE_KINDS, default=None,
                   help="how the cues are shown: a local web page (fixation, arrows, countdown, "
                        "tone), terminal lines, or none (default: terminal, none for the "
                        "simulated synthetic source; web or terminal run it on the wall clock)")
    c.add_argument("--cue-port", type=int, default=0, help="with --cues web: the page's port (0: any free)")
    c.add_argument("--markers", action="store_true",
                   help="also send the cues as an LSL marker stream 'brave-cues' for LabRecorder "
                        "or the OpenBCI GUI (docs/cue_display.md)")
    add_training_options(c)
    c.set_defaults(func=cmd_calibrate)
