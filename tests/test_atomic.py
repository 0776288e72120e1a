"""Files written whole or not at all (brave_sim.atomic) and the writers that use it: a write
that fails before its rename leaves the previous file as it was and no temporary file."""
import json
import os

import numpy as np
import pytest

from brave_sim.report import write_summary
from brave_sim.session.folder import SessionFolder
from brave_sim.voice.profile import PROFILE_JSON, VoiceProfile, load_profile, save_profile


def test_write_json_atomic_replaces_the_file_whole(tmp_path):
    from brave_sim.atomic import write_json_atomic

    path = tmp_path / "a.json"
    path.write_text("old")
    assert write_json_atomic(path, {"b": 1, "a": [1, 2]}, indent=2, sort_keys=True) == path
    assert path.read_text() == json.dumps({"a": [1, 2], "b": 1}, indent=2, sort_keys=True) + "\n"
    assert os.listdir(tmp_path) == ["a.json"] and (path.stat().st_mode & 0o777) == 0o644
    with pytest.raises(TypeError):
        write_json_atomic(path, {"x": object()})
    assert json.loads(path.read_text()) == {"a": [1, 2], "b": 1}


def _rename_fails(monkeypatch):
    def refuse(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", refuse)


def _profile(word="marvin"):
    return VoiceProfile(meanings={word: ("mode", "grip")}, windows=np.ones((2, 3), np.float32),
                        clip_words=[word, word], sources=["a.wav", "b.wav"])


def test_a_failed_summary_write_keeps_the_old_summary(tmp_path, monkeypatch):
    path = tmp_path / "summary.json"
    write_summary(path, {"success": True})
    before = path.read_text()
    _rename_fails(monkeypatch)
    with pytest.raises(OSError):
        write_summary(path, {"success": False})
    assert path.read_text() == before and os.listdir(tmp_path) == ["summary.json"]


def test_a_failed_session_save_keeps_the_old_session_file(tmp_path, monkeypatch):
    folder = SessionFolder.create("ana", source="synthetic", ch_names=["C3", "C4"], sfreq=125.0,
                                  root=tmp_path)
    before = (folder.path / "session.json").read_text()
    _rename_fails(monkeypatch)
    with pytest.raises(OSError):
        folder.record_step("check", summary={"go": True})
    assert (folder.path / "session.json").read_text() == before
    assert os.listdir(folder.path) == ["session.json"]


def test_a_failed_profile_save_keeps_the_old_profile(tmp_path, monkeypatch):
    save_profile(_profile("marvin"), tmp_path)
    files = sorted(os.listdir(tmp_path))
    _rename_fails(monkeypatch)
    with pytest.raises(OSError):
        save_profile(_profile("sheila"), tmp_path)
    monkeypatch.undo()
    assert sorted(os.listdir(tmp_path)) == files and PROFILE_JSON in files
    assert load_profile(tmp_path).words == ["marvin"]
