"""Issue 17's calibration measurement: folds of whole subjects, calibrate on R04, test on R08+R12.

For each of K folds (`make_folds(..., "loso", K, seed)` over the 49 development EEGMMIDB
subjects), the cohort is every run of the other folds' subjects; each held-out subject's R04
adapts the cohort ensemble (brave_sim.decode.transfer) and its R08 + R12 score it, beside the
three calibration baselines (brave_sim.decode.evaluation.calibration). The rules are in
docs/evaluation.md ("Issue 17: transfer calibration"). Trials are cached in $TMPDIR.

    nice -n 10 .venv/bin/python -m research.decoder.transfer_calibration --folds 3 --out runs/transfer3
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np


def load_cohort_trials(tmin: float = 0.0, tmax: float | None = None):
    """All 49 subjects' R04, R08, R12 trials (Cyton montage, 125 Hz, causal 8-30 Hz), cached."""
    from brave_sim.decode.evaluation.datasets import TrialSet, expand_paths, load_trials
    from brave_sim.paths import shared_data_dir

    span = "" if (tmin, tmax) == (0.0, None) else f"_{tmin:g}_{'end' if tmax is None else format(tmax, 'g')}"
    cache = Path(os.environ.get("TMPDIR", "/tmp")) / f"brave_transfer_eegmmidb16_8_30{span}.npz"
    if not cache.exists():
        ts = load_trials(expand_paths([shared_data_dir() / "eeg" / "eegmmidb16"]), "T1=left,T2=right",
                         band=(8.0, 30.0), tmin=tmin, tmax=tmax)
        np.savez(cache, data=ts.data, labels=ts.labels.astype(str), subjects=ts.subjects.astype(str),
                 sources=np.asarray([Path(s).name for s in ts.sources]), ch=np.asarray(ts.ch_names))
    z = np.load(cache)
    return TrialSet(z["data"], z["labels"].astype(object), z["subjects"].astype(object),
                    z["sources"].astype(object), tuple(z["ch"]), 125.0, ("left", "right"))


def subset(ts, rows):
    from brave_sim.decode.evaluation.datasets import TrialSet

    return TrialSet(ts.data[rows], ts.labels[rows], ts.subjects[rows], ts.sources[rows], ts.ch_names,
                    ts.sfreq, ts.classes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--folds", type=int, default=3)
    p.add_argument("--only-folds", default="", help="comma list of fold numbers to run (default all)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--calibration-run", default="R04")
    p.add_argument("--tmin", type=float, default=0.0,
                   help="trial start after the cue (s; default 0: the issue-17 figures; 1.5 with "
                        "--tmax 4.0 is issue 22's brain-only input)")
    p.add_argument("--tmax", type=float, default=None, help="trial end (s; default: the annotation's)")
    p.add_argument("--members", default="", help="the cohort ensemble's members (default: its own)")
    p.add_argument("--methods", default="", help="adaptations, comma list, or all (with 'selected'); "
                                                "default: every transfer method")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)

    import torch

    from brave_sim.decode.evaluation.cli import HEADLINE_WINDOW
    from brave_sim.decode.evaluation.evaluate import default_model_factories, make_folds
    from brave_sim.decode.transfer import METHODS
    from brave_sim.decode.evaluation.calibration import ALL_METHODS, summarise, transfer_fold

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    trials = load_cohort_trials(args.tmin, args.tmax)
    window = HEADLINE_WINDOW if args.tmin == 0.0 and args.tmax is None else int(trials.data.shape[2])
    methods = (ALL_METHODS if args.methods == "all" else
               tuple(m.strip() for m in args.methods.split(",") if m.strip()) or METHODS)
    folds = make_folds(trials, "loso", args.folds, args.seed)
    wanted = {int(k) for k in args.only_folds.split(",") if k.strip()} or set(range(len(folds)))
    # the ensemble exactly as `brave eval`'s defaults configure it (eval_cli.ensemble_settings)
    params = {"cv": 3, "stack_cv": "subject", "val_fraction": 0.2, "patience": 6}
    if args.members:
        params["members"] = tuple(m.strip() for m in args.members.split(",") if m.strip())
    calib = np.asarray([args.calibration_run in str(s) for s in trials.sources])
    per_subject, t0 = {}, time.time()
    for k, fold in enumerate(folds):
        if k not in wanted:
            continue
        held = np.isin(np.arange(len(trials)), fold.test)
        t1 = time.time()
        out = transfer_fold(subset(trials, ~held), subset(trials, held & calib),
                            subset(trials, held & ~calib), default_model_factories()["ensemble"],
                            params, methods, window, window, args.seed + k,
                            log=lambda m: print(m, flush=True))
        per_subject.update(out)
        print(f"fold {k + 1}/{len(folds)} ({len(out)} subjects) {time.time() - t1:.0f} s", flush=True)
        results = summarise(per_subject, trials.classes)
        results.update(folds=[f.name for f in folds], folds_run=sorted(wanted), seed=args.seed,
                       window=window, tmin=args.tmin, tmax=args.tmax, methods=list(methods),
                       calibration_run=args.calibration_run,
                       ensemble_params=params, wall_seconds=round(time.time() - t0, 1),
                       command="python -m research.decoder.transfer_calibration " + " ".join(argv if argv is not None else sys.argv[1:]))
        (args.out / "results.json").write_text(json.dumps(results, indent=1))
    for name, e in results["models"].items():
        pr = results["paired"].get(name)
        print(f"{name:26s} {e['accuracy']:.3f} (balanced {e['balanced_accuracy']:.3f}, "
              f"{e['n_trials']} trials)" + (f" vs {pr['against']} {pr['better']}/{pr['worse']}/"
                                             f"{pr['ties']} p={pr['wilcoxon_p']:.3g}" if pr else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
