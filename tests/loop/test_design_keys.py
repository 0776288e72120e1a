"""control.design and its keys: validated like every scenario key, and run in the loop."""
from pathlib import Path

import pytest

from brave_sim.cli import main
from brave_sim.loop import run_episode
from brave_sim.paths import SCENARIOS
from brave_sim.scenario import load_scenario


def run_cli(tmp_path: Path, capsys, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("text, key", [
    ('[control]\ndesign = "gated"\n', "control.design"),
    ('[control]\ndesign = "voice_gated"\ngate_margin = 1.5\n', "control.gate_margin"),
    ('[control]\ngate_timeout_s = -1\n', "control.gate_timeout_s"),
    ('[control]\nvelocity_dead_band = 1.0\n', "control.velocity_dead_band"),
    ('[control]\nevidence_leak = -0.1\n', "control.evidence_leak"),
    ('[control]\nvelocity_gain = 0\n', "control.velocity_gain"),
])
def test_a_bad_design_value_is_one_sentence_exit_2(tmp_path, capsys, text, key):
    code, err = run_cli(tmp_path, capsys, text)
    assert code == 2 and len(err) == 1 and f"'{key}'" in err[0]


def test_voice_gated_without_any_margin_is_refused_before_the_run(tmp_path, capsys):
    code, err = run_cli(tmp_path, capsys, '[control]\ndesign = "voice_gated"\n[task]\ntimeout_s = 1\n')
    assert code == 2 and len(err) == 1 and "gate_margin" in err[0]


def test_designs_run_in_the_loop_and_discrete_is_untouched():
    sc = load_scenario(SCENARIOS / "ci_smoke.toml").with_overrides(task__timeout_s=6.0)
    discrete = run_episode(sc, seed=1)
    assert "control_design" not in discrete
    again = run_episode(sc, seed=1, control__design="discrete")
    assert again["decoder_travel_share"] == discrete["decoder_travel_share"]
    gated = run_episode(sc, seed=1, control__design="voice_gated", control__gate_margin=0.0)
    assert gated["control_design"]["design"] == "voice_gated"
    assert gated["control_design"]["gated_decisions"] > 0
    velocity = run_episode(sc, seed=1, control__design="velocity")
    assert velocity["control_design"]["design"] == "velocity"


def test_a_missing_bundle_names_the_command_that_builds_it(tmp_path, capsys):
    code, err = run_cli(tmp_path, capsys, '[eeg]\nsource = "synthetic"\n[decoder]\nkind = "bundle"\n'
                        'bundle = "no/such/bundle"\nbundle_command = "python -m research.x --out no/such"\n')
    assert code == 2 and len(err) == 1
    assert "does not exist; build it with: python -m research.x --out no/such." in err[0]


@pytest.mark.parametrize("name", ["brain_synthetic.toml", "brain_replay.toml"])
def test_the_item_5_cells_hold_their_design_and_a_build_command(name):
    from brave_sim.scenario import read_scenario_toml

    data = read_scenario_toml(SCENARIOS / name)
    assert data["decoder"]["bundle_command"].startswith("python -m research.study.")
    assert data["control"]["design"] in ("discrete", "voice_gated", "velocity")
    assert len(data["sweep"]["subject_overrides"]) >= 5
    sweep = data["sweep"]
    assert "," not in str(sweep["ka"]) and "," not in str(sweep["kh"])  # one chosen cell
