"""The CSP+LDA member in a bundle: three arrays in safetensors, run inside the ONNX graph."""
import numpy as np
import pytest

from brave_sim.decode import BraveEnsemble, load_bundle, save_bundle
from brave_sim.decode.bundle import ONNX_FILE, WEIGHTS
from brave_sim.decode.models.baselines import CSPLDAClassifier, restore_csp_lda
from brave_sim.decode.onnx_export import OnnxEnsemble
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from tests.decode.conftest import make_mi_windows


@pytest.mark.parametrize("classes", [("left", "right"), ("left", "right", "idle")])
def test_restored_arrays_give_the_fitted_probabilities(classes):
    X, y, _ = make_mi_windows(10, 3, classes=classes, seed=4)
    fitted = CSPLDAClassifier().fit(X, y)
    restored = restore_csp_lda(CSPLDAClassifier(), fitted.arrays(), fitted.classes_)
    X2, _, _ = make_mi_windows(3, 3, classes=classes, seed=5)
    np.testing.assert_allclose(restored.transform(X2), fitted.transform(X2), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(restored.predict_proba(X2), fitted.predict_proba(X2), atol=1e-10)


@pytest.fixture(scope="module")
def csp_alone(tiny_params):
    X, y, groups = make_mi_windows(seed=3)
    return BraveEnsemble(members=("csp",), align="euclidean", align_predict="fitted",
                         ch_names=CYTON_DAISY_CHANNELS, **tiny_params).fit(X, y, groups=groups)


def test_a_csp_lda_bundle_round_trips_and_runs_in_onnx(csp_alone, tmp_path):
    X, _, _ = make_mi_windows(5, seed=11)
    save_bundle(csp_alone, tmp_path / "b")
    from safetensors.numpy import load_file
    assert {"csp.filters", "csp.coef", "csp.intercept"} <= set(load_file(str(tmp_path / "b" / WEIGHTS)))
    loaded, manifest = load_bundle(tmp_path / "b")
    assert manifest["members"] == ["csp"]
    want = csp_alone.predict_proba(X)
    np.testing.assert_allclose(loaded.predict_proba(X), want, atol=1e-9)
    proba, members = OnnxEnsemble(tmp_path / "b" / ONNX_FILE, loaded.classes_).run(X)
    np.testing.assert_allclose(proba, want, atol=1e-5)
    assert members.shape == (len(X), 2)


def test_csp_beside_other_members_in_one_graph(tiny_params, tmp_path):
    X, y, groups = make_mi_windows(8, 3, classes=("left", "right", "idle"), seed=2)
    ens = BraveEnsemble(members=("rf", "csp"), **tiny_params).fit(X, y, groups=groups)
    save_bundle(ens, tmp_path / "b")
    runtime = OnnxEnsemble(tmp_path / "b" / ONNX_FILE, ens.classes_)
    np.testing.assert_allclose(runtime.predict_proba(X[:30]), ens.predict_proba(X[:30]), atol=1e-5)


def test_the_online_decoder_streams_a_csp_lda_bundle(csp_alone, tmp_path):
    from brave_sim.decode.online import OnlineDecoder

    save_bundle(csp_alone, tmp_path / "b")
    decoder = OnlineDecoder.from_bundle(tmp_path / "b", engine="onnx")
    X, _, _ = make_mi_windows(2, seed=13)
    members = decoder._members(X[:1])
    assert members.shape == (2,) and np.isclose(members.sum(), 1, atol=1e-5)
