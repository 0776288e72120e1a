"""Each kind of [decoder], [voice] and [control] holds only its own keys; the table stays flat."""
from pathlib import Path

import pytest

from brave_sim.config import (
    BundleDecoder, MeasuredVoice, SimulatedTemporalDecoder, SpeechVoice, VelocityControl, VoiceGatedControl,
)
from brave_sim.errors import BraveError
from brave_sim.paths import SCENARIOS
from brave_sim.scenario import Scenario, load_scenario, scenario_from_dict

SMOKE = SCENARIOS / "ci_smoke.toml"
BUNDLE = '[eeg]\nsource = "synthetic"\n[decoder]\nkind = "bundle"\nbundle = "b"\n'


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


# (scenario text, the key, the kind it belongs to, the kind the table is)
FOREIGN = {
    "temporal key on a bundle": (BUNDLE + 'fit_file = "f.json"\n', "decoder.fit_file",
                                 "model = 'temporal'", "kind = 'bundle'"),
    "bundle key on the confusion model": ('[decoder]\nhysteresis = 0.1\n', "decoder.hysteresis",
                                          "kind = 'bundle'", "model = 'confusion'"),
    "confusion key on the temporal model": ('[decoder]\nmodel = "temporal"\naccuracy = 0.7\n',
                                            "decoder.accuracy", "model = 'confusion'", "model = 'temporal'"),
    "simulated model on a bundle": (BUNDLE + 'model = "temporal"\n', "decoder.model",
                                    "kind = 'simulated'", "kind = 'bundle'"),
    "measured key on the simulated voice": ('[voice]\nhangover_ms = 100\n', "voice.hangover_ms",
                                            "kind = 'measured'", "kind = 'simulated'"),
    "speech key on the simulated voice": ('[voice]\ninput = "mic"\n', "voice.input",
                                          "kind = 'speech'", "kind = 'simulated'"),
    "simulated key on the measured voice": ('[voice]\nkind = "measured"\neval_file = "e.json"\naccuracy = 0.9\n',
                                            "voice.accuracy", "kind = 'simulated'", "kind = 'measured'"),
    "voice_gated key on discrete": ('[control]\ngate_margin = 0.2\n', "control.gate_margin",
                                    "design = 'voice_gated'", "design = 'discrete'"),
    "velocity key on voice_gated": ('[control]\ndesign = "voice_gated"\nvelocity_gain = 3.0\n',
                                    "control.velocity_gain", "design = 'velocity'", "design = 'voice_gated'"),
    "shared key of two designs on discrete": ('[control]\nevidence_leak = 0.5\n', "control.evidence_leak",
                                              "design = 'voice_gated' or design = 'velocity'",
                                              "design = 'discrete'"),
}


@pytest.mark.parametrize("case", sorted(FOREIGN))
def test_a_key_of_another_kind_names_the_file_the_key_and_its_kind(tmp_path, case):
    text, key, owner, kind = FOREIGN[case]
    with pytest.raises(BraveError) as err:
        load_scenario(write(tmp_path, text))
    message = str(err.value)
    assert message.startswith("scenario s.toml: ") and len(message.splitlines()) == 1
    assert f"'{key}' belongs to" in message and owner in message and f"not to {kind}" in message


def test_an_unknown_kind_names_its_key(tmp_path):
    with pytest.raises(BraveError, match=r"'decoder.kind' is invalid: input should be 'simulated' or 'bundle'"):
        load_scenario(write(tmp_path, '[decoder]\nkind = "magic"\n'))
    with pytest.raises(BraveError, match=r"'decoder.model' is invalid: input should be 'confusion' or 'temporal'"):
        load_scenario(write(tmp_path, '[decoder]\nmodel = "hmm"\n'))
    with pytest.raises(BraveError, match=r"'control.design' is invalid"):
        load_scenario(write(tmp_path, '[control]\ndesign = "telekinesis"\n'))
    with pytest.raises(BraveError, match=r"unknown key 'voice.volume'"):
        load_scenario(write(tmp_path, '[voice]\nvolume = 3\n'))


