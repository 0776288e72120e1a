"""`brave train` (from recordings or a synthetic cohort) and `brave calibrate` (a cue-based session
from any EEG source, then training). Both write a decoder bundle."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from brave_sim.decode.members import BUNDLED_MEMBERS, GRAPH_MEMBERS, MEMBER_NAMES
from brave_sim.errors import BraveError
from brave_sim.progress import Progress, add_quiet_flag, tasks_of
from brave_sim.session.cues import CUE_KINDS, calibration_cues, default_cues, needs_wall_clock
from brave_sim.session.observers import notify

MEMBERS_HELP = (f"comma-separated subset of {','.join(BUNDLED_MEMBERS)} (default: "
                f"{','.join(MEMBER_NAMES)}, stacked; ts = tangent space + LR, run beside the ONNX graph)")


def _add_training_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="bundle folder to write, e.g. models/NAME")
    p.add_argument("--members", default=",".join(MEMBER_NAMES), help=MEMBERS_HELP)
    p.add_argument("--epochs", type=int, default=30, help="training epochs of the nets")
    p.add_argument("--align", choices=("none", "euclidean"), default="none",
                   help="per-subject Euclidean alignment of the windows")
    p.add_argument("--band", default="8,30", help="decoder band-pass LOW,HIGH in Hz (causal)")
    p.add_argument("--notch", type=float, default=50.0, help="mains notch in Hz (0: none)")
    p.add_argument("--no-ica", action="store_true", help="skip ICA artifact removal")
    p.add_argument("--window", type=int, default=150, help="window length in samples")
    p.add_argument("--step", type=int, default=25, help="step between training windows")
    p.add_argument("--tmin", type=float, default=0.5,
                   help="seconds after each cue where training windows start (0 for whole 4 s trials)")
    p.add_argument("--val-fraction", type=float, default=0.0,
                   help="early stopping: hold out this share of the training subjects (0: off; "
                        "--epochs is then the maximum)")
    p.add_argument("--patience", type=int, default=None,
                   help="early stopping: epochs without validation improvement before stopping")
    p.add_argument("--stack-cv", choices=("trial", "subject"), default="trial",
                   help="stacking folds of whole trials or whole subjects")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--from", dest="from_bundle", metavar="BUNDLE",
                   help="adapt this pretrained bundle (e.g. models/eegmmidb_cohort) to the session "
                        "instead of training from scratch; the bundle's own filters, window and "
                        "members are used and the training options above are ignored")
    p.add_argument("--adapt", default="recentre_meta",
                   help="with --from: none, recentre, recentre_meta (default) or recentre_finetune "
                        "(brave_sim.decode.transfer)")
    add_quiet_flag(p)


def _check_from(args):
    """--from BUNDLE: the bundle is verified and the method known before anything is recorded."""
    from brave_sim.decode.bundle import verify_bundle
    from brave_sim.decode.transfer import check_method

    check_method(args.adapt)
    return verify_bundle(args.from_bundle)


def _settings(args):
    from brave_sim.decode.train import TrainSettings

    members = tuple(m.strip() for m in args.members.split(",") if m.strip())
    bad = [m for m in members if m not in BUNDLED_MEMBERS]
    if bad or not any(m in GRAPH_MEMBERS for m in members):
        raise BraveError(f"--members {args.members!r} must name some of {', '.join(BUNDLED_MEMBERS)} "
                         f"(ts only beside another member).")
    try:
        lo, hi = (float(v) for v in args.band.split(","))
    except ValueError:
        raise BraveError(f"--band {args.band!r} is not LOW,HIGH in Hz, e.g. 8,30.") from None
    if not 0 < lo < hi:
        raise BraveError(f"--band {args.band!r} needs 0 < LOW < HIGH.")
    if args.epochs < 1 or args.window < 16 or args.step < 1:
        raise BraveError("--epochs, --window (>= 16) and --step must be positive.")
    if not 0.0 <= args.val_fraction < 0.5 or args.tmin < 0 or (args.patience is not None
                                                               and args.patience < 1):
        raise BraveError("--val-fraction must be in [0, 0.5), --tmin >= 0 and --patience >= 1.")
    ensemble = {"members": members, "epochs": args.epochs,
                "align": None if args.align == "none" else args.align, "random_state": args.seed}
    if args.val_fraction > 0:
        ensemble.update(val_fraction=args.val_fraction, patience=args.patience)
    if args.stack_cv != "trial":
        ensemble["stack_cv"] = args.stack_cv
    return TrainSettings(band=(lo, hi), notch=args.notch or None, ica=not args.no_ica,
                         window=args.window, step=args.step, tmin=args.tmin, ensemble=ensemble)


def cmd_train(args) -> int:
    from brave_sim.decode.train import synthetic_raws, train_bundle

    if args.from_bundle:
        return _train_from(args)
    settings = _settings(args)
    if args.synthetic_subjects:
        if args.files:
            raise BraveError("give either --files or --synthetic-subjects, not both.")
        raws = synthetic_raws(args.synthetic_subjects, args.trials, args.seed)
        test = synthetic_raws(args.test_subjects, args.trials, args.seed,
                              first_subject=args.synthetic_subjects) if args.test_subjects else None
        event_map = {"left": "left", "right": "right", "idle": "idle"}
        subjects = None
        data = {"kind": "synthetic cohort (brave_sim.eeg.synthetic)", "seed": args.seed,
                "train_subjects": args.synthetic_subjects, "test_subjects": args.test_subjects,
                "trials_per_class": args.trials}
    else:
        if not args.files:
            raise BraveError("give recordings with --files (or --synthetic-subjects N).")
        if not args.events:
            raise BraveError("--events is needed with --files, e.g. T1=left,T2=right,T0=rest.")
        from brave_sim.decode.datasets import expand_paths, parse_event_map, subject_of
        from brave_sim.eeg.recordings import load_recording

        event_map = parse_event_map(args.events)
        files = expand_paths(args.files)
        raws = [load_recording(f) for f in files]
        subjects = [subject_of(Path(f)) for f in files]
        test = None
        data = {"kind": "recordings", "files": [str(f) for f in files]}
    with Progress("brave train", quiet=args.quiet) as progress:
        train_bundle(raws, event_map, args.out, settings, test_raws=test, subjects=subjects,
                     metadata={"data": data}, progress=progress)
    return 0


def _train_from(args) -> int:
    """brave train --from BUNDLE --files ...: the files are one wearer's calibration session."""
    from brave_sim.decode.datasets import expand_paths, parse_event_map
    from brave_sim.decode.transfer_bundle import adapt_bundle
    from brave_sim.eeg.recordings import load_recording

    _check_from(args)
    if args.synthetic_subjects or not args.files or not args.events:
        raise BraveError("--from needs --files (the wearer's recordings) and --events, not "
                         "--synthetic-subjects.")
    event_map = parse_event_map(args.events)
    files = expand_paths(args.files)
    raws = [load_recording(f) for f in files]
    adapt_bundle(args.from_bundle, raws, event_map, args.out, args.adapt,
                 subjects=["wearer"] * len(raws),
                 metadata={"data": {"kind": "recordings", "files": [str(f) for f in files]}},
                 log=(lambda m: None) if args.quiet else print)
    return 0


