"""EEGNet and the band-power LSTM (issue 17): scikit-learn estimators, bundleable members."""
import json

import numpy as np
import pytest
from sklearn.base import clone

from brave_sim.decode import BraveEnsemble
from brave_sim.decode.models.bandpower_lstm import BandPowerFrontEnd, BandPowerLSTMClassifier
from brave_sim.decode.models.eegnet import EEGNetClassifier
from brave_sim.decode.models.members import BUNDLED_MEMBERS, NET_MEMBERS
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ
from tests.decode.conftest import make_mi_windows

NEW = {"eegnet": lambda: EEGNetClassifier(F1=4, D=2, epochs=2, batch_size=32, random_state=3),
       "bplstm": lambda: BandPowerLSTMClassifier(hidden=8, epochs=2, batch_size=32, random_state=3)}


@pytest.mark.parametrize("name", NEW)
def test_estimator_contract(name, mi_windows):
    X, y, _ = mi_windows
    est = NEW[name]()
    twin = clone(est)
    assert twin.get_params() == est.get_params()
    assert not [a for a in vars(twin) if a.endswith("_")]   # nothing learned before fit
    twin.fit(X, y)
    proba = twin.predict_proba(X[:10])
    assert proba.shape == (10, 2)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-6)
    assert set(twin.predict(X[:10])) <= {"left", "right"}
    assert list(twin.classes_) == ["left", "right"]
    assert twin.transform(X[:3]).shape[0] == 3
    again = clone(est).fit(X, y)   # the same seed on the same machine: the same weights
    np.testing.assert_array_equal(again.predict_proba(X[:10]), proba)


def test_new_nets_are_bundled_graph_members():
    assert {"eegnet", "bplstm"} <= set(NET_MEMBERS) <= set(BUNDLED_MEMBERS)
    ens = BraveEnsemble(sfreq=125.0, epochs=7, val_fraction=0.2, patience=3, dropout=0.5)
    eegnet = ens.make_member("eegnet")
    assert (eegnet.F1, eegnet.D, eegnet.dropout, eegnet.kernel_length) == (8, 2, 0.25, 64)
    assert (eegnet.epochs, eegnet.val_fraction, eegnet.patience) == (7, 0.2, 3)
    lstm = ens.make_member("bplstm")
    assert (lstm.hidden, lstm.sfreq, lstm.val_fraction) == (64, 125.0, 0.2)


def test_band_power_front_end_separates_mu_from_beta():
    front = BandPowerFrontEnd(CYTON_DAISY_SFREQ)
    t = np.arange(500) / CYTON_DAISY_SFREQ
    x = np.zeros((2, 2, 500), np.float32)
    x[0, 0] = np.sin(2 * np.pi * 10.5 * t)    # mu on channel 0 of window 0
    x[1, 1] = np.sin(2 * np.pi * 21.0 * t)    # beta on channel 1 of window 1
    import torch

    out = front(torch.from_numpy(x)).numpy()  # (window, channel * band, frame)
    assert out.shape == (2, 4, front.n_frames(500)) and front.n_frames(500) == 15
    assert np.all(out[0, 0] > out[0, 1] + 3)     # channel 0: mu >> beta (log power)
    assert np.all(out[1, 3] > out[1, 2] + 3)     # channel 1: beta >> mu
    assert np.all(out[0, 0] > out[0, 2] + 10)    # the silent channel holds no power


def test_band_power_lstm_learns_mu_desynchronisation():
    """The modelled ERD (10 Hz over C3/C4, not real EEG) is learnt and holds on unseen trials."""
    X, y, groups = make_mi_windows(24, 2, seed=0)
    train = groups < 32
    est = BandPowerLSTMClassifier(hidden=16, epochs=20, batch_size=16).fit(X[train], y[train])
    assert np.mean(est.predict(X[~train]) == y[~train]) > 0.85   # 32 unseen windows; chance 0.5


@pytest.fixture(scope="module")
def fitted_new(mi_windows, tiny_params):
    X, y, groups = mi_windows
    return BraveEnsemble(members=("eegnet", "bplstm", "rf"), align="euclidean",
                         align_predict="fitted", ch_names=CYTON_DAISY_CHANNELS,
                         **tiny_params).fit(X, y, groups=groups)


def test_onnx_graph_equals_python_path(fitted_new):
    from brave_sim.decode.onnx_export import OnnxEnsemble, export_onnx

    X, _, _ = make_mi_windows(6, seed=7)
    runtime = OnnxEnsemble(export_onnx(fitted_new), fitted_new.classes_)
    proba, members = runtime.run(X)
    np.testing.assert_allclose(proba, fitted_new.predict_proba(X), atol=1e-5)
    aligned = fitted_new._aligned(np.asarray(X, np.float64), None, fitted_new.alignment_matrix_)
    np.testing.assert_allclose(members, fitted_new.member_probabilities(aligned), atol=1e-5)


def test_bundle_round_trip_with_the_new_members(fitted_new, tmp_path):
    from brave_sim.decode.bundle import WEIGHTS, load_bundle, save_bundle
    from brave_sim.decode.online import OnlineDecoder

    path = save_bundle(fitted_new, tmp_path / "new")
    model, manifest = load_bundle(path)
    X, _, _ = make_mi_windows(4, seed=9)
    np.testing.assert_allclose(model.predict_proba(X), fitted_new.predict_proba(X), atol=1e-9)
    assert manifest["members"] == ["eegnet", "bplstm", "rf"]
    from safetensors.numpy import load_file

    keys = load_file(str(path / WEIGHTS))
    assert any(k.startswith("eegnet.net.conv_spatial") for k in keys)
    assert any(k.startswith("bplstm.lstm.") for k in keys)
    decoder = OnlineDecoder.from_bundle(path)
    assert decoder is not None


def test_brave_eval_scores_eegnet_and_bplstm_with_early_stopping(data_dir, tmp_path):
    from brave_sim.cli import main

    files = [str(data_dir / f"eeg/eegmmidb16/{s}/{s}R04.edf") for s in ("S002", "S003", "S004")]
    code = main(["eval", "--audit", "none", "--train", *files, "--events", "T1=left,T2=right", "--out", str(tmp_path),
                 "--models", "eegnet,bplstm,ts_lr", "--folds", "3", "--quiet",
                 "--set", "eegnet.epochs=1", "--set", "bplstm.epochs=2"])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["models"]) == {"eegnet", "bplstm", "ts_lr"}
    for name in ("eegnet", "bplstm"):
        entry = results["models"][name]
        assert entry["available"] and 0.0 <= entry["accuracy"] <= 1.0
        assert results["model_params"][name]["val_fraction"] == 0.2   # trained as the members are
        final = entry["per_fold"][0]["training"]["final"][name]
        assert final["val_by"] == "trial"   # 2 training subjects: early stopping on their trials
