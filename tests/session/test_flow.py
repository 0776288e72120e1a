"""`brave session`: new / status, train (cohort adapted or from scratch), run on the twin, voice
enrolment from real WAV clips, resume, and bad input (one sentence, exit 2, nothing lost).

The calibration these steps read is a real cue session on the synthetic source
(`record_calibration`), written where the calibrate step writes it; the calibrate step itself
(crash-safe recorder, cue display) is tested end to end in test_flow_e2e.py.
"""
import json
import shutil

import pytest

from brave_sim.cli import main
from brave_sim.decode.bundle import load_bundle
from brave_sim.errors import BraveError
from brave_sim.session.calibration import record_calibration
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from brave_sim.session.folder import SessionFolder

pytestmark = pytest.mark.filterwarnings("ignore:pkg_resources is deprecated")
FAST = "epochs=1 members=rf,cnn ica=false step=50"


def new(tmp_path, name="ana", *extra, source="synthetic"):
    assert main(["session", "new", name, "--source", source, "--root", str(tmp_path),
                 "--cues", "none", "--no-lsl-markers", *extra]) == 0
    return SessionFolder.open(name, tmp_path)


def calibrated(folder, classes, trials=5):
    """The calibration a calibrate step leaves: calibration/raw.fif and its line."""
    raw = record_calibration("synthetic", trials, seed=0, subject=2, classes=classes,
                             log=lambda m: None)
    fif = folder.step_dir("calibrate") / "raw.fif"
    raw.save(fif, verbose="error")
    folder.record_step("calibrate", outputs={"fif": fif},
                       summary={"classes": list(classes), "trials_per_class": trials})
    return fif


def steps_of(tmp_path, name="ana"):
    return [(s["step"], s["status"]) for s in
            json.loads((tmp_path / name / "session.json").read_text())["steps"]]