def cmd_calibrate(args) -> int:
    """brave calibrate: record a cue session, then train a bundle on it, or with --from BUNDLE
    cue that bundle's classes and adapt it."""
    from brave_sim.decode.operating_point import check_budget

    if args.rest_false is not None:
        check_budget(args.rest_false, args.operating_trials)
    manifest = _check_from(args) if args.from_bundle else None
    settings = None if manifest else _settings(args)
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


def choose_operating_point(bundle: Path, session, rest_false: float, log=print, **about) -> dict:
    """Stream the recorded `session` (MNE Raw) through `bundle`, write the pick into it."""
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session, tradeoff, write_operating_point

    rows = tradeoff(stream_session(OnlineDecoder.from_bundle(bundle), session))
    pick = write_operating_point(bundle, rows, rest_false, **about)
    log(f"operating point: threshold {pick['threshold']} (rest decisions that move "
        f"{pick['rest_false_movement']:.1%}, imagery decisions followed {pick['imagery_recall']:.1%}"
        f"{'' if pick['within_budget'] else '; no threshold was within the budget: the strictest'})")
    return pick


def record_calibration(spec: str, n_trials: int, seed: int = 0, trial_s: float = 4.0,
                       rest_s: float = 2.0, subject: int = 0, classes=("left", "right", "idle"),
                       log=print, cohort_seed: int | None = None, progress=None,
                       observers=None, wall_clock: bool = False, stall_s: float = 3.0):
    """Run a cue-based session on the source `spec`; return it as an annotated MNE Raw (volts).

    An intent-driven source (synthetic) is told each cue and runs on simulated time, or on wall
    time with `wall_clock` (so a person or a browser can follow its cues); any other source (LSL,
    BrainFlow, replay) runs on wall time. `progress` (brave_sim.progress, None: silent) counts
    the cues. `observers` (brave_sim.session.observers.CalibrationObserver) see the schedule,
    every chunk and cue; None: the cues printed through `log` on wall time (TerminalCues), none
    on simulated time. A source that sends nothing for `stall_s` seconds of its clock stops it
    (BraveError, naming where observers with a `kept` path keep the recording).
    """
    import mne

    from brave_sim.clock import SimClock, WallClock
    from brave_sim.eeg import make_source
    from brave_sim.eeg.synthetic import calibration_schedule
    from brave_sim.interfaces import IntentDriven

    if n_trials < 2:
        raise BraveError("--trials must be at least 2 per class.")
    synthetic = spec.strip().lower().startswith("synthetic")
    simulated = synthetic and not wall_clock
    clock = SimClock() if simulated else WallClock()
    if observers is None:
        from brave_sim.session.markers import TerminalCues

        observers = [] if simulated else [TerminalCues(log)]
    options = {}
    if synthetic and cohort_seed is not None:
        from brave_sim.eeg.synthetic import cohort_member

        options["params"] = cohort_member(subject, cohort_seed)
    elif cohort_seed is not None:
        raise BraveError("--cohort-seed applies to the synthetic source only.")
    source = make_source(spec, clock, seed=seed, subject=subject, **options)
    try:
        sfreq = float(source.info.sfreq)
        _, trials = calibration_schedule(n_trials, classes, seed, sfreq, trial_s, rest_s)
        driven = isinstance(source, IntentDriven)
        chunks, stamps, cue_times = [], [], []
        t_start = clock.now()
        stall = _Stall(t_start, stall_s)
        notify(observers, "on_start", ch_names=list(source.info.ch_names), sfreq=sfreq,
               trials=list(trials), trial_s=trial_s, rest_s=rest_s, t_start=t_start)
        task = tasks_of(progress).task(len(trials), f"recording: cue 1/{len(trials)}")
        for onset, label in trials + [(trials[-1][0] + trial_s + rest_s, None)]:
            _run_until(clock, source, t_start + onset, chunks, stamps, simulated, observers, stall)
            if label is None:
                break
            if cue_times:
                task.advance(description=f"recording: cue {len(cue_times) + 1}/{len(trials)} ({label})")
            cue_times.append((clock.now(), label))
            notify(observers, "on_cue", clock.now(), label, trial_s)
            if driven:
                source.set_intent(label)
            _run_until(clock, source, t_start + onset + trial_s, chunks, stamps, simulated, observers,
                       stall)
            if driven:
                source.set_intent("idle")
            notify(observers, "on_rest", clock.now())
        task.advance(description="recording")
        task.close()
    except _Stalled as exc:
        at = (f"at cue {len(cue_times)} of {len(trials)}" if cue_times
              else f"before the first of {len(trials)} cues")
        kept = [str(o.kept) for o in observers or () if getattr(o, "kept", None)]
        raise BraveError(f"the source {spec} stopped sending for {exc.args[0]:.1f} s {at}"
                         + (f"; what was recorded is in {', '.join(kept)}." if kept else ".")) from None
    finally:
        try:
            notify(observers, "on_end", clock.now())
        finally:
            source.close()
    if not chunks:
        raise BraveError(f"the source {spec} delivered no samples.")
    data = np.concatenate(chunks, axis=1)
    ts = np.concatenate(stamps)
    onsets = [(ts.searchsorted(t) / sfreq, label) for t, label in cue_times]
    info = mne.create_info(list(source.info.ch_names), sfreq, "eeg")
    raw = mne.io.RawArray(np.nan_to_num(data) * 1e-6, info, verbose="error")
    raw.set_annotations(mne.Annotations([o for o, _ in onsets], [trial_s] * len(onsets),
                                        [lab for _, lab in onsets]))
    return raw


