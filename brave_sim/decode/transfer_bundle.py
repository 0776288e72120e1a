"""A pretrained bundle adapted to a wearer's recordings: `brave train/calibrate --from BUNDLE`.

The wearer's session goes through the bundle's own signal path (its causal filters, its ICA
matrix, its window, step and trial start), then `brave_sim.decode.transfer.adapt`; the result
is written as a normal bundle whose manifest says where it came from (`adapted_from`: the
source bundle, the sha256 of its manifest, the method, the calibration trials, and the sha256
of the new alignment matrix, which is stored in weights.safetensors like every array).
A bundle of another montage, rate or class set than the session is refused before adapting.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from brave_sim.decode.transfer import DEFAULT_METHOD, adapt, check_calibration
from brave_sim.errors import BraveError
from brave_sim.hashing import file_sha256


def check_compatible(manifest: dict, bundle, ch_names, sfreq: float, classes) -> None:
    """Refuse a session whose channels, rate or classes are not the bundle's (one sentence)."""
    want = [str(c) for c in manifest.get("ch_names") or []]
    if want and [str(c) for c in ch_names] != want:
        raise BraveError(f"the bundle {bundle} decodes the montage {','.join(want)}; the session has "
                         f"{','.join(map(str, ch_names))}.")
    if abs(float(manifest["sfreq"]) - float(sfreq)) > 1e-6:
        raise BraveError(f"the bundle {bundle} runs at {manifest['sfreq']:g} Hz; the session is at "
                         f"{float(sfreq):g} Hz.")
    if sorted(map(str, classes)) != sorted(map(str, manifest["classes"])):
        raise BraveError(f"the bundle {bundle} decodes the classes {', '.join(manifest['classes'])}; "
                         f"the session's are {', '.join(sorted(map(str, classes)))}.")


def settings_of(manifest: dict):
    """The TrainSettings the bundle was trained with (its manifest's "training")."""
    from brave_sim.decode.train_settings import TrainSettings

    t = dict(manifest.get("training") or {})
    if not t:
        raise BraveError("the bundle's manifest does not record how it was trained (no 'training').")
    t["band"] = tuple(t["band"])
    return TrainSettings(**t)


def adapt_bundle(bundle, raws, event_map: dict, out, method: str = DEFAULT_METHOD, subjects=None,
                 metadata: dict | None = None, log=print):
    """Adapt the bundle at `bundle` to the session `raws` (one wearer); write `out`.

    Returns (adapted model, path). BraveError, before adapting, for an incompatible session or
    one too short to adapt on (transfer.MIN_TRIALS_PER_CLASS trials a class).
    """
    from brave_sim.decode.bundle import MANIFEST, load_bundle, save_bundle
    from brave_sim.decode.train import windows_of

    bundle = Path(bundle)
    model, manifest = load_bundle(bundle)
    for raw in raws:
        check_compatible(manifest, bundle, raw.ch_names, raw.info["sfreq"], set(event_map.values()))
    settings = settings_of(manifest)
    ica = np.asarray(manifest["ica_matrix"], np.float64)
    X, y, trials, subj = windows_of(raws, event_map, settings, ica, subjects)
    counts = check_calibration(y, model.classes_, trials)
    log(f"adapting {bundle} ({method}) on {len(y)} windows of {sum(counts.values())} trials "
        f"({', '.join(f'{n} {c}' for c, n in counts.items())})")
    adapted = adapt(model, X, y, method, groups=trials)
    matrix = np.ascontiguousarray(adapted.alignment_matrix_, np.float64)
    keep = ("ica", "filters", "step", "tmin", "training")
    meta = {k: manifest[k] for k in keep if k in manifest}
    meta.update(ica_matrix=ica, event_map=event_map, metrics={"cohort": manifest.get("metrics")},
                adapted_from={"bundle": str(bundle), "manifest_sha256": file_sha256(bundle / MANIFEST),
                              "data": manifest.get("data"), "method": method,
                              "calibration_trials": counts, "calibration_windows": int(len(y)),
                              "alignment_matrix_sha256": hashlib.sha256(matrix.tobytes()).hexdigest()})
    meta.update(metadata or {})
    path = save_bundle(adapted, out, meta)
    log(f"bundle written to {path}")
    return adapted, path
