"""The scenario's sections that come in kinds (decoder, voice, control), each kind its own
pydantic model chosen from the flat table, and the simulated user's settings.

brave_sim.scenario assembles them into `Scenario`; code that reads a kind's key first checks
the kind (`sc.decoder.kind == "bundle"`, `sc.control.design == "velocity"`).
"""
from brave_sim.config.control import (
    CONTROL_KINDS, ControlConfig, DiscreteControl, GoalSelectControl, VelocityControl, VoiceGatedControl,
)
from brave_sim.config.decoder import (
    DECODER_KINDS, BundleDecoder, DecoderConfig, SimulatedConfusionDecoder, SimulatedTemporalDecoder,
)
from brave_sim.config.user import UserConfig
from brave_sim.config.voice import (
    VOICE_KINDS, MeasuredVoice, NoVoice, SimulatedVoice, SpeechOptions, SpeechVoice, VoiceConfig,
)

#: the sections with kinds, by name
KINDS = {k.section: k for k in (DECODER_KINDS, VOICE_KINDS, CONTROL_KINDS)}

__all__ = [
    "KINDS", "BundleDecoder", "ControlConfig", "DecoderConfig", "DiscreteControl", "MeasuredVoice",
    "NoVoice", "SimulatedConfusionDecoder", "SimulatedTemporalDecoder", "SimulatedVoice", "SpeechOptions", "SpeechVoice",
    "GoalSelectControl", "UserConfig", "VelocityControl", "VoiceConfig", "VoiceGatedControl",
]