class _Stalled(Exception):
    """The source sent nothing for args[0] seconds."""


class _Stall:
    """When the last sample came, to stop a recording whose source went quiet."""

    def __init__(self, t: float, limit_s: float):
        self.last, self.limit_s = t, limit_s

    def check(self, t: float, n_samples: int) -> None:
        if n_samples:
            self.last = t
        elif t - self.last >= self.limit_s:
            raise _Stalled(t - self.last)


def _run_until(clock, source, t_end, chunks, stamps, simulated, observers=(), stall=None, tick=0.04):
    while clock.now() < t_end - 1e-9:
        clock.advance(min(tick, t_end - clock.now())) if simulated else clock.sleep_until(
            min(clock.now() + tick, t_end))
        chunk = source.read()
        if stall is not None:
            stall.check(clock.now(), chunk.n_samples)
        if chunk.n_samples:
            data = np.asarray(chunk.data, dtype=np.float64)
            ts = np.asarray(chunk.timestamps, dtype=np.float64)
            chunks.append(data)
            stamps.append(ts)
            notify(observers, "on_chunk", data, ts)


TRAIN_EXAMPLE = """\
example (a bundle from 8 synthetic subjects, scored on 2 unseen ones):
  brave train --synthetic-subjects 8 --trials 20 --out models/mine"""
CALIBRATE_EXAMPLE = """\
example (a simulated session of subject 3 of the study's cohort, then its operating point):
  brave calibrate --source synthetic --subject 3 --cohort-seed 7 --rest-false 0.05 --out models/s3"""


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a decoder bundle from recordings or a synthetic cohort",
                              epilog=TRAIN_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--files", nargs="+", help="EEG recordings (EDF, FIF, BrainFlow CSV...), folders or globs")
    p.add_argument("--events", help="annotation=class map, e.g. T1=left,T2=right,T0=rest")
    p.add_argument("--synthetic-subjects", type=int, default=0,
                   help="train on this many subjects of the synthetic cohort instead of files")
    p.add_argument("--test-subjects", type=int, default=2,
                   help="with --synthetic-subjects: further unseen subjects to score on")
    p.add_argument("--trials", type=int, default=20, help="with --synthetic-subjects: trials per class")
    _add_training_options(p)
    p.set_defaults(func=cmd_train)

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
                        "share of the time (e.g. 0.05; docs/study.md round 5)")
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
    _add_training_options(c)
    c.set_defaults(func=cmd_calibrate)
