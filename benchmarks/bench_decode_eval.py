"""Evaluation costs on real data: cutting windows, and per model the fit time, the batched
prediction time per window and the single-window latency (p50/p99, one thread) at 150 samples.

Data: EEGMMIDB S002+S003 imagery runs (16 Cyton positions, 125 Hz). One fold: S002 trains,
S003 tests (leave-one-subject-out). Deep members with few epochs (the figure is their cost, not
their accuracy). Prints figures; asserts nothing.

Run: nice -n 10 .venv/bin/python benchmarks/bench_decode_eval.py [--epochs 5]
"""
from __future__ import annotations

import argparse
import time

import mne
import numpy as np
import torch

from brave_sim.decode.evaluation.datasets import load_trials, window_set
from brave_sim.decode.evaluation.evaluate import _fit, default_model_factories, time_single_window
from brave_sim.paths import shared_data_dir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    mne.set_log_level("WARNING")
    root = shared_data_dir() / "eeg/eegmmidb16"
    t0 = time.perf_counter()
    trials = load_trials([root / "S002", root / "S003"], "T1=left,T2=right")
    t1 = time.perf_counter()
    cut = []
    for _ in range(5):
        s = time.perf_counter()
        ws = window_set(trials, 150, 25)
        cut.append(time.perf_counter() - s)
    print(f"load+filter+cut trials: {t1 - t0:.2f} s for {len(trials)} trials (6 EDF files)")
    print(f"windowing: {len(ws.y)} windows in {np.median(cut) * 1e3:.1f} ms (median of 5) = "
          f"{len(ws.y) / np.median(cut) / 1e3:.0f} k windows/s")
    train, test = ws.subject_ids == "S002", ws.subject_ids == "S003"
    factories = default_model_factories()
    params = {"ensemble": {"epochs": args.epochs}, "lstm": {"epochs": args.epochs}, "cnn": {"epochs": args.epochs}}
    print(f"{'model':9s} {'fit s':>7s} {'batched ms/window':>18s} {'1-window p50 ms':>16s} {'p99 ms':>8s} {'acc S003':>9s}")
    for name, factory in factories.items():
        est = factory(trials.sfreq, trials.ch_names, 0, **params.get(name, {}))
        s = time.perf_counter()
        _fit(est, ws.X[train], ws.y[train], ws.trial_ids[train])
        fit_s = time.perf_counter() - s
        s = time.perf_counter()
        pred = est.predict(ws.X[test])
        batched = (time.perf_counter() - s) / test.sum() * 1e3
        lat = time_single_window(est, ws.X[test], repeats=args.repeats)
        print(f"{name:9s} {fit_s:7.2f} {batched:18.3f} {lat['p50_ms']:16.3f} {lat['p99_ms']:8.3f} "
              f"{np.mean(pred == ws.y[test]):9.3f}")


if __name__ == "__main__":
    main()
