"""`brave eval --models fb_ts`: the filter-bank tangent space is scored (and audited) like the
other models, its features being one tangent space per band of the bank."""
import json

import numpy as np

from brave_sim.cli import main
from brave_sim.decode.evaluation.evaluate import FILTER_BANK, default_model_factories

EVENTS = "T1=left,T2=right"


def test_the_filter_bank_model_has_one_tangent_space_per_band():
    model = default_model_factories()["fb_ts"](125.0, tuple(f"c{i}" for i in range(4)), 0)
    rng = np.random.default_rng(0)
    X = rng.standard_normal((40, 4, 312))
    y = np.array(["left", "right"] * 20)
    X[y == "left", 0] *= 1.0 + 0.5 * np.sin(2 * np.pi * 10 * np.arange(312) / 125.0)  # mu on c0 for left
    model.fit(X, y)
    n_tangent = 4 * 5 // 2
    assert model.transform(X[:3]).shape == (3, len(FILTER_BANK) * n_tangent)
    assert model.predict_proba(X[:5]).shape == (5, 2)


def test_brave_eval_scores_and_audits_fb_ts(data_dir, tmp_path):
    files = [str(data_dir / f"eeg/eegmmidb16/{s}/{s}R04.edf") for s in ("S002", "S003", "S004")]
    code = main(["eval", "--train", *files, "--events", EVENTS, "--out", str(tmp_path), "--models", "fb_ts,ts_lr",
                 "--folds", "3", "--audit", "ocular_only", "--quiet"])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["models"]) == {"fb_ts", "ts_lr"}
    assert 0.0 <= results["models"]["fb_ts"]["accuracy"] <= 1.0
    assert results["audit"]["fb_ts"]["ocular_only"]["accuracy"] is not None
