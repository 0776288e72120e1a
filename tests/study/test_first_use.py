"""`brave sweep` builds a study scenario's missing bundles on first use (decoder.bundle_command),
or with --no-build names the command; a failing command is one sentence."""
from pathlib import Path

from brave_sim.cli import main
from brave_sim.study.first_use import build_missing_bundles, needed_bundles


def _scenario(tmp_path: Path, command: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(
        '[task]\ntimeout_s = 3.0\n[eeg]\nsource = "synthetic"\n'
        f'[decoder]\nkind = "bundle"\nbundle = "b0"\nbundle_command = "{command}"\n'
        '[record]\nrerun = false\nvideo = false\n'
        '[sweep]\nka = "0.01"\nkh = "0.1"\nseeds = 1\n'
        '[[sweep.subject_overrides]]\ndecoder__bundle = "b0"\n'
        '[[sweep.subject_overrides]]\ndecoder__bundle = "b1"\n')
    return path


def test_the_bundles_named_are_the_scenarios_and_each_subjects(tmp_path):
    from brave_sim.scenario import read_scenario_toml

    path = _scenario(tmp_path, "true")
    assert needed_bundles(path, read_scenario_toml(path)) == [tmp_path / "b0", tmp_path / "b0",
                                                              tmp_path / "b1"]


def test_a_sweep_builds_missing_bundles_once_then_runs(tmp_path, capsys):
    # `python` must be the interpreter running brave (the command runs from the repo root)
    train = ("python -m brave_sim.cli train --synthetic-subjects 3 --test-subjects 1 --trials 4 "
             "--members rf --quiet --out {out}")
    path = _scenario(tmp_path, f"{train.format(out=tmp_path / 'b0')} && "
                               f"cp -r {tmp_path / 'b0'} {tmp_path / 'b1'}")
    assert main(["sweep", str(path), "--serial", "--quiet", "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "b0" / "manifest.json").is_file() and (tmp_path / "b1").is_dir()
    assert (tmp_path / "out" / "summary.json").is_file()
    assert build_missing_bundles(path) is False  # built: nothing to do the second time


def test_no_build_names_the_command_and_a_failing_command_is_one_sentence(tmp_path, capsys):
    path = _scenario(tmp_path, "exit 3")
    assert main(["sweep", str(path), "--serial", "--no-build", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not exist; build it with: exit 3." in err[0]
    assert main(["sweep", str(path), "--serial", "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "brave: building the bundles of s.toml failed (exit 3): exit 3"
    assert not (tmp_path / "b0").exists()
