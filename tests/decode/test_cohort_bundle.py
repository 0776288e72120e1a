"""The shipped cohort decoder (models/eegmmidb_cohort): loads without pickle, its ONNX graph
equals its Python path, and `brave train --from` adapts it to one real recording."""
from pathlib import Path

import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.decode.bundle import ONNX_FILE, load_bundle, verify_bundle
from brave_sim.decode.onnx_export import OnnxEnsemble
from brave_sim.interfaces import CYTON_DAISY_CHANNELS

COHORT = Path(__file__).resolve().parents[2] / "models" / "eegmmidb_cohort"


@pytest.fixture(scope="module")
def cohort():
    return load_bundle(COHORT)


def test_the_cohort_bundle_is_what_its_card_says(cohort):
    model, manifest = cohort
    verify_bundle(COHORT)
    assert manifest["classes"] == ["left", "right"] and manifest["sfreq"] == 125.0
    assert manifest["window"] == 150 and tuple(manifest["ch_names"]) == CYTON_DAISY_CHANNELS
    assert model.align == "euclidean" and (COHORT / "MODEL_CARD.md").is_file()
    assert sum(f.stat().st_size for f in COHORT.iterdir()) < 8e6


def test_onnx_equals_python_on_the_cohort_bundle(cohort):
    model, _ = cohort
    X = (np.random.default_rng(1).standard_normal((8, 16, 150)) * 8).astype(np.float32)
    proba, _ = OnnxEnsemble(COHORT / ONNX_FILE, model.classes_).run(X)
    # the graph applies the stored (cohort) alignment, as the online decoder does
    python = model.combine(model.member_probabilities(model._aligned(X, None, model.alignment_matrix_)))
    np.testing.assert_allclose(proba, python, atol=1e-5)


def test_train_from_the_cohort_on_one_real_run(data_dir, tmp_path):
    out = tmp_path / "wearer"
    run = data_dir / "eeg" / "eegmmidb16" / "S002" / "S002R04.edf"
    assert main(["train", "--from", str(COHORT), "--files", str(run), "--events", "T1=left,T2=right",
                 "--out", str(out), "--quiet"]) == 0
    model, manifest = load_bundle(out)
    assert manifest["adapted_from"]["method"] == "recentre_meta"
    assert min(manifest["adapted_from"]["calibration_trials"].values()) >= 5
    X = (np.random.default_rng(2).standard_normal((4, 16, 150)) * 8).astype(np.float32)
    np.testing.assert_allclose(OnnxEnsemble(out / ONNX_FILE, model.classes_).run(X)[0],
                               model.predict_proba(X), atol=1e-5)
