"""Model bundles: a folder a fitted BraveEnsemble is saved to and loaded from without pickle.

    manifest.json      classes, channels, rate, window, filters, ICA matrix, ensemble parameters,
                       versions, metrics, and the sha256 of every other file
    weights.safetensors  torch state dicts ("lstm.*", "cnn.*") and the learned arrays
                       ("rf.csp_filters", "csp.filters/coef/intercept", "ts.references/coef/intercept",
                       "meta.*")
    forest.skops       the Random Forest (skops, loaded with an explicit trusted-type list)
    ensemble.onnx      the whole ensemble as one ONNX graph (optional)
    MODEL_CARD.md      optional documentation (kept when a bundle is re-saved; never parsed)

Loading checks the whole folder first and refuses, before any file is parsed, a file that is
not listed, a hash that does not match, or anything that looks like a pickle.
"""
from __future__ import annotations

import json
import platform
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import torch
from safetensors.numpy import load_file as load_arrays
from safetensors.numpy import save_file as save_arrays

from brave_sim.decode.models.members import BUNDLED_MEMBERS
from brave_sim.errors import BraveError
from brave_sim.hashing import check_sha256, file_sha256

FORMAT = "brave-decoder-bundle"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
WEIGHTS = "weights.safetensors"
FOREST = "forest.skops"
ONNX_FILE = "ensemble.onnx"
#: The only types a forest file may hold beyond skops' defaults (sklearn estimators, numpy).
TRUSTED_FOREST_TYPES: tuple[str, ...] = ("sklearn.tree._tree.Tree",)
#: Documentation a bundle folder may hold unlisted (never parsed; still checked for pickles).
DOC_FILES: tuple[str, ...] = ("MODEL_CARD.md", "README.md")
_PICKLE_SUFFIXES = (".pkl", ".pickle", ".joblib", ".pt", ".pth", ".ckpt", ".npy.pkl", ".dill")


