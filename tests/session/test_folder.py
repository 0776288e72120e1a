"""The session folder: steps on record, resume order, montage and damage checks."""
import json

import pytest

from brave_sim.errors import BraveError
from brave_sim.session.folder import SESSION_FILE, STEPS, SessionFolder

CH = [f"C{i}" for i in range(16)]


def test_steps_are_recorded_and_resume_at_the_first_not_done(tmp_path):
    s = SessionFolder.create("w1", source="synthetic", ch_names=CH, sfreq=125.0, root=tmp_path)
    assert s.next_step() == STEPS[0]
    out = s.step_dir("check") / "check.json"
    out.write_text("{}")
    s.record_step("check", outputs={"check": out}, summary={"go": True})
    s.record_step("calibrate", status="failed", summary={"reason": "stream stopped"})
    again = SessionFolder.open("w1", root=tmp_path)
    assert again.next_step() == "calibrate"
    assert again.output("check", "check") == out
    assert again.meta["steps"][0]["outputs"]["check"] == "signal_check/check.json"


def test_an_existing_name_another_montage_and_a_damaged_file_are_one_sentence(tmp_path):
    s = SessionFolder.create("w1", source="synthetic", ch_names=CH, sfreq=125.0, root=tmp_path)
    with pytest.raises(BraveError, match="already exists"):
        SessionFolder.create("w1", source="synthetic", ch_names=CH, sfreq=125.0, root=tmp_path)
    with pytest.raises(BraveError, match="another montage"):
        s.check_montage(CH[:8], 250.0)
    s.check_montage(CH, 125.0)
    with pytest.raises(BraveError, match="must be letters"):
        SessionFolder.create("../x", source="synthetic", ch_names=CH, sfreq=125.0, root=tmp_path)
    (s.path / SESSION_FILE).write_text("{not json")
    with pytest.raises(BraveError, match="damaged"):
        SessionFolder.open("w1", root=tmp_path)
    with pytest.raises(BraveError, match="no session"):
        SessionFolder.open("nobody", root=tmp_path)


def test_session_json_is_replaced_atomically(tmp_path):
    s = SessionFolder.create("w2", source="synthetic", ch_names=CH, sfreq=125.0, root=tmp_path)
    s.record_step("check")
    assert json.loads((s.path / SESSION_FILE).read_text())["steps"][0]["step"] == "check"
    assert not list(s.path.glob("*.tmp"))
