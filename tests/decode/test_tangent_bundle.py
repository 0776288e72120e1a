"""A tangent-space member in a bundle: arrays in safetensors/JSON, run beside the ONNX graph."""
import json

import numpy as np
import pytest

from brave_sim.decode import BraveEnsemble, load_bundle, save_bundle
from brave_sim.decode.bundle import ONNX_FILE, WEIGHTS
from brave_sim.decode.onnx_export import TS_INPUT, TS_METADATA, OnnxEnsemble, export_onnx
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from tests.decode.conftest import make_mi_windows


@pytest.fixture(scope="module")
def with_ts(tiny_params):
    X, y, groups = make_mi_windows(seed=3)
    return BraveEnsemble(members=("cnn", "rf", "ts"), align="euclidean", align_predict="fitted",
                         ch_names=CYTON_DAISY_CHANNELS, **tiny_params).fit(X, y, groups=groups)


def test_bundle_round_trip_keeps_ts_probabilities(with_ts, tmp_path):
    X, _, _ = make_mi_windows(5, seed=11)
    save_bundle(with_ts, tmp_path / "b")
    manifest = json.loads((tmp_path / "b/manifest.json").read_text())
    assert manifest["members"] == ["cnn", "rf", "ts"]
    from safetensors.numpy import load_file
    assert {"ts.references", "ts.coef", "ts.intercept"} <= set(load_file(str(tmp_path / "b" / WEIGHTS)))
    loaded, _ = load_bundle(tmp_path / "b")
    np.testing.assert_allclose(loaded.predict_proba(X), with_ts.predict_proba(X), atol=1e-5)
    runtime = OnnxEnsemble(tmp_path / "b" / ONNX_FILE, loaded.classes_)
    proba, members = runtime.run(X)
    np.testing.assert_allclose(proba, with_ts.predict_proba(X), atol=1e-5)
    assert members.shape == (len(X), 3 * 2)


def test_onnx_graph_takes_ts_probabilities_as_input(with_ts):
    model = export_onnx(with_ts)
    assert [i.name for i in model.graph.input] == ["windows", TS_INPUT]
    meta = json.loads({p.key: p.value for p in model.metadata_props}[TS_METADATA])
    np.testing.assert_array_equal(np.asarray(meta["references"]), with_ts.members_["ts"].references_)
    # the ts slot of "members" is exactly what the numpy side computed
    X, _, _ = make_mi_windows(3, seed=12)
    runtime = OnnxEnsemble(model, with_ts.classes_)
    ts_python = with_ts.members_["ts"].predict_proba(with_ts._aligned(X.astype(float), None,
                                                                      with_ts.alignment_matrix_))
    np.testing.assert_allclose(runtime.run(X)[1][:, 4:6], ts_python, atol=1e-5)


def test_online_decoder_runs_a_bundle_with_ts(with_ts, tmp_path):
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.onnx_export import OnnxEnsemble as Engine

    save_bundle(with_ts, tmp_path / "b")
    decoder = OnlineDecoder.from_bundle(tmp_path / "b", engine="onnx")
    assert isinstance(decoder.engine, Engine) and decoder.engine.tangent is not None
    X, _, _ = make_mi_windows(2, seed=13)
    members = decoder._members(X[:1])
    assert members.shape == (6,) and np.allclose(members.reshape(3, 2).sum(1), 1, atol=1e-5)
