"""`brave eval`: score the ensemble, its members and two baselines on the same leak-free folds.

The defaults are the README's headline configuration (docs/evaluation.md, stage loso_trial_es of
research/decoder/run_evaluations.sh): 5 folds of unseen subjects, Euclidean alignment, whole 4 s
trials (500 samples at 125 Hz), LSTM+CNN+RF stacked by subject, epochs by early stopping on
training subjects only.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from brave_sim.decode.evaluation.datasets import (DEFAULT_STEP, DEFAULT_WINDOW, TrialSet, expand_paths, load_trials,
                                       parse_event_map)
from brave_sim.decode.evaluation.evaluate import ALL_MODELS, DEFAULT_MODELS, EXTRA_NETS
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from brave_sim.progress import Progress, add_quiet_flag

#: The window lengths the sweep of the earlier runs used (--sweep is off by default).
EARLIER_SWEEP = "63,100,150,200,250"
#: Whole trials from the cue: one 500-sample (4 s at 125 Hz) window per EEGMMIDB trial (the
#: earlier headline input, which reads the eyes; research scripts that reproduce it use it).
HEADLINE_WINDOW = 500
#: The default trial span (s after the cue): the brain-only input issue 22's rule chose (round 2,
#: candidate F, docs/evaluation.md): on unseen subjects the ocular channels alone stay <= 0.55 in
#: every window of it. Earlier spans read the eyes, which follow EEGMMIDB's target.
BRAIN_ONLY_TMIN, BRAIN_ONLY_TMAX = 1.5, 4.0

CALIBRATION_HELP = ("with --test: each test subject's calibration recordings (matched by the subject id "
                    "in the file name or header); the cohort model is adapted on them and scored on "
                    "that subject's --test files (docs/evaluation.md, issue 17)")
ADAPT_HELP = ("with --calibration: adaptation methods, a comma list of none, recentre, recentre_meta, "
              "recentre_finetune (brave_sim.decode.transfer), selected (each wearer's best of them, none "
              "included, by 3-fold cross-validation on its own calibration trials: the primary), or all (default)")

EXAMPLE = """\
example (the headline run: 49 EEGMMIDB subjects, 5 folds of unseen subjects):
  brave eval --train ../shared/data/eeg/eegmmidb16 --events T1=left,T2=right --out runs/eval49

