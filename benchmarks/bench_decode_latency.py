"""Time per decision for one window on one core: the ensemble in Python (torch, one thread) and in
onnxruntime (one thread), the whole OnlineDecoder tick, and tangent space + LR (pyRiemann).

Usage: .venv/bin/python benchmarks/bench_decode_latency.py [--bundle models/default] [--n 1000]
Prints p50 / p99 in milliseconds. Goal (issue 3): p99 < 2 ms with onnxruntime. The windows are
cut at the bundle's own length (150 samples for models/default, 500 for a whole-trial bundle)
from a synthetic session; a bundle with a ts member runs it beside the graph (numpy).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch


def _times(fn, n: int, warmup: int = 30) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out * 1e3


def _row(name: str, ms: np.ndarray) -> None:
    print(f"{name:<38} p50 {np.percentile(ms, 50):7.3f} ms   p99 {np.percentile(ms, 99):7.3f} ms"
          f"   max {ms.max():7.3f} ms")


def main() -> None:
    from pyriemann.estimation import Covariances
    from pyriemann.tangentspace import TangentSpace
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline

    from brave_sim.decode.bundle import ONNX_FILE, load_bundle
    from brave_sim.decode.models.features import apply_spatial
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.onnx_export import OnnxEnsemble
    from brave_sim.decode.train import TrainSettings, synthetic_raws, windows_of
    from brave_sim.interfaces import Chunk
    from brave_sim.paths import MODELS

    p = argparse.ArgumentParser()
    p.add_argument("--bundle", default=str(MODELS / "default"))
    p.add_argument("--n", type=int, default=1000)
    args = p.parse_args()
    torch.set_num_threads(1)

    model, manifest = load_bundle(args.bundle)
    print(f"bundle {args.bundle}: members {manifest['members']}, classes {manifest['classes']}, "
          f"window {manifest['window']} x {len(manifest['ch_names'])} ch; torch threads "
          f"{torch.get_num_threads()}")
    raws = synthetic_raws(1, 6, seed=99)
    event_map = {c: c for c in manifest["classes"]}
    window = int(manifest["window"])
    settings = TrainSettings(window=window, step=25, tmin=0.0 if window > 150 else 0.5)
    X, y, _, _ = windows_of(raws, event_map, settings, np.asarray(manifest["ica_matrix"]))
    rng = np.random.default_rng(0)
    picks = rng.integers(0, len(X), size=args.n + 100)
    it = iter(np.tile(picks, 3))

    def python_path():
        w = X[next(it)][None].astype(np.float64)
        model.combine(model.member_probabilities(apply_spatial(model.alignment_matrix_, w)))

    runtime = OnnxEnsemble(Path(args.bundle) / ONNX_FILE, model.classes_, n_threads=1)

    def onnx_path():
        runtime.run(X[next(it)][None])

    ts_lr = make_pipeline(Covariances("oas"), TangentSpace(), LogisticRegression(max_iter=1000))
    ts_lr.fit(X.astype(np.float64), y)

    def ts_lr_path():
        ts_lr.predict_proba(X[next(it)][None].astype(np.float64))

    decoder = OnlineDecoder.from_bundle(args.bundle, engine="onnx", decision_rate_hz=None)
    stream = np.concatenate(list(X[:20]), axis=1)
    state = {"i": 0, "t": 0.0}

    def online_tick():
        i = state["i"] % (stream.shape[1] - 1)
        state["t"] += 1 / 125
        decoder.push(Chunk(stream[:, i:i + 1], np.array([state["t"]]), {}))
        state["i"] += 1
        decoder.decide(state["t"])

    for _ in range(150):
        online_tick()
    _row("ensemble, Python path (torch 1 thread)", _times(python_path, args.n))
    _row("ensemble, onnxruntime (1 thread)", _times(onnx_path, args.n))
    _row("OnlineDecoder push+decide (onnx)", _times(online_tick, args.n))
    _row("tangent space + LR (pyRiemann)", _times(ts_lr_path, args.n))
    size = sum(f.stat().st_size for f in Path(args.bundle).iterdir())
    print(f"bundle size {size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