def test_the_flat_table_validates_as_its_kinds_model(tmp_path):
    sc = load_scenario(write(tmp_path, '[decoder]\nmodel = "temporal"\ntemporal_accuracy = 0.7\n'
                                       '[control]\ndesign = "velocity"\nvelocity_gain = 3.0\n'))
    assert isinstance(sc.decoder, SimulatedTemporalDecoder) and sc.decoder.kind == "simulated"
    assert sc.decoder.temporal_accuracy == 0.7
    assert isinstance(sc.control, VelocityControl) and sc.control.velocity_gain == 3.0
    with pytest.raises(BraveError, match="'decoder.bundle' is invalid: field required"):
        scenario_from_dict({"eeg": {"source": "synthetic"}, "decoder": {"kind": "bundle"}}, "test")


def test_an_override_that_changes_the_kind_drops_the_old_kinds_keys():
    smoke = load_scenario(SMOKE)  # simulated decoder (accuracy, latency) and voice (accuracy)
    gated = smoke.with_overrides(control__design="voice_gated", control__gate_margin=0.2)
    assert isinstance(gated.control, VoiceGatedControl) and gated.control.gate_margin == 0.2
    assert gated.control.kh == smoke.control.kh  # the keys every design has stay
    back = gated.with_overrides(control__design="velocity", control__evidence_leak=0.5)
    assert isinstance(back.control, VelocityControl) and back.control.evidence_leak == 0.5
    speech = smoke.with_overrides(voice__kind="speech")
    assert isinstance(speech.voice, SpeechVoice) and speech.voice.word_s == smoke.voice.word_s
    bundle = smoke.with_overrides(eeg__source="synthetic", decoder__kind="bundle", decoder__bundle="b",
                                  decoder__hysteresis=None)
    assert isinstance(bundle.decoder, BundleDecoder) and bundle.decoder.threshold == smoke.decoder.threshold
    measured = smoke.with_overrides(voice={"kind": "measured", "eval_file": "e.json"})
    assert isinstance(measured.voice, MeasuredVoice) and measured.voice.eval_file == "e.json"


def test_an_override_of_another_kinds_key_is_refused():
    with pytest.raises(BraveError, match=r"with overrides: 'control.gate_margin' belongs to control "
                                         r"design = 'voice_gated', not to design = 'discrete'"):
        Scenario().with_overrides(control__gate_margin=0.2)
    with pytest.raises(BraveError, match=r"'decoder.fit_file' belongs to"):
        load_scenario(SMOKE).with_overrides(decoder__fit_file="f.json")
    with pytest.raises(BraveError, match="names no scenario key"):
        Scenario().with_overrides(control__gate_margn=0.2)
    assert Scenario().with_overrides(temporal_accuracy=0.7, model="temporal").decoder.temporal_accuracy == 0.7


def test_voice_options_are_typed_keys_of_the_speech_channel(tmp_path):
    sc = load_scenario(write(tmp_path, '[voice]\nkind = "speech"\n[voice.options]\nfixed_latency_s = 0.1\n'
                                       'backend = "kws"\n'))
    assert sc.voice.options.fixed_latency_s == 0.1 and sc.voice.options.backend == "kws"
    assert sc.voice.options.given() == {"fixed_latency_s": 0.1, "backend": "kws"}  # unset: the channel's
    with pytest.raises(BraveError, match=r"^scenario s.toml: unknown key 'voice.options.speed'\.$"):
        load_scenario(write(tmp_path, '[voice]\nkind = "speech"\n[voice.options]\nspeed = 2\n'))
    with pytest.raises(BraveError, match=r"'voice.options.fixed_latency_s' is invalid"):
        load_scenario(write(tmp_path, '[voice]\nkind = "speech"\n[voice.options]\nfixed_latency_s = "soon"\n'))
    with pytest.raises(BraveError, match=r"'voice.options' belongs to voice kind = 'speech'"):
        load_scenario(write(tmp_path, '[voice.options]\nbackend = "kws"\n'))
    switched = Scenario().with_overrides(voice__kind="speech", voice__options={"latency_quantum_s": 0.2})
    assert switched.voice.options.given() == {"latency_quantum_s": 0.2}
