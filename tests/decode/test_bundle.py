"""Bundles round-trip without pickle and refuse altered or pickled content before parsing it."""
import json
import pickle
import shutil
import zipfile

import numpy as np
import pytest

from brave_sim.decode.bundle import FOREST, MANIFEST, WEIGHTS, load_bundle, save_bundle
from brave_sim.errors import BraveError


@pytest.fixture()
def bundle_copy(tiny_bundle, tmp_path):
    dest = tmp_path / "copy"
    shutil.copytree(tiny_bundle, dest)
    return dest


def test_round_trip_gives_identical_probabilities(fitted_tiny, tiny_bundle, mi_windows):
    X = mi_windows[0][:12]
    model, manifest = load_bundle(tiny_bundle)
    np.testing.assert_allclose(model.predict_proba(X), fitted_tiny.predict_proba(X), atol=1e-9)
    assert manifest["classes"] == ["left", "right"]
    assert len(manifest["ica_matrix"]) == 16 and manifest["window"] == 150
    assert set(manifest["files"]) >= {WEIGHTS, FOREST}
    assert manifest["metrics"] == {"note": "test"}


def test_altered_file_is_refused(bundle_copy):
    weights = bundle_copy / WEIGHTS
    data = bytearray(weights.read_bytes())
    data[-1] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(BraveError, match="altered"):
        load_bundle(bundle_copy)


class _Boom:
    """Unpickling this would run code; the loader must never get that far."""

    def __reduce__(self):
        return (exec, ("raise SystemExit('pickle executed')",))


def test_pickle_is_refused_even_when_listed_with_a_correct_hash(bundle_copy):
    from brave_sim.hashing import file_sha256

    (bundle_copy / "extra.bin").write_bytes(pickle.dumps(_Boom()))
    manifest = json.loads((bundle_copy / MANIFEST).read_text())
    manifest["files"]["extra.bin"] = file_sha256(bundle_copy / "extra.bin")
    (bundle_copy / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(BraveError, match="pickle"):
        load_bundle(bundle_copy)


def test_pickle_inside_a_zip_in_place_of_the_forest_is_refused(bundle_copy):
    forest = bundle_copy / FOREST
    forest.unlink()
    with zipfile.ZipFile(forest, "w") as zf:  # what torch.save writes: a zip holding data.pkl
        zf.writestr("archive/data.pkl", pickle.dumps(_Boom()))
    with pytest.raises(BraveError, match="pickle"):
        load_bundle(bundle_copy)


def test_unlisted_file_is_refused(bundle_copy):
    (bundle_copy / "notes.txt").write_text("hello")
    with pytest.raises(BraveError, match="does not list"):
        load_bundle(bundle_copy)


def test_not_a_bundle_and_overwriting_a_foreign_folder_are_refused(fitted_tiny, tmp_path):
    with pytest.raises(BraveError, match="not a decoder bundle"):
        load_bundle(tmp_path)
    (tmp_path / "thesis.tex").write_text("precious")
    with pytest.raises(BraveError, match="not a decoder bundle"):
        save_bundle(fitted_tiny, tmp_path)
    assert (tmp_path / "thesis.tex").exists()


def test_three_class_round_trip_keeps_the_meta_classifier(tmp_path, tiny_params):
    """sklearn's multinomial coef_ is Fortran-ordered: it must survive safetensors unscrambled."""
    from brave_sim.decode import BraveEnsemble
    from tests.decode.conftest import make_mi_windows

    X, y, groups = make_mi_windows(8, 3, classes=("left", "right", "idle"), seed=1)
    ens = BraveEnsemble(members=("rf", "cnn"), **tiny_params).fit(X, y, groups=groups)
    model, _ = load_bundle(save_bundle(ens, tmp_path / "three", onnx=False))
    np.testing.assert_allclose(model.predict_proba(X), ens.predict_proba(X), atol=1e-9)


def test_model_card_is_allowed_and_kept_on_resave(bundle_copy, fitted_tiny):
    (bundle_copy / "MODEL_CARD.md").write_text("# card")
    load_bundle(bundle_copy)
    save_bundle(fitted_tiny, bundle_copy, onnx=False)
    assert (bundle_copy / "MODEL_CARD.md").read_text() == "# card"
