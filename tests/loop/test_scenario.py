from pathlib import Path

import pytest

from brave_sim.cli import main
from brave_sim.errors import BraveError
from brave_sim.paths import SCENARIOS
from brave_sim.scenario import Scenario, load_scenario


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def _episode_scenarios():
    """Scenario files of single runs (sweep files carry a [sweep] table that `brave sweep` reads)."""
    import tomllib

    return sorted(p.name for p in SCENARIOS.glob("*.toml")
                  if "sweep" not in tomllib.loads(p.read_text()))


@pytest.mark.parametrize("name", _episode_scenarios())
def test_shipped_scenarios_validate(name):
    scenario = load_scenario(SCENARIOS / name)
    assert scenario.name == Path(name).stem


def run_cli(capsys, *argv):
    code = main(["run", *map(str, argv)])
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


def test_unknown_key_is_one_line_exit_2(tmp_path, capsys):
    path = write(tmp_path, "[control]\nka = 0.02\nkx = 1\n")
    code, err = run_cli(capsys, path)
    assert code == 2 and len(err) == 1
    assert "unknown key 'control.kx'" in err[0] and "s.toml" in err[0]


def test_unknown_section_is_named(tmp_path):
    with pytest.raises(BraveError, match="unknown key 'controls'"):
        load_scenario(write(tmp_path, "[controls]\nka = 0.02\n"))


def test_out_of_range_value_names_the_key(tmp_path, capsys):
    code, err = run_cli(capsys, write(tmp_path, "[control]\nka = -0.5\n"))
    assert code == 2 and len(err) == 1
    assert "'control.ka'" in err[0] and "greater than or equal to 0" in err[0]


def test_wrong_type_names_the_key(tmp_path):
    with pytest.raises(BraveError, match="'user.reaction_delay_s'"):
        load_scenario(write(tmp_path, '[user]\nreaction_delay_s = "slow"\n'))


def test_missing_scenario_file(tmp_path, capsys):
    code, err = run_cli(capsys, tmp_path / "nope.toml")
    assert code == 2 and len(err) == 1 and "does not exist" in err[0]


def test_missing_bundle_file_names_the_key(tmp_path, capsys):
    path = write(tmp_path, '[eeg]\nsource = "synthetic"\n'
                           '[decoder]\nkind = "bundle"\nbundle = "models/none.bundle"\n')
    code, err = run_cli(capsys, path)
    assert code == 2 and len(err) == 1
    assert "decoder.bundle" in err[0] and "none.bundle" in err[0]


def test_missing_replay_file_names_the_key(tmp_path):
    with pytest.raises(BraveError, match="eeg.source file .*gone.fif"):
        load_scenario(write(tmp_path, '[eeg]\nsource = "replay:gone.fif"\n'))


def test_bad_toml_is_one_sentence(tmp_path, capsys):
    code, err = run_cli(capsys, write(tmp_path, "[control\nka = 1\n"))
    assert code == 2 and len(err) == 1 and "not valid TOML" in err[0]


def test_bundle_decoder_without_eeg_is_refused(tmp_path):
    with pytest.raises(BraveError, match="needs EEG"):
        load_scenario(write(tmp_path, '[decoder]\nkind = "bundle"\nbundle = "x"\n'))


def test_bad_confusion_and_source(tmp_path):
    with pytest.raises(BraveError, match="decoder.*3x3"):
        load_scenario(write(tmp_path, "[decoder]\nconfusion = [[1, 0], [0, 1]]\n"))
    with pytest.raises(BraveError, match="unknown EEG source"):
        load_scenario(write(tmp_path, '[eeg]\nsource = "telepathy"\n'))


def test_overrides_by_bare_and_section_names():
    scenario = Scenario()
    changed = scenario.with_overrides(ka=0.07, user__reaction_delay_s=0.5)
    assert changed.control.ka == 0.07 and changed.user.reaction_delay_s == 0.5
    assert scenario.control.ka != 0.07  # the original is untouched
    with pytest.raises(BraveError, match="more than one"):
        scenario.with_overrides(accuracy=0.5)
    with pytest.raises(BraveError, match="'control.kh'"):
        scenario.with_overrides(kh=9.0)


