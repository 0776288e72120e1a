"""`brave sweep` input errors: one sentence, exit code 2, no episode run."""
import pytest

from brave_sim.cli import main

CI = "scenarios/sweep_ci.toml"


@pytest.mark.parametrize("argv, words", [
    (["--ka", "0.03:0.05"], "range"),
    (["--ka=-0.01,0.05"], "ka"),             # K_a must be >= 0 (0 = voice alone)
    (["--kh", "0.01,x"], "kh"),
    (["--subjects", "3-1"], "subjects"),
    (["--subjects", "300"], "subject"),      # beyond the scenario's range
    (["--seeds", "0"], "seeds"),
    (["--workers", "0"], "workers"),
    (["--set", "decoder__accuracy=1.5"], "accuracy"),
    (["--set", "nonsense"], "--set"),
    (["--set", "ka=0.1"], "--ka"),
])
def test_bad_arguments_are_one_sentence(argv, words, tmp_path, capsys):
    code = main(["sweep", CI, "--out", str(tmp_path / "o"), "--serial", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("brave: ") and "\n" not in err and "Traceback" not in err
    assert words in err
    assert not (tmp_path / "o").exists()


def test_missing_grid_and_bad_sweep_table(tmp_path, capsys):
    plain = tmp_path / "plain.toml"
    plain.write_text('[task]\ntimeout_s = 5.0\n')
    assert main(["sweep", str(plain), "--out", str(tmp_path / "o")]) == 2
    assert "--ka" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nka = "0.1"\nkh = "0.1"\nseedz = 3\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "sweep.seedz" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2


def test_per_subject_sources_are_checked(tmp_path, capsys):
    f = tmp_path / "replay.toml"
    head = '[sweep]\nka = "0.03"\nkh = "0.05"\n[[sweep.subject_overrides]]\n'
    f.write_text(head + 'eeg__source = "synthetic"\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--subjects", "0-1"]) == 2
    assert "subject_overrides lists 1" in capsys.readouterr().err
    f.write_text(head + 'eeg__source = "intent-replay:missing.edf"\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "missing.edf" in capsys.readouterr().err
    f.write_text(head + 'decoder__bundel = "x"\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "bundel" in capsys.readouterr().err


def test_unreachable_cluster_fails_fast(tmp_path, capsys):
    assert main(["sweep", CI, "--out", str(tmp_path / "o"), "--ray-address", "127.0.0.1:1"]) == 2
    assert "does not answer" in capsys.readouterr().err


def test_set_overrides_every_episode(tmp_path):
    from brave_sim.study.cli import parse_settings
    assert parse_settings(["decoder__adapt=true", "user__reaction_delay_s=0.5", "eeg__source=synthetic"]) == {
        "decoder__adapt": True, "user__reaction_delay_s": 0.5, "eeg__source": "synthetic"}
