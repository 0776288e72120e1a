"""`brave eval --loop`: refusals in one sentence before training, and a small real run whose
results.json holds the loop's figures with voice alone beside them."""
import json

import mne
import numpy as np
import pytest

pytest.importorskip("brave_sim.backends.mujoco_backend")

from brave_sim.cli import main  # noqa: E402
from brave_sim.interfaces import CYTON_DAISY_CHANNELS  # noqa: E402

EVENTS = "T1=left,T2=right,T0=idle"
TINY = ["--loop-train", "epochs=1 members=rf,cnn ica=false step=50", "--audit", "none"]


def _mmidb(data_dir, subject, run):
    return str(data_dir / "eeg" / "eegmmidb16" / subject / f"{subject}{run}.edf")


def _scenario(tmp_path, data_dir, source=None):
    source = source or "intent-replay:" + _mmidb(data_dir, "S003", "R08")
    path = tmp_path / "choice.toml"
    path.write_text(f'''
name = "eval_loop_test"
[task]
candidates = 2
timeout_s = 20.0
[control]
design = "goal_select"
ka = 0.01
selection_dead_s = 1.55
[eeg]
source = "{source}"
replay_movement_from_s = 1.0
[decoder]
kind = "bundle"
bundle = "not-built-yet"
[voice]
kind = "simulated"
accuracy = 1.0
rejection_rate = 0.0
directions = false
''')
    return path


def test_a_scenario_that_cannot_replay_and_a_test_file_short_of_cues_are_refused_before_training(
        data_dir, tmp_path, capsys):
    base = ["eval", "--train", _mmidb(data_dir, "S002", "R04"), "--calibration", _mmidb(data_dir, "S003", "R04"),
            "--events", EVENTS, "--out", str(tmp_path / "out"), *TINY]
    synthetic = _scenario(tmp_path, data_dir, source="synthetic")
    assert main([*base, "--test", _mmidb(data_dir, "S003", "R08"), "--loop", str(synthetic)]) == 2
    err = capsys.readouterr().err
    assert "needs an 'intent-replay:...' source" in err and "Traceback" not in err
    info = mne.create_info(list(CYTON_DAISY_CHANNELS), 125.0, "eeg")
    raw = mne.io.RawArray(np.zeros((16, 125 * 30)), info, verbose="error")
    raw.set_annotations(mne.Annotations([2, 8, 14], [4, 4, 4], ["T1", "T2", "T2"]))
    short = tmp_path / "S003R12_raw.fif"
    raw.save(short, verbose="error")
    assert main([*base, "--test", str(short), "--loop", str(_scenario(tmp_path, data_dir))]) == 2
    err = capsys.readouterr().err
    assert "hold 1 'left' cue(s)" in err and not (tmp_path / "out" / "loop" / "cohort_bundle").exists()


def test_a_small_real_loop_evaluation(data_dir, tmp_path):
    out = tmp_path / "out"
    assert main(["eval", "--train", _mmidb(data_dir, "S002", "R04"), "--calibration", _mmidb(data_dir, "S003", "R04"),
                 "--test", _mmidb(data_dir, "S003", "R08"), "--events", EVENTS, "--out", str(out),
                 "--tmin", "1.0", "--loop", str(_scenario(tmp_path, data_dir)), "--episodes", "2", *TINY]) == 0
    results = json.loads((out / "results.json").read_text())
    loop = results["loop"]
    for key in ("success_rate", "bits_per_min", "decoder_travel_share", "offline_bits_per_min", "per_subject"):
        assert key in loop
    assert 0.0 <= loop["success_rate"] <= 1.0 and 0.0 <= loop["voice_alone"]["success_rate"] <= 1.0
    row = loop["per_subject"]["S003"]
    assert row["episodes"] == 2 and row["errors"] == 0
    assert row["rule_in_sample"]  # one calibration recording: adapted and ruled on it
    manifest = json.loads((out / "loop" / "bundles" / "S003" / "manifest.json").read_text())
    assert manifest["adapted_from"]["method"] and manifest["selection"]["tradeoff"]
    assert manifest["selection"]["dead_s"] == pytest.approx(1.0 + 150 / 125)
