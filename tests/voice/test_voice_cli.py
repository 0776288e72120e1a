import json
import shutil

from brave_sim.cli import main


def _small_set(tmp_path, speech_dir, heldout_clips):
    root = tmp_path / "speech"
    from brave_sim.voice.dataset import noise_part

    for folder, n in (("stop", 3), ("yes", 3), ("on", 2), ("_unknown_", 3)):
        (root / folder).mkdir(parents=True)
        for p in heldout_clips(folder, n):
            shutil.copy(p, root / folder / p.name)
    (root / "_silence_").mkdir()
    for p in [p for p in sorted((speech_dir / "_silence_").glob("*.wav")) if noise_part(p) == "test"][:2]:
        shutil.copy(p, root / "_silence_" / p.name)   # test noise: what a back-end with a split counts
    return root


def test_voice_eval_writes_json_and_png(tmp_path, speech_dir, heldout_clips, capsys):
    root = _small_set(tmp_path, speech_dir, heldout_clips)
    out = tmp_path / "out"
    assert main(["voice-eval", str(root), "--out", str(out)]) == 0
    result = json.loads((out / "voice_eval.json").read_text())
    for key in ("accuracy", "per_word", "false_accept_unknown", "false_accept_silence", "latency_ms"):
        assert key in result
    assert set(result["per_word"]) == {"stop", "yes"}
    assert {"p50", "p95"} <= set(result["latency_ms"])
    assert result["n_clips"] == {"command": 6, "non_command_speech": 5, "silence_segments": 2}
    assert 0 <= result["accuracy"] <= 1 and 0 <= result["false_accept_silence"] <= 1
    assert (out / "confusion.png").stat().st_size > 1000
    captured = capsys.readouterr()
    assert "accuracy" in captured.out and "[brave" not in captured.out
    assert "[brave voice-eval] clips: 13/13" in captured.err and "\r" not in captured.err


def test_cli_errors_exit_2(tmp_path, capsys):
    assert main(["voice-eval", str(tmp_path / "absent")]) == 2
    assert main(["voice-eval", str(tmp_path), "--backend", "whisper"]) == 2
    assert "faster-whisper" in capsys.readouterr().err
    assert main(["listen", "--script", "soon:stop"]) == 2
    assert main(["listen", "--wav", str(tmp_path / "absent.wav")]) == 2
    err = capsys.readouterr().err
    assert "TIME:WORD" in err and "does not exist" in err and "Traceback" not in err


def test_listen_script_prints_commands(capsys):
    assert main(["listen", "--script", "0.5:right,2:yes"]) == 0
    out = capsys.readouterr().out
    assert "said 'right'" in out and "said 'yes'" in out and "latency" in out


def test_voice_eval_counts_only_test_noise_for_a_backend_with_a_split(tmp_path, speech_dir, heldout_clips):
    """Train noise was learned from and validation noise set thresholds: only test noise counts,
    and how many files were left out is reported; --all-noise counts every file."""
    from brave_sim.voice.dataset import noise_part

    root = tmp_path / "speech"
    (root / "stop").mkdir(parents=True)
    for p in heldout_clips("stop", 1):
        shutil.copy(p, root / "stop" / p.name)
    (root / "_silence_").mkdir()
    noise = sorted((speech_dir / "_silence_").glob("*.wav"))
    picked = {part: [p for p in noise if noise_part(p) == part][:n] for part, n in (("train", 2), ("val", 1),
                                                                                   ("test", 2))}
    for files in picked.values():
        for p in files:
            shutil.copy(p, root / "_silence_" / p.name)
    out, out_all = tmp_path / "out", tmp_path / "out_all"
    assert main(["voice-eval", str(root), "--backend", "pocketsphinx", "--out", str(out)]) == 0
    r = json.loads((out / "voice_eval.json").read_text())
    assert r["n_clips"]["silence_segments"] == 2 and r["excluded_noise_files"] == 3
    assert r["noise_files"] == "test part only"
    assert main(["voice-eval", str(root), "--backend", "pocketsphinx", "--all-noise", "--out", str(out_all)]) == 0
    r = json.loads((out_all / "voice_eval.json").read_text())
    assert r["n_clips"]["silence_segments"] == 5 and r["excluded_noise_files"] == 0 and r["noise_files"] == "all"


def test_held_out_clips_keeps_noise_of_every_part_for_a_backend_without_a_split(speech_dir):
    from brave_sim.voice.dataset import list_clips
    from brave_sim.voice.evaluate import held_out_clips

    clips = [c for c in list_clips(speech_dir) if c.folder == "_silence_"]
    kept, left_speech, left_noise = held_out_clips(clips, set(), noise_test_only=False)
    assert len(kept) == len(clips) and left_speech == left_noise == 0
    kept, _, left_noise = held_out_clips(clips, set(), noise_test_only=True)
    assert 0 < len(kept) < len(clips) and len(kept) + left_noise == len(clips)
