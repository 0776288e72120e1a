"""`brave train` and `brave calibrate` write loadable bundles; bad input is one sentence."""
import pytest

from brave_sim.cli import main
from brave_sim.decode.bundle import load_bundle
from brave_sim.decode.online import OnlineDecoder

FAST = ["--epochs", "1", "--members", "rf,cnn", "--no-ica", "--step", "50"]


def test_calibrate_on_the_synthetic_source_writes_a_bundle(tmp_path, capsys):
    out = tmp_path / "cal"
    assert main(["calibrate", "--source", "synthetic", "--trials", "3", "--out", str(out), *FAST]) == 0
    err = capsys.readouterr().err   # progress: plain lines off a terminal, 3 cues x 3 classes
    assert "[brave calibrate] recording: 9/9" in err and "\r" not in err
    model, manifest = load_bundle(out)
    assert manifest["classes"] == ["idle", "left", "right"]
    assert manifest["filters"]["band"] == [8.0, 30.0]
    assert manifest["data"]["source"] == "synthetic"
    assert OnlineDecoder.from_bundle(out).classes == ["idle", "left", "right"]


def test_train_on_eegmmidb_files(tmp_path, data_dir, capsys):
    out = tmp_path / "mmidb"
    files = [str(data_dir / "eeg" / "eegmmidb16" / "S002" / "S002R04.edf")]
    assert main(["train", "--files", *files, "--events", "T1=left,T2=right", "--out", str(out),
                 *FAST, "--quiet"]) == 0
    assert capsys.readouterr().err == ""   # --quiet: no progress
    _, manifest = load_bundle(out)
    assert manifest["classes"] == ["left", "right"] and manifest["sfreq"] == 125.0


@pytest.mark.parametrize("argv, message", [
    (["train", "--out", "x"], "--files"),
    (["train", "--files", "nope.edf", "--events", "T1=left,T2=right", "--out", "x"], "does not exist"),
    (["train", "--synthetic-subjects", "1", "--members", "svm", "--out", "x"], "--members"),
    (["train", "--synthetic-subjects", "1", "--band", "30", "--out", "x"], "--band"),
])
def test_bad_input_is_one_sentence(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
