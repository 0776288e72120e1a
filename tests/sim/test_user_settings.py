"""One definition of the simulated user's settings: the scenario's [user] keys and defaults."""
from brave_sim.config.user import UserConfig
from brave_sim.scenario import Scenario
from brave_sim.sim.user import UserSettings

#: what the loop sets from the other sections (not [user] keys)
LOOP_SET = {"drive_speed_rad_s", "nudge_step_rad", "step_from_arm", "word_s", "directions"}


def test_user_settings_are_the_user_section_plus_what_the_loop_sets():
    assert set(UserSettings.model_fields) == set(UserConfig.model_fields) | LOOP_SET
    assert not LOOP_SET & set(UserConfig.model_fields)  # never a key of the scenario file
    defaults = UserSettings()
    for name, field in UserConfig.model_fields.items():
        assert getattr(defaults, name) == field.default, name
    assert defaults.word_s == Scenario().voice.word_s


def test_the_scenarios_user_section_becomes_the_settings():
    sc = Scenario().with_overrides(user__tolerance_rad=0.04, user__nudge_plus="right")
    settings = UserSettings(**sc.user.model_dump(), nudge_step_rad=sc.control.kh)
    assert (settings.tolerance_rad, settings.nudge_plus, settings.nudge_step_rad) == (0.04, "right", 0.05)


def test_the_model_takes_a_zero_patience_the_scenario_file_does_not():
    import pytest

    from brave_sim.errors import BraveError

    assert UserSettings(patience_s=0.0).patience_s == 0.0
    assert UserSettings().patience_s == UserConfig().patience_s
    with pytest.raises(BraveError, match="'user.patience_s' is invalid"):
        Scenario().with_overrides(user__patience_s=0.0)
