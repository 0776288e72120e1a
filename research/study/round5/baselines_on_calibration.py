"""Round 5's check that the decoder is not what limits a calibrated subject: CSP+LDA and TS+LR
(brave_sim.decode.models.baselines) trained on the same calibration session as
make_calibrated_bundles.py (cohort 7, seed 1000 + subject, `--trials` cues per class, the
training path's filters, ICA and windows) and scored on its separate session (seed 2000 +
subject, 10 cues per class), 3 classes.

    .venv/bin/python -m research.study.round5.baselines_on_calibration --subjects 3,4,7,9 [--trials 20]
"""
import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

EVENTS = {"left": "left", "right": "right", "idle": "idle"}


def main() -> int:
    import mne
    import numpy as np

    from brave_sim.decode.models.baselines import make_csp_lda, make_ts_lr
    from brave_sim.session.calibration import record_calibration
    from brave_sim.decode.train import TrainSettings, fit_ica, windows_of

    mne.set_log_level("ERROR")
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--subjects", default="3,4,7,9")
    p.add_argument("--trials", type=int, default=20)
    args = p.parse_args()
    quiet = lambda *a: None  # noqa: E731
    for subject in (int(s) for s in args.subjects.split(",")):
        train = record_calibration("synthetic", args.trials, seed=1000 + subject, subject=subject,
                                   cohort_seed=7, log=quiet)
        test = record_calibration("synthetic", 10, seed=2000 + subject, subject=subject,
                                  cohort_seed=7, log=quiet)
        settings = TrainSettings()
        ica, _ = fit_ica([train], settings)
        X, y, _, _ = windows_of([train], EVENTS, settings, ica)
        Xt, yt, _, _ = windows_of([test], EVENTS, settings, ica)
        scores = {name: float(np.mean(make().fit(X.astype(np.float64), y)
                                      .predict(Xt.astype(np.float64)) == yt))
                  for name, make in (("CSP+LDA", make_csp_lda), ("TS+LR", make_ts_lr))}
        print(f"subject {subject} ({args.trials} cues per class): "
              + ", ".join(f"{k} {v:.3f}" for k, v in scores.items()), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