def test_run_accepts_a_sweep_file_and_ignores_its_grid():
    scenario = load_scenario(SCENARIOS / "sweep_ci.toml")
    assert scenario.name == "sweep_ci"


def test_scenario_from_dict_validates_and_names_the_origin():
    from brave_sim.scenario import scenario_from_dict

    assert scenario_from_dict({"name": "x"}, "test").name == "x"
    with pytest.raises(BraveError, match="^from a dict: unknown key 'bogus'"):
        scenario_from_dict({"bogus": 1}, "from a dict")
    with pytest.raises(BraveError, match="reject_after"):
        scenario_from_dict({"user": {"reject_after": 5, "reject_memory": 4}}, "test")


def test_measured_voice_needs_an_existing_evaluation_file(tmp_path):
    from brave_sim.scenario import scenario_from_dict

    with pytest.raises(BraveError, match="eval_file"):
        scenario_from_dict({"voice": {"kind": "measured"}}, "test")
    path = tmp_path / "s.toml"
    path.write_text('[voice]\nkind = "measured"\neval_file = "nope.json"\n')
    with pytest.raises(BraveError, match="^s.toml: voice.eval_file file .*nope.json does not exist"):
        load_scenario(path)


def test_sweep_scenarios_use_the_measured_voice_rates():
    # Read as TOML, not loaded: sweep_replay names per-subject bundles that
    # research/study/make_replay_bundles.py builds into the git-ignored runs/ folder.
    import tomllib

    for name in ("sweep_ci", "sweep_simulated", "sweep_synthetic", "sweep_replay"):
        path = SCENARIOS / f"{name}.toml"
        voice = tomllib.loads(path.read_text())["voice"]
        assert voice["kind"] == "measured", name
        assert (path.parent / voice["eval_file"]).is_file(), name
    scenario = load_scenario(SCENARIOS / "sweep_synthetic.toml")
    assert scenario.voice.kind == "measured"
    assert scenario.resolve(scenario.voice.eval_file).is_file()


def test_ka_zero_is_voice_alone_and_negative_gains_are_refused():
    assert Scenario().with_overrides(ka=0.0).control.ka == 0.0
    with pytest.raises(BraveError, match="'control.ka'"):
        Scenario().with_overrides(ka=-0.01)


def _sweep_scenarios():
    import tomllib

    return sorted(p.name for p in SCENARIOS.glob("*.toml") if "sweep" in tomllib.loads(p.read_text()))


@pytest.mark.parametrize("name", _sweep_scenarios())
def test_shipped_sweep_files_validate_with_every_subject_override(name, tmp_path):
    """Bundles that the study scripts make under runs/ (absent from a fresh checkout) are stood
    in for by models/default; every other path is the file's own."""
    import re

    from brave_sim.study.sweep_file import load_sweep_file

    root = SCENARIOS.parent
    text = (SCENARIOS / name).read_text().replace('"../', f'"{root}/').replace(':../', f':{root}/')
    text = re.sub(r'"[^"]*/runs/[^"]*"', f'"{root}/models/default"', text)
    (tmp_path / name).write_text(text)
    scenario, defaults = load_sweep_file(tmp_path / name)
    assert scenario.name == Path(name).stem
    for entry in defaults.subject_overrides or []:
        scenario.with_overrides(**entry)  # every key and value is one the scenario accepts


def test_overrides_replace_a_missing_bundle_before_the_file_check(tmp_path):
    # a wearer's session runs a study scenario with its own bundle: the scenario's unbuilt one
    # must not be asked for, while a missing override still is
    path = SCENARIOS / "brain_synthetic.toml"
    own = tmp_path / "bundle"
    own.mkdir()
    scenario = load_scenario(path, {"decoder__bundle": str(own)})
    assert scenario.resolve(scenario.decoder.bundle) == own
    with pytest.raises(BraveError, match="decoder.bundle file .*nothere does not exist"):
        load_scenario(path, {"decoder__bundle": str(tmp_path / "nothere")})
