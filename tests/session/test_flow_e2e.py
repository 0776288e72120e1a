"""Issue 14, item 7: the whole wearer's session end to end on real parts.

- BrainFlow's playback board plays a real recording (EEGMMIDB S001 R04 from ../shared/data,
  converted here to BrainFlow's file format as a Cyton+Daisy would have written it) through
  every step, one command each: check, calibrate, train (the cohort decoder adapted),
  operating point, voice enrolment from real WAV clips (Speech Commands), a run on the
  simulated board (the compiled firmware in simavr, `--backend serial`), the report.
- BrainFlow's synthetic board goes through `brave session resume` (web cues, no voice: the
  enrolment is skipped with a line), a run on the twin.
Small on purpose: 5 cues a class (the adaptation's minimum), 2 s cues, seconds-long runs.
"""
import json
import shutil

import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.session.folder import STEPS, SessionFolder

pytestmark = [pytest.mark.slow, pytest.mark.hardware,
              pytest.mark.filterwarnings("ignore:pkg_resources is deprecated")]
SHORT = ["--trials", "5", "--trial-s", "3", "--rest-s", "0.5", "--operating-trials", "2",
         "--check-seconds", "2", "--accept-no-go", "--timeout-s", "4", "--run-seed", "1"]


@pytest.fixture(scope="module")
def mega():
    from brave_sim.backends.firmware_sim import FirmwareSim, build_firmware

    build_firmware()
    with FirmwareSim("mega", build=False) as sim:
        yield sim


def playback_file(data_dir, path):
    """A real recording as the BrainFlow CSV a Cyton+Daisy session writes (µV, 125 Hz)."""
    from brainflow.board_shim import BoardIds, BoardShim
    from brainflow.data_filter import DataFilter

    from brave_sim.eeg.recordings import load_recording

    raw = load_recording(data_dir / "eeg" / "eegmmidb" / "S001" / "S001R04.edf")
    descr = BoardShim.get_board_descr(BoardIds.CYTON_DAISY_BOARD.value)
    eeg = raw.get_data() * 1e6
    data = np.zeros((descr["num_rows"], eeg.shape[1]))
    data[descr["eeg_channels"]] = eeg
    data[descr["timestamp_channel"]] = 1.7e9 + np.arange(eeg.shape[1]) / raw.info["sfreq"]
    DataFilter.write_file(data, str(path), "w")
    return path


def voice_clips(data_dir, folder):
    """Three real clips each of two words outside the default vocabulary."""
    for word in ("marvin", "sheila"):
        (folder / word).mkdir(parents=True)
        for f in sorted((data_dir / "speech" / "_unknown_").glob(f"{word}_*.wav"))[:3]:
            shutil.copy(f, folder / word / f.name)
    return folder


def session(root, name, *args):
    return main(["session", *args[:1], name, "--root", str(root), *args[1:]])


def test_a_wearers_session_on_the_playback_board_and_the_simulated_arm(tmp_path, data_dir, mega, capsys):
    from brave_sim.decode.bundle import load_bundle
    from brave_sim.session.recorder import read_stream

    play = playback_file(data_dir, tmp_path / "S001R04_cyton_daisy.csv")
    clips = voice_clips(data_dir, tmp_path / "clips")
    root = tmp_path / "sessions"
    assert session(root, "ana", "new", "--source", f"brainflow:playback,file={play}", "--cues",
                   "terminal", *SHORT) == 0
    for step in ("check", "calibrate", "train", "operating-point"):
        assert session(root, "ana", step) == 0, step
    assert session(root, "ana", "enrol", "--voice-words", "marvin=grip,sheila=open",
                   "--voice-clips", str(clips)) == 0
    run_code = session(root, "ana", "run", "--backend", "serial", "--port", mega.port)
    assert session(root, "ana", "report") == 0
    folder = SessionFolder.open("ana", root)
    assert all(folder.done(s) for s in STEPS) and folder.next_step() is None

    # calibration: on disk as it came (stream/), saved as FIF and BIDS, 5 cues a class
    import mne

    raw = mne.io.read_raw_fif(folder.output("calibrate", "fif"), verbose="error")
    assert sorted(raw.annotations.description) == ["left"] * 5 + ["right"] * 5
    streamed = read_stream(folder.step_dir("calibrate"))
    assert list(streamed.annotations.description) == list(raw.annotations.description)
    assert streamed.n_times >= raw.n_times - 125      # all but the last second, at worst
    assert folder.output("calibrate", "bids").exists()
    # the decoder: the cohort adapted, its operating point chosen on the second session
    assert folder.last("train")["summary"]["decoder"].startswith("adapted from")
    _, manifest = load_bundle(folder.output("train", "bundle"))
    assert manifest["online"]["threshold"] == folder.last("operating-point")["summary"]["threshold"]
    assert (folder.step_dir("operating-point") / "raw.fif").is_file()
    # voice, the run on the simulated board, the report
    assert (folder.output("enrol", "profile") / "profile.json").is_file()
    run = folder.last("run")
    summary = json.loads(folder.output("run", "summary").read_text())
    assert summary["backend"] == "serial" and summary["error"] is None
    assert run_code == (0 if summary["success"] else 1)
    assert {"success", "time_to_grasp_s", "decoder_travel_share"} <= set(run["summary"])
    assert (root / "ana" / "report.html").is_file()
    capsys.readouterr()
    assert session(root, "ana", "status") == 0
    out = capsys.readouterr().out
    assert "to do" not in out and "all steps done" in out


def test_resume_on_the_synthetic_board_with_web_cues(tmp_path, capsys):
    root = tmp_path / "sessions"
    assert session(root, "bo", "new", "--source", "brainflow:synthetic", "--cues", "web",
                   "--cue-wait-s", "0", *SHORT) == 0
    code = session(root, "bo", "resume")
    folder = SessionFolder.open("bo", root)
    grasped = folder.last("run")["summary"]["success"]
    assert code == (0 if grasped else 1)     # as `brave run`: 1 when the grasp was not completed
    assert [s["step"] for s in folder.meta["steps"] if s["status"] == "done"] == [*STEPS, "report"]
    assert folder.last("enrol")["summary"]["skipped"]
    assert "voice enrolment skipped" in capsys.readouterr().out
    assert folder.last("run")["summary"]["backend"] == "sim"
    # a second resume has nothing left but the report
    assert session(root, "bo", "resume") == (0 if grasped else 1)
    assert [s["step"] for s in SessionFolder.open("bo", root).meta["steps"]][-1] == "report"


def test_calibrating_a_folder_of_another_montage_records_nothing(tmp_path, capsys):
    from brave_sim.interfaces import CYTON_DAISY_CHANNELS

    SessionFolder.create("eight", source="synthetic", ch_names=CYTON_DAISY_CHANNELS[:8],
                         sfreq=125.0, root=tmp_path, extra={"options": {"cues": "none"}})
    assert session(tmp_path, "eight", "calibrate") == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "start a new session for another montage" in err
    assert not (tmp_path / "eight" / "calibration" / "stream").exists()
    line = SessionFolder.open("eight", tmp_path).last("calibrate", "failed")
    assert "another montage" in line["summary"]["reason"]
