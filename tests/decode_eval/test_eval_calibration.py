"""`brave eval --calibration`: subjects matched by file name or header, one-sentence refusals
before any training, and a small real run whose results.json has per-subject scores."""
import json
from pathlib import Path

import mne
import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.decode.evaluation.calibration import BASELINES, match_subjects, recording_subject
from brave_sim.errors import BraveError

EVENTS = "T1=left,T2=right"
TINY = ["--set", "ensemble.epochs=1", "--set", "ensemble.n_estimators=10", "--set", "ensemble.cv=2",
        "--set", 'ensemble.members=["cnn","rf"]', "--val-fraction", "0", "--stack-cv", "trial",
        "--adapt", "none,recentre_meta"]


def _mmidb(data_dir, subject, run):
    return str(data_dir / "eeg" / "eegmmidb16" / subject / f"{subject}{run}.edf")


def test_subjects_come_from_the_file_name():
    sides = match_subjects([Path("a/S051R04.edf"), Path("b/sub-7_cal.fif")],
                           [Path("a/S051R08.edf"), Path("a/S051R12.edf"), Path("c/sub-07_test.fif")])
    assert sides["S051"]["test"] == [Path("a/S051R08.edf"), Path("a/S051R12.edf")]
    assert sides["S007"]["calibration"] == [Path("b/sub-7_cal.fif")]


def test_subjects_come_from_the_header_when_the_name_has_none(tmp_path):
    info = mne.create_info(["C3", "C4"], 125.0, "eeg")
    info["subject_info"] = {"his_id": "wearer42"}
    mne.io.RawArray(np.zeros((2, 250)), info, verbose="error").save(tmp_path / "monday_raw.fif",
                                                                    verbose="error")
    assert recording_subject(tmp_path / "monday_raw.fif") == "wearer42"


@pytest.mark.parametrize("cal, test, train, message", [
    (["S001R04.edf", "S002R04.edf"], ["S001R08.edf"], [], "--calibration files of subject(s) S002 have no --test"),
    (["S001R04.edf"], ["S001R08.edf", "S003R08.edf"], [], "--test files of subject(s) S003 have no --calibration"),
    (["S001R04.edf"], ["S001R08.edf"], ["S001R12.edf"], "S001 are in --train and in --test"),
])
def test_unmatched_subjects_are_refused(cal, test, train, message):
    with pytest.raises(BraveError) as err:
        match_subjects([Path(c) for c in cal], [Path(t) for t in test], [Path(t) for t in train])
    assert message in str(err.value)


def test_bad_input_is_one_sentence_before_training(data_dir, tmp_path, capsys):
    base = ["eval", "--audit", "none", "--train", _mmidb(data_dir, "S002", "R04"), "--events", EVENTS, "--out", str(tmp_path)]
    assert main([*base, "--calibration", _mmidb(data_dir, "S003", "R04")]) == 2
    assert "--calibration needs --test" in capsys.readouterr().err
    assert main([*base, "--calibration", _mmidb(data_dir, "S003", "R04"),
                 "--test", _mmidb(data_dir, "S004", "R08")]) == 2
    assert "S003 have no --test files" in capsys.readouterr().err
    assert main([*base, "--calibration", _mmidb(data_dir, "S003", "R04"), "--test",
                 _mmidb(data_dir, "S003", "R08"), "--tmax", "4", "--adapt", "magic"]) == 2
    err = capsys.readouterr().err
    assert "--adapt 'magic'" in err and "Traceback" not in err


def test_a_short_calibration_session_is_refused(data_dir, tmp_path, capsys, monkeypatch):
    import brave_sim.decode.transfer as transfer

    monkeypatch.setattr(transfer, "MIN_TRIALS_PER_CLASS", 50)   # R04 has about 15 a class
    code = main(["eval", "--audit", "none", "--train", _mmidb(data_dir, "S002", "R04"), "--calibration",
                 _mmidb(data_dir, "S003", "R04"), "--test", _mmidb(data_dir, "S003", "R08"),
                 "--events", EVENTS, "--out", str(tmp_path), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "subject S003: the calibration session is too short to adapt on" in err
    assert not (tmp_path / "results.json").exists()


def test_a_small_calibration_run(data_dir, tmp_path):
    code = main(["eval", "--audit", "none", "--train", _mmidb(data_dir, "S002", "R04"), _mmidb(data_dir, "S002", "R08"),
                 _mmidb(data_dir, "S004", "R04"), "--calibration", _mmidb(data_dir, "S003", "R04"),
                 "--test", _mmidb(data_dir, "S003", "R08"), "--events", EVENTS, "--out", str(tmp_path),
                 "--quiet", *TINY])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["models"]) == {"ensemble_none", "ensemble_recentre_meta", *BASELINES}
    assert results["cohort_subjects"] == ["S002", "S004"] and results["subjects"] == ["S003"]
    for name, entry in results["models"].items():
        subject = entry["per_subject"]["S003"]
        assert subject["n_trials"] == entry["n_trials"] == sum(map(sum, entry["confusion"]))
        assert subject["n_calibration_trials"] >= 10
        lo, hi = subject["wilson_95"]
        assert 0 <= lo <= subject["accuracy"] <= hi <= 1
    assert results["paired"]["ensemble_recentre_meta"]["against"] == results["best_baseline"]


def test_header_subjects_reach_trials_loaded_by_relative_path(tmp_path, monkeypatch):
    # the map is keyed by resolved path; trials loaded as "rel/x.fif" must still find their subject
    from brave_sim.decode.evaluation.datasets import TrialSet
    from brave_sim.decode.evaluation.calibration import with_subjects

    monkeypatch.chdir(tmp_path)
    (tmp_path / "rec").mkdir()
    trials = TrialSet(np.zeros((2, 1, 4)), np.array([0, 1]), np.array(["a", "b"], dtype=object),
                      np.array(["rec/a.fif", "rec/b.fif"], dtype=object), ["C3"], 125.0,
                      ("left", "right"))
    keyed = {str((tmp_path / "rec" / "a.fif").resolve()): "S101"}
    assert list(with_subjects(trials, keyed).subjects) == ["S101", "b"]