the calibration protocol (issue 17: the cohort adapted on each test subject's R04, scored on R08+R12):
  brave eval --train COHORT/S0[0-3]* --calibration S051/S051R04.edf --test S051/S051R08.edf \
    S051/S051R12.edf --events T1=left,T2=right --out runs/cal

the earlier defaults (within-subject folds, 1.2 s windows, no alignment, no early stopping) are
  --protocol within --window 150 --step 25 --align none --val-fraction 0 --stack-cv trial
  --stack-folds 4 --sweep 63,100,150,200,250 --tsne-points 1500"""


def register(subparsers) -> None:
    p = subparsers.add_parser("eval", help="cross-validate the decoder and baselines without leakage",
                              description=__doc__, epilog=EXAMPLE,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", nargs="+", required=True, metavar="FILE",
                   help="recordings, folders or globs (EDF/BDF/GDF/FIF) to cross-validate or train on")
    p.add_argument("--test", nargs="+", metavar="FILE", help="held-out recordings (then no CV: train -> test)")
    p.add_argument("--calibration", nargs="+", metavar="FILE", help=CALIBRATION_HELP)
    p.add_argument("--adapt", default="all", help=ADAPT_HELP)
    p.add_argument("--events", required=True, help="annotation=class map, e.g. T1=left,T2=right[,T0=rest]")
    p.add_argument("--out", required=True, type=Path, help="folder for results.json and the PNG plots")
    p.add_argument("--protocol", choices=("within", "loso"), default="loso",
                   help="loso (default): folds of whole subjects, tested on subjects never trained "
                        "on; within: CV per subject grouped by trial")
    p.add_argument("--models", default=",".join(DEFAULT_MODELS),
                   help=f"comma list of {','.join(ALL_MODELS)} (default {','.join(DEFAULT_MODELS)})")
    p.add_argument("--folds", type=int, default=5,
                   help="K folds (default 5); with loso, K at least the number of subjects leaves "
                        "one subject out at a time")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--window", type=int, default=None,
                   help=f"window length in samples (default: the whole span --tmin to --tmax, one "
                        f"window per trial; {DEFAULT_WINDOW} = the online decoder's 1.2 s)")
    p.add_argument("--step", type=int, default=None,
                   help=f"hop between windows in a trial (samples; default: the window; {DEFAULT_STEP} before)")
    p.add_argument("--tmin", type=float, default=BRAIN_ONLY_TMIN,
                   help=f"trial start after the cue (s; default {BRAIN_ONLY_TMIN:g}: brain-only input, "
                        "docs/evaluation.md; 0 takes the first seconds, which hold the eyes)")
    p.add_argument("--tmax", type=float, default=BRAIN_ONLY_TMAX,
                   help=f"trial end after the cue (s; default {BRAIN_ONLY_TMAX:g})")
    p.add_argument("--band", default="8,30", help="causal band-pass 'LO,HI' Hz applied to the recording, or none")
    p.add_argument("--eog", choices=("keep", "regress", "ica"), default="keep",
                   help="regress: the EOG derivations F7-F8, Fp1-Fp2 regressed out of the other channels "
                        "and their electrodes dropped (brave_sim.decode.evaluation.audit.regress_eog); "
                        "ica: the ICA components find_bads_eog flags against them removed from each "
                        "recording, every channel kept (audit.remove_ocular_ica)")
    p.add_argument("--channels", default="cyton",
                   help="cyton (the 16 Cyton+Daisy positions), file (the file's EEG channels) or a comma list")
    p.add_argument("--sfreq", type=float, default=125.0, help="resample to this rate (Hz)")
    p.add_argument("--align", choices=("none", "euclidean", "riemann"), default="euclidean",
                   help="per-subject unsupervised re-centring of covariances (no labels used; "
                        "default euclidean)")
    p.add_argument("--ica", action="store_true",
                   help="put every model behind the BRAVE ICA cleaning, fitted on each training fold")
    p.add_argument("--set", action="append", default=[], metavar="MODEL.PARAM=VALUE",
                   help="model parameter, e.g. lstm.epochs=5 (repeatable; VALUE is JSON or text; "
                        "wins over the ensemble options below)")
    e = p.add_argument_group("ensemble", "how the ensemble trains (its lstm/cnn/rf are read off it)")
    e.add_argument("--val-fraction", type=float, default=0.2,
                   help="early stopping of the deep members on this share of the training "
                        "subjects, up to 30 epochs (default 0.2; 0: off, 30 epochs)")
    e.add_argument("--patience", type=int, default=6,
                   help="early stopping: epochs without validation improvement (default 6)")
    e.add_argument("--stack-cv", choices=("trial", "subject"), default="subject",
                   help="stacking folds of whole subjects (default) or whole trials")
    e.add_argument("--stack-folds", type=int, default=3, help="inner stacking folds (default 3)")
    p.add_argument("--sweep", default="none",
                   help=f"window lengths (samples) for a window sweep, e.g. {EARLIER_SWEEP} "
                        f"(default none)")
    p.add_argument("--sweep-folds", type=int, default=2, help="folds used by the window sweep")
    p.add_argument("--tsne-points", type=int, default=0,
                   help="held-out windows in the t-SNE plot (default 0: none; e.g. 1500)")
    p.add_argument("--title", default="", help="a title for the plots")
    a = p.add_argument_group("confound audit", "what each model reaches from the eyes, in the same run "
                             "(brave_sim.decode.evaluation.audit, docs/evaluation.md)")
    a.add_argument("--audit", default="all",
                   help="comma list of ocular_only, below_4hz, eog_regressed, time; all (default) or none")
    a.add_argument("--audit-time-models", default="ts_lr,csp_lda",
                   help="models of the time-resolved curve (default ts_lr,csp_lda: 10 fits each; "
                        "'all': every model scored)")
    lp = p.add_argument_group("closed loop", "what the decoder would do in the arm "
                              "(brave_sim.decode.evaluation.loop_eval, docs/evaluation.md)")
    lp.add_argument("--loop", type=Path, metavar="SCENARIO.toml",
                    help="with --calibration and --test: a cohort bundle adapted on each test subject's "
                         "calibration drives this scenario by intent replay of its test files")
    lp.add_argument("--episodes", type=int, default=10, help="episodes per test subject (default 10)")
    lp.add_argument("--loop-seed", type=int, default=5000,
                    help="the first episode seed (default 5000: apart from the study's seeds)")
    lp.add_argument("--loop-train", default="",
                    help="the cohort bundle's training options as NAME=VALUE words (brave train's: "
                         "epochs=, members=, ...); band and tmin come from --band and --tmin")
    add_quiet_flag(p)
    p.set_defaults(func=run_eval)


def ensemble_settings(args) -> dict:
    """The ensemble's parameters from the ensemble options (under what --set gives)."""
    if not 0.0 <= args.val_fraction < 0.5 or args.patience < 1 or args.stack_folds < 2:
        raise BraveError("--val-fraction must be in [0, 0.5), --patience >= 1 and --stack-folds >= 2.")
    settings = {"cv": args.stack_folds, "stack_cv": args.stack_cv}
    if args.val_fraction > 0:
        settings.update(val_fraction=args.val_fraction, patience=args.patience)
    return settings


def parse_model_params(items) -> dict[str, dict]:
    """`["lstm.epochs=5", "ensemble.align=\"euclidean\""]` -> {"lstm": {"epochs": 5}, ...}."""
    params: dict[str, dict] = {}
    for item in items:
        key, sep, value = item.partition("=")
        model, dot, name = key.partition(".")
        if not sep or not dot or not model or not name:
            raise BraveError(f"--set {item!r} is not MODEL.PARAM=VALUE, e.g. lstm.epochs=5.")
        try:
            parsed = json.loads(value)
        except json.JSONDecodeError:
            parsed = value
        params.setdefault(model, {})[name] = parsed
    return params


def _channels(text: str):
    if text == "cyton":
        return CYTON_DAISY_CHANNELS
    if text == "file":
        return None
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise BraveError("--channels is empty.")
    return names


def _band(text: str):
    if text.lower() == "none":
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise BraveError(f"--band {text!r} is not LO,HI in Hz (or none).") from None
    if not 0 < lo < hi:
        raise BraveError(f"--band {text!r} needs 0 < LO < HI.")
    return lo, hi


def _concat(a: TrialSet, b: TrialSet) -> TrialSet:
    if a.ch_names != b.ch_names or a.data.shape[2] != b.data.shape[2]:
        raise BraveError("the --test recordings have other channels or trial lengths than the --train ones.")
    return TrialSet(np.concatenate([a.data, b.data]), np.concatenate([a.labels, b.labels]),
                    np.concatenate([a.subjects, b.subjects]), np.concatenate([a.sources, b.sources]),
                    a.ch_names, a.sfreq, tuple(dict.fromkeys(a.classes + b.classes)))


def resolve_windows(args) -> None:
    """--window and --step default to the whole span --tmin..--tmax (one window per trial)."""
    if args.tmax is not None and args.tmax <= args.tmin:
        raise BraveError(f"--tmax {args.tmax:g} must be after --tmin {args.tmin:g}.")
    if args.window is None:
        args.window = int((args.tmax - args.tmin) * args.sfreq + 1e-9)
    if args.step is None:
        args.step = args.window


def run_eval(args) -> int:
    event_map = parse_event_map(args.events)
    resolve_windows(args)
    if args.loop is not None:
        return run_loop_cli(args, event_map)
    if args.calibration is not None:
        return run_calibration_eval(args, event_map)
    names = [m.strip() for m in args.models.split(",") if m.strip()]
    unknown = [m for m in names if m not in ALL_MODELS]
    if unknown or not names:
        raise BraveError(f"--models {args.models!r} names unknown models; choose from {', '.join(ALL_MODELS)}.")
    model_params = parse_model_params(args.set)
    for model in model_params:
        if model not in names:
            raise BraveError(f"--set names the model {model!r}, which is not in --models.")
    for name in ("ensemble",) + EXTRA_NETS:  # the extra nets train (early stopping) as its members
        if name in names:
            model_params[name] = {**ensemble_settings(args), **model_params.get(name, {})}
    if args.folds is not None and args.folds < 2:
        raise BraveError("--folds must be at least 2.")
    if args.window < 8 or args.step < 1:
        raise BraveError("--window must be at least 8 samples and --step at least 1.")
    try:
        sweep = [] if args.sweep.lower() == "none" else [int(v) for v in args.sweep.split(",") if v.strip()]
    except ValueError:
        raise BraveError(f"--sweep {args.sweep!r} is not a comma list of window lengths in samples.") from None
    channels, band = _channels(args.channels), _band(args.band)
    args.audit_parts = audit_parts(args.audit)
    train_files = expand_paths(args.train)
    test_files = expand_paths(args.test) if args.test else []
    if set(train_files) & set(test_files):
        raise BraveError("a file is in both --train and --test; held-out data must be other recordings.")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BraveError(f"cannot create the output folder {args.out} ({exc.strerror}).") from None

    with Progress("brave eval", quiet=args.quiet) as progress:
        results = _evaluate(args, names, model_params, event_map, channels, band, sweep, train_files,
                            test_files, progress)
    _write_and_print(args, results, event_map, band, model_params, train_files, test_files)
    return 0


def audit_parts(text: str) -> tuple[str, ...]:
    """--audit's parts: 'all', 'none' or a comma list of brave_sim.decode.evaluation.audit.PARTS."""
    from brave_sim.decode.evaluation.audit import PARTS

    if text.strip().lower() == "all":
        return PARTS
    if text.strip().lower() == "none":
        return ()
    parts = tuple(p.strip() for p in text.split(",") if p.strip())
    bad = [p for p in parts if p not in PARTS]
    if bad or not parts:
        raise BraveError(f"--audit {text!r} must be all, none or a comma list of {', '.join(PARTS)}.")
    return parts


def run_loop_cli(args, event_map) -> int:
    """`brave eval --loop`: bad input (one sentence, exit 2) before any training."""
    from brave_sim.decode.evaluation.datasets import read_recording
    from brave_sim.decode.evaluation.loop_eval import run_loop_eval
    from brave_sim.decode.train_settings import TrainOptions
    from brave_sim.scenario import load_scenario

    if not args.calibration or not args.test:
        raise BraveError("--loop needs --calibration and --test: each test subject's calibration "
                         "recordings adapt the decoder, its test recordings are replayed.")
    if args.episodes < 1:
        raise BraveError("--episodes must be at least 1.")
    from brave_sim.eeg.spec import SourceSpec
    from brave_sim.scenario import read_scenario_toml

    if not Path(args.loop).is_file():
        raise BraveError(f"--loop {args.loop}: no such scenario file.")
    own_source = SourceSpec.parse(str((read_scenario_toml(args.loop).get("eeg") or {}).get("source", "none")))
    if own_source.kind != "intent-replay":
        raise BraveError(f"--loop {Path(args.loop).name}: its eeg.source is {own_source.kind!r}; the loop replays "
                         "the test recordings by the user's intent, so it needs an 'intent-replay:...' source.")
    band = _band(args.band)
    if band is None:
        raise BraveError("--loop trains a bundle with its own causal band-pass: --band cannot be none.")
    words = dict(w.partition("=")[::2] for w in args.loop_train.split() if "=" in w)
    if set(words) & {"band", "tmin", "align"}:
        raise BraveError("--loop-train takes band and tmin from --band and --tmin, and aligns the cohort "
                         "itself (euclidean): leave them out.")
    options = TrainOptions.parse(f"{args.loop_train} align=euclidean band={band[0]:g},{band[1]:g} "
                                 f"tmin={args.tmin:g}")
    train_files, cal_files, test_files = (expand_paths(x) for x in (args.train, args.calibration, args.test))
    if set(train_files) & (set(cal_files) | set(test_files)) or set(cal_files) & set(test_files):
        raise BraveError("a file is in two of --train, --calibration and --test.")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BraveError(f"cannot create the output folder {args.out} ({exc.strerror}).") from None
    # the bundle and the recordings the loop replaces are not needed; every other file is
    scenario = load_scenario(args.loop, overrides={"decoder__bundle": str(args.out.resolve()),
                                                   "eeg__source": f"intent-replay:{test_files[0].resolve()}"})
    import torch
    torch.set_num_threads(1)
    channels = _channels(args.channels)

    def read(path):
        return read_recording(Path(path), ch_names=channels, sfreq=args.sfreq)

    t0 = time.time()
    loop = run_loop_eval(scenario, Path(args.loop).name, train_files, cal_files, test_files, event_map,
                         episodes=args.episodes, base_seed=args.loop_seed, out=args.out, options=options,
                         read=read, log=(lambda m: None) if args.quiet else print)
    results = {"protocol": "loop", "loop": loop, "events": event_map, "band": list(band),
               "tmin": args.tmin, "train_files": [str(p) for p in train_files],
               "calibration_files": [str(p) for p in cal_files], "test_files": [str(p) for p in test_files],
               "wall_seconds": round(time.time() - t0, 1)}
    (args.out / "results.json").write_text(json.dumps(results, indent=1))
    fmt = lambda v, spec: "n/a" if v is None else format(v, spec)  # noqa: E731
    print(f"loop {loop['scenario']}: success {fmt(loop['success_rate'], '.0%')} (voice alone "
          f"{fmt(loop['voice_alone']['success_rate'], '.0%')}), {fmt(loop['bits_per_min'], '.2f')} bits/min "
          f"in the loop against {fmt(loop['offline_bits_per_min'], '.2f')} offline per trial (medians over "
          f"subjects), decoder {fmt(loop['decoder_travel_share'], '.0%')} of the travel")
    print(f"wrote {args.out / 'results.json'}")
    return 0


def run_calibration_eval(args, event_map) -> int:
    """The calibration protocol (brave_sim.decode.evaluation.calibration): bad input before training."""
    from brave_sim.decode.evaluation.evaluate import default_model_factories
    from brave_sim.decode.evaluation.calibration import ALL_METHODS
    from brave_sim.decode.evaluation.calibration import evaluate_calibration

    if not args.test:
        raise BraveError("--calibration needs --test: the recordings each calibrated subject is scored on.")
    if args.models != ",".join(DEFAULT_MODELS) or args.ica or args.sweep.lower() != "none":
        raise BraveError("--models, --ica and --sweep do not apply with --calibration (it scores the "
                         "adapted ensemble and its three calibration baselines).")
    methods = ALL_METHODS if args.adapt == "all" else tuple(m.strip() for m in args.adapt.split(",") if m.strip())
    if not methods or any(m not in ALL_METHODS for m in methods):
        raise BraveError(f"--adapt {args.adapt!r} must name some of {', '.join(ALL_METHODS)} (or all).")
    params = parse_model_params(args.set)
    if set(params) - {"ensemble"}:
        raise BraveError("with --calibration, --set takes ensemble.PARAM=VALUE only.")
    params = {**ensemble_settings(args), **params.get("ensemble", {})}
    train_files, cal_files, test_files = (expand_paths(x) for x in (args.train, args.calibration, args.test))
    if set(train_files) & (set(cal_files) | set(test_files)) or set(cal_files) & set(test_files):
        raise BraveError("a file is in two of --train, --calibration and --test.")
    if args.window < 8 or args.step < 1:
        raise BraveError("--window must be at least 8 samples and --step at least 1.")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BraveError(f"cannot create the output folder {args.out} ({exc.strerror}).") from None
    import torch
    torch.set_num_threads(1)
    band = _band(args.band)
    load_kw = dict(ch_names=_channels(args.channels), sfreq=args.sfreq, band=band, tmin=args.tmin,
                   tmax=args.tmax)
    t0 = time.time()
    with Progress("brave eval", quiet=args.quiet) as progress:
        results = evaluate_calibration(train_files, cal_files, test_files, event_map, load_kw,
                                       default_model_factories()["ensemble"], params, methods,
                                       args.window, args.step, args.seed, progress,
                                       log=(lambda m: None) if args.quiet else print)
    results.update(wall_seconds=round(time.time() - t0, 1), events=event_map,
                   band=list(band) if band else None, ensemble_params=params,
                   train_files=[str(p) for p in train_files],
                   calibration_files=[str(p) for p in cal_files], test_files=[str(p) for p in test_files])
    (args.out / "results.json").write_text(json.dumps(results, indent=1))
    for name, entry in results["models"].items():
        paired = results["paired"].get(name)
        print(f"{name:26s} trial accuracy {entry['accuracy']:.3f}  balanced {entry['balanced_accuracy']:.3f}"
              + (f"  vs {paired['against']}: {paired['better']} better / {paired['worse']} worse, "
                 f"p={paired['wilcoxon_p']:.3g}" if paired else ""))
    for name, c in results.get("vs_uncalibrated", {}).items():
        print(f"{name:26s} against no calibration: {c['above']} subject(s) above, {c['level']} level, "
              f"{c['below']} below")
    if results.get("chosen_methods"):
        print("chosen per wearer: " + ", ".join(f"{m} {n}" for m, n in results["chosen_methods"].items()))
    print(f"wrote {args.out / 'results.json'}")
    return 0


def _evaluate(args, names, model_params, event_map, channels, band, sweep, train_files, test_files,
              progress) -> dict:
    from brave_sim.decode.evaluation.evaluate import default_model_factories, evaluate

    import torch
    torch.set_num_threads(1)
    from brave_sim.decode.evaluation.audit import Input

    def load(inp: Input):
        kw = dict(ch_names=channels if inp.channels is None else inp.channels, sfreq=args.sfreq, band=inp.band,
                  tmin=inp.tmin, tmax=inp.tmax, eog=inp.eog)
        trials = load_trials(train_files, event_map, progress=progress, **kw)
        if not test_files:
            return trials, None
        held = load_trials(test_files, event_map, progress=progress,
                           **{**kw, "tmax": inp.tmax or trials.data.shape[2] / trials.sfreq + inp.tmin})
        return _concat(trials, held), len(trials)

    base = Input(band=band, tmin=args.tmin, tmax=args.tmax, eog=args.eog)
    trials, n_train = load(base)
    protocol = "holdout" if test_files else args.protocol
    if args.window > trials.data.shape[2]:
        raise BraveError(f"--window {args.window} is longer than the trials ({trials.data.shape[2]} "
                         f"samples); give a shorter --window (and --step).")
    factories = default_model_factories()
    if args.ica:
        from brave_sim.decode.evaluation.evaluate import with_ica
        stride = -(-args.window // args.step)  # non-overlapping windows for the ICA fit
        factories = {name: with_ica(f, stride) for name, f in factories.items()}
    t0 = time.time()
    quiet = {"log": lambda message: None} if args.quiet else {}
    results = evaluate(trials, {m: factories[m] for m in names}, protocol=protocol,
                       n_folds=args.folds, seed=args.seed,
                       window=args.window, step=args.step, align=args.align, n_train_trials=n_train,
                       model_params=model_params, tsne_max_points=args.tsne_points, sweep_windows=sweep,
                       sweep_folds=args.sweep_folds, progress=progress, tmin=args.tmin or 0.0, **quiet)
    if getattr(args, "audit_parts", ()):
        results["audit"], results["audit_settings"] = _audit(args, names, factories, model_params, protocol,
                                                             load, base, (trials, n_train), progress, quiet)
    results["wall_seconds"] = round(time.time() - t0, 1)
    return results


def _audit(args, names, factories, model_params, protocol, load, base, loaded, progress, quiet) -> tuple:
    """The confound audit of every scored model, on the run's folds (brave_sim.decode.evaluation.audit)."""
    from brave_sim.decode.evaluation.audit import run_audit
    from brave_sim.decode.evaluation.evaluate import evaluate

    def score(trials, n_train, chosen, window):
        return evaluate(trials, {m: factories[m] for m in chosen}, protocol=protocol, n_folds=args.folds,
                        seed=args.seed, window=window or args.window, step=window or args.step,
                        align=args.align, n_train_trials=n_train,
                        model_params={m: p for m, p in model_params.items() if m in chosen},
                        tsne_max_points=0, progress=progress, **quiet)

    wanted = args.audit_time_models.strip().lower()
    time_models = None if wanted == "all" else {m.strip() for m in wanted.split(",") if m.strip()} & set(names)
    if time_models is not None and not time_models:
        time_models = None  # none of the named ones scored: the curve of every model scored
    log = quiet.get("log") or (lambda m: print(f"[eval] {m}", file=sys.stderr, flush=True))
    return run_audit(score, load, base, loaded, {m: factories[m] for m in names}, parts=args.audit_parts,
                     time_models=time_models, log=log)


def _write_and_print(args, results, event_map, band, model_params, train_files, test_files) -> None:
    from brave_sim.decode.evaluation.plots import plot_confusions, plot_sweep, plot_tsne

    tsne = results.pop("_tsne_features")
    results.update(arguments={k: (v if isinstance(v, (int, float, str, list, type(None))) else str(v))
                              for k, v in vars(args).items() if k != "func"},
                   events=event_map, band=list(band) if band else None, model_params=model_params,
                   train_files=[str(p) for p in train_files], test_files=[str(p) for p in test_files],
                   wall_seconds=results.pop("wall_seconds"))
    title = args.title or f"{results['protocol']}, {len(results['subjects'])} subject(s), align={args.align}"
    figures = {"confusion": plot_confusions(results, args.out / "confusion.png", title=title)}
    if tsne:
        figures["tsne"] = plot_tsne(tsne, results["classes"], args.out / "tsne.png", seed=args.seed, title=title)
    if results.get("sweep"):
        figures["sweep"] = plot_sweep(results["sweep"], args.out / "sweep.png", title=title)
    results["figures"] = {k: v.name for k, v in figures.items()}
    (args.out / "results.json").write_text(json.dumps(results, indent=1))
    for name, entry in results["models"].items():
        if entry.get("available", True):
            print(f"{name:9s} accuracy {entry['accuracy']:.3f}  balanced {entry['balanced_accuracy']:.3f}  "
                  f"kappa {entry['kappa']:.3f}  trial-vote {entry['trial_accuracy']:.3f}")
            if entry.get("accumulation"):
                print(f"{'':9s} {_accumulated(entry['accumulation'])}")
        else:
            print(f"{name:9s} unavailable: {entry['reason']}")
    if results.get("audit"):
        from brave_sim.decode.evaluation.audit import describe
        for note in results["audit_settings"]["notes"]:
            print(f"audit: {note}")
        for name, entry in results["audit"].items():
            print(describe(name, entry))
    print(f"wrote {args.out / 'results.json'}")


def _accumulated(acc: dict) -> str:
    """One line: the first window alone, then the most bits per minute accumulating windows."""
    first, best = acc["per_window"], acc["best"]["cumulative"]
    return (f"first window {first['accuracy']:.3f} at {first['t_s']:.2f} s; accumulated: "
            f"{best['accuracy']:.3f} at {best['t_s']:.2f} s, {best['bits_per_min'] or 0:.2f} bits/min (MI)")
