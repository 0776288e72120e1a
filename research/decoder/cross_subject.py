"""One fixed cross-subject split of the EEGMMIDB cohort, for quick decoder experiments.

Every 5th subject (S002, S007, ..., S047: 10 subjects) is held out; the other 39 train. Trials:
imagined left (T1) vs right (T2) fist, 16 Cyton channels at 125 Hz, causal 8-30 Hz band-pass,
from 60 samples (0.48 s) after the cue; windows of 150 samples every 50. The full evaluation
(LOSO, baselines on the same folds) is `brave eval`; this is the fast loop for choosing options.

    python -m research.decoder.cross_subject --members rf --align euclidean --augment mirror
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from brave_sim.decode.models.members import MEMBER_NAMES


def load_split(data_dir=None, step: int = 50, skip: int = 60):
    """(X, y, subjects, trial_ids) for training and for the held-out subjects."""
    from brave_sim.decode.evaluation.datasets import load_trials, windows_from_trials
    from brave_sim.paths import shared_data_dir

    root = (data_dir or shared_data_dir()) / "eeg" / "eegmmidb16"
    ts = load_trials(sorted(str(p) for p in root.glob("S0*")), "T1=left,T2=right", band=(8.0, 30.0))
    subjects = np.asarray(ts.subjects).astype(str)
    held_out = np.unique(subjects)[::5]

    def cut(sel):
        X, trial = windows_from_trials(ts.data[sel][:, :, skip:], 150, step)
        return X, np.asarray(ts.labels[sel]).astype(str)[trial], subjects[sel][trial], trial

    test = np.isin(subjects, held_out)
    return cut(~test), cut(test), list(held_out)


def run(members=MEMBER_NAMES, align=None, augment=None, epochs=20, step=50) -> dict:
    import torch

    from brave_sim.decode import BraveEnsemble
    from brave_sim.interfaces import CYTON_DAISY_CHANNELS

    torch.set_num_threads(1)
    (X, y, s, g), (Xt, yt, st, _), held_out = load_split(step=step)
    t0 = time.perf_counter()
    model = BraveEnsemble(ch_names=CYTON_DAISY_CHANNELS, members=tuple(members), align=align,
                          augment=augment, epochs=epochs).fit(X, y, groups=g, subject_ids=s)
    out = {"members": list(members), "align": align, "augment": augment, "epochs": epochs,
           "accuracy": float(np.mean(model.predict(Xt, subject_ids=st) == yt)),
           "n_train_windows": int(len(y)), "n_test_windows": int(len(yt)), "held_out": held_out}
    if len(members) > 1:
        P = model.member_probabilities(model._aligned(model._check_X(Xt), st))
        K = len(model.classes_)
        out["member_accuracy"] = {n: float(np.mean(model.classes_[P[:, i * K:(i + 1) * K].argmax(1)] == yt))
                                  for i, n in enumerate(model.members_)}
    out["seconds"] = round(time.perf_counter() - t0, 1)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", default=",".join(MEMBER_NAMES))
    p.add_argument("--align", choices=("none", "euclidean"), default="euclidean")
    p.add_argument("--augment", choices=("none", "mirror"), default="none")
    p.add_argument("--epochs", type=int, default=20)
    args = p.parse_args(argv)
    print(json.dumps(run(tuple(args.members.split(",")), None if args.align == "none" else args.align,
                         None if args.augment == "none" else args.augment, args.epochs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