# ---------------------------------------------------------------- save
def save_bundle(model, path, metadata: dict | None = None, onnx: bool = True) -> Path:
    """Write a fitted BraveEnsemble to the folder `path` (replaced if it is a bundle already).

    metadata: merged into the manifest; the decoder reads "ica_matrix", "filters", "window",
    "step", "metrics", "training" from it (the ICA matrix defaults to the identity).
    """
    path = Path(path)
    unbundled = [n for n in model.members_ if n not in BUNDLED_MEMBERS]
    if unbundled:
        raise BraveError(f"the member(s) {', '.join(unbundled)} cannot be saved in a bundle yet "
                         f"(bundles hold {', '.join(BUNDLED_MEMBERS)}); train with those members.")
    if path.exists() and any(path.iterdir()) and not (path / MANIFEST).exists():
        raise BraveError(f"{path} exists and is not a decoder bundle; choose another --out.")
    docs = {n: (path / n).read_bytes() for n in DOC_FILES if (path / n).is_file()}  # kept
    meta = dict(metadata or {})
    n_ch = int(model.n_channels_)
    ica = np.asarray(meta.pop("ica_matrix", np.eye(n_ch)), dtype=np.float64)
    if ica.shape != (n_ch, n_ch):
        raise BraveError(f"the ICA matrix is {ica.shape}, the model has {n_ch} channels.")
    arrays: dict[str, np.ndarray] = {"alignment_matrix": np.asarray(model.alignment_matrix_, np.float64)}
    for name, member in model.members_.items():
        if name == "rf":
            arrays["rf.csp_filters"] = np.asarray(member.csp_filters_, np.float64)
        elif name == "csp":
            arrays.update({f"csp.{k}": v for k, v in member.arrays().items()})
        elif name == "ts":
            from brave_sim.decode.models.tangent import tangent_arrays

            arrays.update({f"ts.{k}": v for k, v in tangent_arrays(member).items()})
        else:
            for key, tensor in member.module_.state_dict().items():
                arrays[f"{name}.{key}"] = tensor.detach().cpu().numpy()
    if model.meta_ is not None:
        arrays["meta.coef"] = np.asarray(model.meta_.coef_, np.float64)
        arrays["meta.intercept"] = np.asarray(model.meta_.intercept_, np.float64)
    ch_names = list(model.ch_names) if model.ch_names is not None else meta.get("ch_names")
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "classes": [str(c) for c in model.classes_],
        "ch_names": ch_names,
        "sfreq": float(model.sfreq),
        "window": int(model.n_samples_),
        "members": list(model.members_),
        "params": _jsonable(model.get_params()),
        "ica_matrix": ica.tolist(),
        "versions": _versions(),
        **_jsonable(meta),
    }
    with tempfile.TemporaryDirectory(dir=path.parent if path.parent.exists() else None) as tmp:
        tmp = Path(tmp)
        # safetensors writes the raw buffer: a Fortran-ordered array (sklearn's coef_ is one)
        # would come back scrambled
        save_arrays({k: np.ascontiguousarray(v) for k, v in arrays.items()}, str(tmp / WEIGHTS))
        if "rf" in model.members_:
            import skops.io as sio

            sio.dump(model.members_["rf"].forest_, tmp / FOREST, compression=zipfile.ZIP_DEFLATED)
        if onnx:
            from brave_sim.decode.onnx_export import export_onnx

            export_onnx(model, tmp / ONNX_FILE)
        manifest["files"] = {f.name: file_sha256(f) for f in sorted(tmp.iterdir())}
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1))
        if path.exists():
            shutil.rmtree(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(tmp, path)
        for name, content in docs.items():
            (path / name).write_bytes(content)
    path.chmod(0o755)
    for f in path.iterdir():
        f.chmod(0o644)
    return path


# ---------------------------------------------------------------- load
def verify_bundle(path) -> dict:
    """Check the folder without parsing any model file; return the manifest or raise BraveError."""
    path = Path(path)
    if not (path / MANIFEST).is_file():
        raise BraveError(f"{path} is not a decoder bundle (no {MANIFEST}).")
    for f in sorted(path.rglob("*")):
        if f.is_file() and _looks_like_pickle(f):
            raise BraveError(f"bundle {path} holds a pickle ({f.name}); refusing to load it.")
    try:
        manifest = json.loads((path / MANIFEST).read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BraveError(f"{path / MANIFEST} is not valid JSON ({exc}).") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise BraveError(f"{path / MANIFEST} is not a {FORMAT} manifest.")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise BraveError(f"bundle {path} has format version {manifest.get('format_version')}, "
                         f"this decoder reads version {FORMAT_VERSION}.")
    listed = manifest.get("files")
    if not isinstance(listed, dict) or WEIGHTS not in listed:
        raise BraveError(f"{path / MANIFEST} lists no files with their sha256.")
    present = {str(f.relative_to(path)) for f in path.rglob("*") if f.is_file()} - {MANIFEST, *DOC_FILES}
    extra = sorted(present - set(listed))
    if extra:
        raise BraveError(f"bundle {path} holds files its manifest does not list ({', '.join(extra)}).")
    for name, digest in listed.items():
        f = path / name
        if not f.is_file():
            raise BraveError(f"bundle {path} lacks {name}, which its manifest lists.")
        check_sha256(f, digest, f"bundle file {name}", fix="restore the bundle or train it again")
    return manifest


def load_bundle(path):
    """(BraveEnsemble, manifest) from a bundle folder, after `verify_bundle`."""
    from sklearn.linear_model import LogisticRegression

    from brave_sim.decode.models.ensemble import BraveEnsemble

    path = Path(path)
    manifest = verify_bundle(path)
    params = dict(manifest["params"])
    params["members"] = tuple(params["members"])
    if params.get("ch_names") is not None:
        params["ch_names"] = tuple(params["ch_names"])
    model = BraveEnsemble(**params)
    arrays = load_arrays(str(path / WEIGHTS))
    classes = np.asarray(manifest["classes"])
    model.classes_ = classes
    model.n_channels_ = len(arrays["alignment_matrix"])
    model.n_samples_ = int(manifest["window"])
    model.alignment_matrix_ = arrays["alignment_matrix"]
    model.members_ = {}
    for name in manifest["members"]:
        member = model.make_member(name)
        member.classes_ = classes
        if name == "rf":
            member.csp_filters_ = arrays["rf.csp_filters"]
            member.forest_ = _load_forest(path / FOREST)
        elif name == "csp":
            from brave_sim.decode.models.baselines import restore_csp_lda

            restore_csp_lda(member, {k[4:]: v for k, v in arrays.items() if k.startswith("csp.")}, classes)
        elif name == "ts":
            from brave_sim.decode.models.tangent import restore_tangent

            restore_tangent(member, {k[3:]: v for k, v in arrays.items() if k.startswith("ts.")},
                            classes)
        else:
            member.n_channels_, member.n_samples_ = model.n_channels_, model.n_samples_
            module = member._build(model.n_channels_, model.n_samples_, len(classes))
            state = {k[len(name) + 1:]: torch.from_numpy(v.copy()) for k, v in arrays.items()
                     if k.startswith(name + ".")}
            module.load_state_dict(state)
            member.module_ = module.eval()
        model.members_[name] = member
    model.meta_ = None
    if "meta.coef" in arrays:
        meta = LogisticRegression()
        meta.coef_ = arrays["meta.coef"]
        meta.intercept_ = arrays["meta.intercept"]
        meta.classes_ = classes
        meta.n_features_in_ = meta.coef_.shape[1]
        model.meta_ = meta
    return model, manifest


def _load_forest(file: Path):
    import skops.io as sio

    untrusted = sio.get_untrusted_types(file=file)
    unexpected = sorted(set(untrusted) - set(TRUSTED_FOREST_TYPES))
    if unexpected:
        raise BraveError(f"{file} holds types outside the trusted list ({', '.join(unexpected)}).")
    return sio.load(file, trusted=list(TRUSTED_FOREST_TYPES))


# ---------------------------------------------------------------- helpers
def _is_pickle_bytes(head: bytes) -> bool:
    """Pickle protocol 2-5 streams start with PROTO (0x80) and the protocol number."""
    return len(head) >= 2 and head[0] == 0x80 and 2 <= head[1] <= 5


def _looks_like_pickle(file: Path) -> bool:
    if file.name.lower().endswith(_PICKLE_SUFFIXES):
        return True
    with open(file, "rb") as fh:
        head = fh.read(4)
    if _is_pickle_bytes(head):
        return True
    if head[:2] == b"PK" and zipfile.is_zipfile(file):  # skops, torch.save: zip archives
        try:
            with zipfile.ZipFile(file) as zf:
                for info in zf.infolist():
                    if info.filename.lower().endswith(_PICKLE_SUFFIXES):
                        return True
                    with zf.open(info) as member:
                        if _is_pickle_bytes(member.read(2)):
                            return True
        except zipfile.BadZipFile:
            return True  # an archive that cannot be inspected is not trusted
    return False


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _versions() -> dict:
    import mne
    import onnxruntime
    import sklearn

    from brave_sim import __version__ as brave_version

    return {"brave_sim": brave_version, "python": platform.python_version(), "numpy": np.__version__,
            "torch": torch.__version__, "scikit-learn": sklearn.__version__, "mne": mne.__version__,
            "onnxruntime": onnxruntime.__version__}
