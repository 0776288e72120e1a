"""`brave train/calibrate --from BUNDLE`: a pretrained bundle adapted to a wearer is a normal
bundle (verified, no pickle, ONNX = Python), and an incompatible bundle is refused."""
import hashlib

import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.decode.bundle import ONNX_FILE, load_bundle, verify_bundle
from brave_sim.decode.onnx_export import OnnxEnsemble
from brave_sim.decode.train import TrainSettings, synthetic_raws, train_bundle
from brave_sim.decode.transfer_bundle import adapt_bundle, check_compatible
from brave_sim.errors import BraveError

LR = ("left", "right")
EVENTS = {"left": "left", "right": "right"}


@pytest.fixture(scope="module")
def cohort_bundle(tmp_path_factory):
    """A tiny left/right cohort bundle (2 synthetic subjects, aligned, no ICA)."""
    out = tmp_path_factory.mktemp("from") / "cohort"
    settings = TrainSettings(ica=False, step=50, ensemble={
        "members": ("cnn", "rf"), "epochs": 1, "n_estimators": 10, "cv": 2, "align": "euclidean"})
    train_bundle(synthetic_raws(2, 6, seed=0, classes=LR), EVENTS, out, settings,
                 subjects=["S0", "S1"], log=lambda m: None)
    return out


@pytest.fixture(scope="module")
def wearer_session():
    return synthetic_raws(1, 6, seed=0, classes=LR, first_subject=5)


@pytest.fixture(scope="module")
def adapted(cohort_bundle, wearer_session, tmp_path_factory):
    out = tmp_path_factory.mktemp("from") / "wearer"
    adapt_bundle(cohort_bundle, wearer_session, EVENTS, out, "recentre_meta", log=lambda m: None)
    return out


def test_the_adapted_bundle_records_where_it_came_from(adapted, cohort_bundle):
    manifest = verify_bundle(adapted)       # every file hashed, nothing that looks like a pickle
    source = manifest["adapted_from"]
    assert source["bundle"] == str(cohort_bundle) and source["method"] == "recentre_meta"
    assert source["calibration_trials"] == {"left": 6, "right": 6}
    model, _ = load_bundle(adapted)
    matrix = np.ascontiguousarray(model.alignment_matrix_, np.float64)
    assert hashlib.sha256(matrix.tobytes()).hexdigest() == source["alignment_matrix_sha256"]
    cohort, _ = load_bundle(cohort_bundle)
    assert not np.allclose(matrix, cohort.alignment_matrix_)
    assert model.align_predict == "fitted"
    assert not any(f.suffix in (".pkl", ".pickle", ".pt", ".joblib") for f in adapted.iterdir())


def test_the_onnx_path_equals_the_python_path(adapted):
    model, _ = load_bundle(adapted)
    X = np.random.default_rng(0).standard_normal((6, model.n_channels_, model.n_samples_)) * 10
    X = X.astype(np.float32)
    proba, _ = OnnxEnsemble(adapted / ONNX_FILE, model.classes_).run(X)
    np.testing.assert_allclose(proba, model.predict_proba(X), atol=1e-5)


def test_check_compatible_names_the_mismatch(cohort_bundle):
    _, manifest = load_bundle(cohort_bundle)
    ch, rate = manifest["ch_names"], manifest["sfreq"]
    check_compatible(manifest, cohort_bundle, ch, rate, LR)
    with pytest.raises(BraveError, match="montage"):
        check_compatible(manifest, cohort_bundle, ch[::-1], rate, LR)
    with pytest.raises(BraveError, match="runs at 125 Hz; the session is at 250 Hz"):
        check_compatible(manifest, cohort_bundle, ch, 250.0, LR)
    with pytest.raises(BraveError, match="classes"):
        check_compatible(manifest, cohort_bundle, ch, rate, ("idle", "left", "right"))


def test_a_short_session_is_refused_before_adapting(cohort_bundle, tmp_path):
    short = synthetic_raws(1, 3, seed=1, classes=LR, first_subject=5)
    with pytest.raises(BraveError, match="too short to adapt on"):
        adapt_bundle(cohort_bundle, short, EVENTS, tmp_path / "x", log=lambda m: None)
    assert not (tmp_path / "x").exists()


def test_cli_from_bundle(cohort_bundle, wearer_session, tmp_path, capsys):
    fif = tmp_path / "S077_calibration_raw.fif"
    wearer_session[0].save(fif, verbose="error")
    out = tmp_path / "adapted"
    assert main(["train", "--from", str(cohort_bundle), "--files", str(fif), "--events",
                 "left=left,right=right", "--adapt", "recentre", "--out", str(out), "--quiet"]) == 0
    assert load_bundle(out)[1]["adapted_from"]["method"] == "recentre"
    # another class set: one sentence, exit 2, nothing written
    assert main(["train", "--from", str(cohort_bundle), "--files", str(fif), "--events",
                 "left=left,right=right,idle=idle", "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "decodes the classes left, right" in err and "Traceback" not in err
    assert not (tmp_path / "bad").exists()
    assert main(["calibrate", "--source", "synthetic", "--from", str(tmp_path / "nothing"),
                 "--out", str(tmp_path / "c")]) == 2
    assert "is not a decoder bundle" in capsys.readouterr().err


def test_calibrate_from_a_bundle_cues_its_classes(cohort_bundle, tmp_path):
    out = tmp_path / "cal"
    assert main(["calibrate", "--source", "synthetic", "--subject", "4", "--trials", "5",
                 "--from", str(cohort_bundle), "--out", str(out), "--quiet"]) == 0
    _, manifest = load_bundle(out)
    assert manifest["classes"] == ["left", "right"]
    assert manifest["adapted_from"]["calibration_trials"] == {"left": 5, "right": 5}