def test_new_learns_the_montage_and_stores_the_options(tmp_path, capsys):
    folder = new(tmp_path, "ana", "--trials", "3", "--backend", "serial", "--port", "/dev/x")
    assert folder.ch_names == list(CYTON_DAISY_CHANNELS) and folder.sfreq == 125.0
    assert folder.meta["options"]["trials"] == 3 and folder.meta["options"]["backend"] == "serial"
    assert folder.meta["options"]["lsl_markers"] is False
    assert "next: brave session check ana" in capsys.readouterr().out
    assert main(["session", "status", "ana", "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "16 channels at 125 Hz" in out and "calibrate        to do" in out
    # the same name twice: one sentence, the first session untouched
    assert main(["session", "new", "ana", "--source", "synthetic", "--root", str(tmp_path)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert SessionFolder.open("ana", tmp_path).meta["options"]["trials"] == 3


def test_a_step_before_the_one_it_needs_names_the_command(tmp_path, capsys):
    new(tmp_path)
    for step, needs in (("run", "train"), ("train", "calibrate"), ("operating-point", "train")):
        assert main(["session", step, "ana", "--root", str(tmp_path)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and f"run `brave session {needs} ana`" in err
    assert steps_of(tmp_path) == [("run", "failed"), ("train", "failed"), ("operating-point", "failed")]
    status = SessionFolder.open("ana", tmp_path)
    assert status.next_step() == "check"


def test_train_adapts_the_cohort_then_runs_on_the_twin(tmp_path, capsys):
    folder = new(tmp_path, "ana", "--timeout-s", "3", "--run-seed", "1")
    calibrated(folder, ("left", "right"))
    assert main(["session", "train", "ana", "--root", str(tmp_path)]) == 0
    folder = SessionFolder.open("ana", tmp_path)
    line = folder.last("train")
    assert line["summary"]["decoder"].startswith("adapted from") and "eegmmidb_cohort" in line["summary"]["decoder"]
    _, manifest = load_bundle(folder.output("train", "bundle"))
    assert manifest["adapted_from"]["calibration_trials"] == {"left": 5, "right": 5}
    assert manifest["data"]["session"] == "ana"
    # the run: the session's source and bundle, into runs/1/, the summary's figures kept
    code = main(["session", "run", "ana", "--root", str(tmp_path)])
    folder = SessionFolder.open("ana", tmp_path)
    run = folder.last("run")
    assert code == (0 if run["summary"]["success"] else 1)
    assert run["outputs"]["run"] == "runs/1"
    summary = json.loads((tmp_path / "ana" / "runs" / "1" / "summary.json").read_text())
    assert summary["decoder"].startswith("bundle") and str(folder.output("train", "bundle").resolve()) in summary["decoder"]
    assert {"success", "time_to_grasp_s", "decoder_travel_share"} <= set(run["summary"])
    assert run["summary"]["success"] == summary["success"]
    # a second run goes into runs/2/
    main(["session", "run", "ana", "--root", str(tmp_path)])
    assert SessionFolder.open("ana", tmp_path).last("run")["outputs"]["run"] == "runs/2"
    # the arm not there: one sentence, exit 2, the failure on record, the runs kept
    capsys.readouterr()
    assert main(["session", "run", "ana", "--root", str(tmp_path), "--backend", "serial",
                 "--port", "/dev/brave-nowhere"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "does not exist" in err
    assert steps_of(tmp_path)[-1] == ("run", "failed")
    assert (tmp_path / "ana" / "runs" / "2" / "summary.json").is_file()


def test_train_from_scratch_when_the_classes_are_not_the_cohorts(tmp_path):
    folder = new(tmp_path, "bo", "--classes", "left,right,idle", "--train-options", FAST)
    calibrated(folder, ("left", "right", "idle"), trials=3)
    assert main(["session", "train", "bo", "--root", str(tmp_path)]) == 0
    line = SessionFolder.open("bo", tmp_path).last("train")
    assert line["summary"]["decoder"] == "trained from scratch (the session's classes are not the cohort's)"
    _, manifest = load_bundle(tmp_path / "bo" / line["outputs"]["bundle"])
    assert manifest["classes"] == ["idle", "left", "right"] and "adapted_from" not in manifest
    assert manifest["training"]["ica"] is False     # the --train-options reached the training


def test_train_options_that_are_not_brave_train_options(tmp_path, capsys):
    folder = new(tmp_path, "cy", "--classes", "left,right,idle", "--train-options", "epoks=3")
    calibrated(folder, ("left", "right", "idle"), trials=2)
    capsys.readouterr()
    assert main(["session", "train", "cy", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "epoks is not one of members, epochs" in err and err.count("\n") == 1
    assert steps_of(tmp_path, "cy")[-1] == ("train", "failed")


def test_enrol_is_skipped_with_a_line_or_enrols_real_clips(tmp_path, data_dir, capsys):
    new(tmp_path)
    assert main(["session", "enrol", "ana", "--root", str(tmp_path)]) == 0
    assert "voice enrolment skipped" in capsys.readouterr().out
    assert SessionFolder.open("ana", tmp_path).last("enrol")["summary"]["skipped"]
    clips = tmp_path / "clips" / "marvin"
    clips.mkdir(parents=True)
    for f in sorted((data_dir / "speech" / "_unknown_").glob("marvin_*.wav"))[:3]:
        shutil.copy(f, clips / f.name)
    assert main(["session", "enrol", "ana", "--root", str(tmp_path), "--voice-words", "marvin=grip",
                 "--voice-clips", str(tmp_path / "clips")]) == 0
    folder = SessionFolder.open("ana", tmp_path)
    profile = folder.output("enrol", "profile")
    assert (profile / "profile.json").is_file() and profile.parent == folder.step_dir("enrol")


def test_resume_stops_at_a_failing_step_and_keeps_it_on_record(tmp_path, capsys):
    folder = new(tmp_path)
    fif = calibrated(folder, ("left", "right"))
    folder.record_step("check", summary={"go": True, "reason": "recorded by the test"})
    fif.unlink()                            # the calibration lost: train cannot run
    assert main(["session", "resume", "ana", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "run `brave session calibrate ana` again" in err
    assert steps_of(tmp_path)[-1] == ("train", "failed")
    folder = SessionFolder.open("ana", tmp_path)
    assert folder.next_step() == "train"


def test_resume_exits_non_zero_when_the_run_did_not_grasp(tmp_path, capsys):
    folder = new(tmp_path)
    for step in ("check", "calibrate", "train", "operating-point", "enrol"):
        folder.record_step(step, summary={"recorded by": "the test"})
    (folder.step_dir("run") / "1").mkdir()
    folder.record_step("run", outputs={"run": folder.step_dir("run") / "1"},
                       summary={"success": False, "reason": "timeout", "run": 1})
    capsys.readouterr()
    assert main(["session", "resume", "ana", "--root", str(tmp_path)]) == 1   # as `brave run`
    err = capsys.readouterr().err.strip()
    assert err == ("session ana: the run in runs/1 did not grasp (timeout); try again with "
                   "`brave session run ana`.")
    assert steps_of(tmp_path)[-1] == ("report", "done")
    folder = SessionFolder.open("ana", tmp_path)
    folder.record_step("run", outputs={"run": "runs/1"}, summary={"success": True, "run": 1})
    assert main(["session", "resume", "ana", "--root", str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""


def test_a_folder_of_another_montage_is_refused(tmp_path, capsys):
    SessionFolder.create("eight", source="synthetic", ch_names=CYTON_DAISY_CHANNELS[:8], sfreq=250.0,
                         root=tmp_path)
    assert main(["session", "check", "eight", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "start a new session for another montage" in err
    assert steps_of(tmp_path, "eight") == [("check", "failed")]


def test_a_board_missing_or_busy_is_one_sentence(tmp_path, capsys):
    from brave_sim.clock import WallClock
    from brave_sim.eeg.board import BrainFlowSource

    assert main(["session", "new", "x", "--root", str(tmp_path), "--source",
                 "brainflow:cyton_daisy,serial_port=/dev/ttyUSB_brave_nowhere"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no board answers on /dev/ttyUSB_brave_nowhere" in err
    assert main(["session", "new", "x", "--root", str(tmp_path), "--source",
                 f"brainflow:playback,file={tmp_path / 'none.csv'}"]) == 2
    assert "playback file" in capsys.readouterr().err
    holder = BrainFlowSource("synthetic", WallClock())
    try:
        assert main(["session", "new", "x", "--root", str(tmp_path), "--source", "brainflow:synthetic"]) == 2
    finally:
        holder.close()
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "it is busy" in err
    assert not (tmp_path / "x").exists()
    assert main(["session", "new", "x", "--root", str(tmp_path), "--source", "brainflow:synthetic,gian=8"]) == 2
    assert "is not KEY=VALUE" in capsys.readouterr().err


def test_a_cue_too_short_for_the_cohort_is_one_sentence_before_any_recording(tmp_path, capsys):
    """The shipped cohort decodes from 1.5 s after the cue in 1.2 s windows (brain-only input):
    a 2 s cue could never give it a window, so calibrate refuses before it records."""
    folder = new(tmp_path, "ana", "--trial-s", "2")
    assert main(["session", "calibrate", "ana", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--trial-s 2 is too short" in err and "at least 3 s" in err and "Traceback" not in err
    assert not (folder.step_dir("calibrate") / "raw.fif").exists()


def test_the_cue_length_check_applies_only_when_the_cohort_will_be_adapted():
    """Classes other than the cohort's train a decoder from scratch, which needs no cohort window."""
    from brave_sim.session.flow import check_trial_length
    from brave_sim.session.options import SessionOptions

    cohort = {"classes": ["left", "right"], "tmin": 1.5, "window": 150, "sfreq": 125.0}
    opts = SessionOptions(trial_s=2.0)
    check_trial_length(cohort, ("left", "right", "idle"), opts)   # from scratch: no sentence
    check_trial_length(None, ("left", "right"), opts)             # no cohort fits: none either
    with pytest.raises(BraveError, match="at least 3 s"):
        check_trial_length(cohort, ("right", "left"), opts)
