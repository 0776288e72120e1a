"""`brave train`: a decoder bundle from recordings or a synthetic cohort, or a pretrained bundle
adapted to a wearer's recordings (--from). The training options are also `brave calibrate`'s
(brave_sim.session.calibrate_cli, which records the session first)."""
from __future__ import annotations

import argparse
from pathlib import Path

from brave_sim.decode.models.members import BUNDLED_MEMBERS, MEMBER_NAMES
from brave_sim.errors import BraveError
from brave_sim.progress import Progress, add_quiet_flag

MEMBERS_HELP = (f"comma-separated subset of {','.join(BUNDLED_MEMBERS)} (default: "
                f"{','.join(MEMBER_NAMES)}, stacked; ts = tangent space + LR, run beside the ONNX graph)")


def add_training_options(p: argparse.ArgumentParser) -> None:
    """The options of training from scratch (TrainOptions, whose defaults they show), --out, and
    --from/--adapt for adapting a pretrained bundle instead."""
    d = _defaults()
    p.add_argument("--out", required=True, help="bundle folder to write, e.g. models/NAME")
    p.add_argument("--members", default=",".join(d.members), help=MEMBERS_HELP)
    p.add_argument("--epochs", type=int, default=d.epochs, help="training epochs of the nets")
    p.add_argument("--align", choices=("none", "euclidean"), default=d.align,
                   help="per-subject Euclidean alignment of the windows")
    p.add_argument("--band", default=",".join(f"{f:g}" for f in d.band),
                   help="decoder band-pass LOW,HIGH in Hz (causal)")
    p.add_argument("--notch", type=float, default=d.notch, help="mains notch in Hz (0: none)")
    p.add_argument("--no-ica", action="store_true", help="skip ICA artifact removal")
    p.add_argument("--window", type=int, default=d.window, help="window length in samples")
    p.add_argument("--step", type=int, default=d.step, help="step between training windows")
    p.add_argument("--tmin", type=float, default=d.tmin,
                   help="seconds after each cue where training windows start (0 for whole 4 s trials)")
    p.add_argument("--val-fraction", type=float, default=d.val_fraction,
                   help="early stopping: hold out this share of the training subjects (0: off; "
                        "--epochs is then the maximum)")
    p.add_argument("--patience", type=int, default=d.patience,
                   help="early stopping: epochs without validation improvement before stopping")
    p.add_argument("--stack-cv", choices=("trial", "subject"), default=d.stack_cv,
                   help="stacking folds of whole trials or whole subjects")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--from", dest="from_bundle", metavar="BUNDLE",
                   help="adapt this pretrained bundle (e.g. models/eegmmidb_cohort) to the session "
                        "instead of training from scratch; the bundle's own filters, window and "
                        "members are used and the training options above are ignored")
    p.add_argument("--adapt", default="recentre_meta",
                   help="with --from: none, recentre, recentre_meta (default) or recentre_finetune "
                        "(brave_sim.decode.transfer)")
    add_quiet_flag(p)


def _defaults():
    from brave_sim.decode.train_settings import TrainOptions

    return TrainOptions()


def check_from(args):
    """--from BUNDLE: the bundle is verified and the method known before anything is recorded."""
    from brave_sim.decode.bundle import verify_bundle
    from brave_sim.decode.transfer import check_method

    check_method(args.adapt)
    return verify_bundle(args.from_bundle)


def train_options(args):
    """The training options given on the command line, checked (TrainOptions)."""
    from brave_sim.decode.train_settings import TrainOptions

    return TrainOptions.of(flags=True, members=args.members, epochs=args.epochs,
                           align=args.align, band=args.band, notch=args.notch, ica=not args.no_ica,
                           window=args.window, step=args.step, tmin=args.tmin,
                           val_fraction=args.val_fraction, patience=args.patience,
                           stack_cv=args.stack_cv, seed=args.seed)


def cmd_train(args) -> int:
    from brave_sim.decode.train import synthetic_raws, train_bundle

    if args.from_bundle:
        return _train_from(args)
    settings = train_options(args).settings()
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
        from brave_sim.decode.evaluation.datasets import expand_paths, parse_event_map, subject_of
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
    from brave_sim.decode.evaluation.datasets import expand_paths, parse_event_map
    from brave_sim.decode.transfer_bundle import adapt_bundle
    from brave_sim.eeg.recordings import load_recording

    check_from(args)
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


TRAIN_EXAMPLE = """\
example (a bundle from 8 synthetic subjects, scored on 2 unseen ones):
  brave train --synthetic-subjects 8 --trials 20 --out models/mine"""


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
    add_training_options(p)
    p.set_defaults(func=cmd_train)
