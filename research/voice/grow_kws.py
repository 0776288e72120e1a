"""Grow the shipped keyword-spotting ensemble with more seeds, then re-tune its threshold.

    python -m research.voice.grow_kws --seeds 3 4 5 6 7 8 --out DIR [--model-dir research/voice/models]

It writes a candidate folder (`--out`, never the shipped one unless named): measure it with
`benchmarks/bench_voice_backends.py --backends kws --model-dir DIR` before copying it over.

Averaging more independently seeded nets is the cheapest gain left per CPU minute: each extra net
is trained exactly like the shipped ones (`train_kws._train_one`, same cached features, epochs and
width), so no new data or recipe is involved. The rejection threshold is then chosen again on the
validation speakers' real clips *through the VAD, as the recogniser runs them* (lowest threshold
with <= 2 % false accepts on their other speech and noise); the test speakers are never looked at.
Trained nets are cached (`<cache>/kws_net_seed<k>.safetensors`) so a rerun only exports.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from brave_sim.hashing import file_sha256
from brave_sim.paths import shared_data_dir
from brave_sim.voice._audio import default_cache_dir
from brave_sim.voice.dataset import SILENCE, UNKNOWN, load_split, tuning_pieces
from brave_sim.voice.features import fit_to_clip, log_mel
from research.voice.train_kws import MODELS_DIR


def validation_features(data: Path, split_path: Path):
    """Log-mel of every validation-speaker clip and validation noise segment as the recogniser
    sees it (Silero VAD trim, centred in one second), with its folder; None where the VAD
    finds no speech (the recogniser rejects those before the network)."""
    from brave_sim.voice.vad import SileroVAD

    vad = SileroVAD()
    folders, feats = [], []
    for c, piece in tuning_pieces(data, load_split(split_path)["speakers"]["val"]):
        speech = vad.trim(piece)
        folders.append(c.folder)
        feats.append(None if speech is None or len(speech) == 0 else log_mel(fit_to_clip(speech)[None])[0])
    return folders, feats


def tune_threshold_on(proba: np.ndarray, folders: list[str], passed: np.ndarray, classes: list[str],
                      max_fa: float = 0.02) -> float:
    """Lowest threshold (0.01 steps) whose accepts on non-command speech and on noise each stay
    <= max_fa; clips the VAD stopped count as rejected."""
    words = set(classes) - {UNKNOWN, SILENCE}
    top, conf = proba.argmax(1), proba.max(1)
    is_word = np.isin(top, [classes.index(w) for w in words]) & passed
    other = np.array([f not in words and f != SILENCE for f in folders])
    noise = np.array([f == SILENCE for f in folders])
    for th in np.arange(0.30, 0.995, 0.01):
        accepted = is_word & (conf >= th)
        if all(accepted[m].sum() <= max_fa * max(1, m.sum()) for m in (other, noise)):
            return float(round(th, 2))
    return 0.99


def _net_weights(seed: int, cache: Path, data: Path, meta: dict):
    """One more ensemble member trained as the shipped ones were (cached by seed)."""
    from safetensors.torch import load_file, save_file

    from research.voice._kws_net import KeywordNet
    from research.voice.train_kws import _features, _train_one

    path = cache / f"kws_net_seed{seed}.safetensors"
    width, classes = int(meta["width"]), meta["classes"]
    net = KeywordNet(len(classes), width)
    if path.exists():
        net.load_state_dict(load_file(str(path)))
        return net.eval()
    xtr, ytr, xva, yva, _ = _features(data, int(meta["seed"]), 60, 10, cache, bool(meta.get("vtlp")))
    net = _train_one(xtr, ytr, xva, yva, len(classes), 10, int(meta["epochs"]), seed, width)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in net.state_dict().items()}, str(path))
    return net.eval()


def load_ensemble(model_dir: Path):
    """The shipped ensemble's nets, from kws.safetensors."""
    from safetensors.torch import load_file

    from research.voice._kws_net import KeywordNet

    meta = json.loads((model_dir / "kws.json").read_text())
    state = load_file(str(model_dir / "kws.safetensors"))
    nets = []
    for k in range(int(meta["n_nets"])):
        net = KeywordNet(len(meta["classes"]), int(meta["width"]))
        prefix = f"nets.{k}."
        net.load_state_dict({name[len(prefix):]: v for name, v in state.items() if name.startswith(prefix)})
        nets.append(net.eval())
    return nets, meta


def grow(seeds, model_dir: Path = MODELS_DIR, out: Path | None = None, data: Path | None = None,
         cache: Path | None = None, threads: int = 1) -> dict:
    import warnings

    import torch
    from safetensors.torch import save_file

    from research.voice._kws_net import KeywordEnsemble

    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    data = data or shared_data_dir() / "speech"
    cache = cache or default_cache_dir()
    out = out or model_dir
    nets, meta = load_ensemble(model_dir)
    nets += [_net_weights(int(s), cache, data, meta) for s in seeds]
    ensemble = KeywordEnsemble(nets).eval()
    folders, feats = validation_features(data, model_dir / "kws_split.json")
    passed = np.array([f is not None for f in feats])
    x = np.stack([f for f in feats if f is not None])
    proba = np.zeros((len(feats), len(meta["classes"])), np.float32)
    with torch.no_grad():
        proba[passed] = ensemble(torch.from_numpy(x)).numpy()
    threshold = tune_threshold_on(proba, folders, passed, meta["classes"])
    out.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in ensemble.state_dict().items()}, str(out / "kws.safetensors"))
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    torch.onnx.export(ensemble, (torch.from_numpy(x[:1]),), str(out / "kws.onnx"), dynamo=False,
                      input_names=["logmel"], output_names=["probs"], opset_version=17,
                      dynamic_axes={"logmel": {0: "batch"}, "probs": {0: "batch"}})
    new = dict(meta)
    new.update({"n_nets": len(nets), "seeds": [int(meta["seed"]) + k for k in range(int(meta["n_nets"]))]
                + [int(s) for s in seeds], "threshold": threshold,
                "threshold_note": "lowest softmax threshold (0.01 steps) whose false accepts on the "
                "validation speakers' real other speech and on validation noise (through the VAD, as "
                "the recogniser runs) each stay <= 2%; never tuned on the test speakers",
                "grown_by": "research.voice.grow_kws"})
    new.pop("threshold_tuned_in_training", None)
    new["sha256"] = {f: file_sha256(out / f) for f in ("kws.onnx", "kws.safetensors")}
    (out / "kws.json").write_text(json.dumps(new, indent=1) + "\n")
    if out != model_dir:
        (out / "kws_split.json").write_text((model_dir / "kws_split.json").read_text())
    print(f"{len(nets)} nets, threshold {threshold:.2f}; wrote {out} in {time.perf_counter() - t0:.0f} s")
    return new


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", required=True, help="seeds of the nets to add")
    p.add_argument("--model-dir", type=Path, default=MODELS_DIR, help="the ensemble to grow")
    p.add_argument("--out", type=Path, required=True, help="candidate model folder to write")
    p.add_argument("--data", type=Path, default=None)
    p.add_argument("--cache", type=Path, default=None)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args(argv)
    grow(a.seeds, a.model_dir, a.out, a.data, a.cache, a.threads)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
