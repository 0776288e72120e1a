"""`[voice]`: where the voice commands come from, one model per kind.

- `SimulatedVoice` ("simulated"): the flat-rate model, right at `accuracy`, unheard at
  `rejection_rate`, `latency_ms` after the word (brave_sim/sim/voice_model.py; a named option);
- `MeasuredVoice` ("measured"): the model at the per-word rates of a `brave voice-eval` file;
- `SpeechVoice` ("speech"): real clips, or a live input device, through the real recogniser;
- `NoVoice` ("none").

`word_s` is every kind's: how long a word takes to say, which the controller and the simulated
user also plan with.
"""
from __future__ import annotations

from typing import Literal, Optional, Union

from pydantic import Field, model_validator

from brave_sim.config._kinds import KindSection, Kinds, Section


class _Voice(KindSection):
    word_s: float = Field(0.6, gt=0, le=5)
    #: the wearer's vocabulary holds the direction words (up, down, left, right); false: the
    #: brain-needing tasks', where a word heard as one of them is no command
    directions: bool = True


class SimulatedVoice(_Voice):
    TAG = "simulated"
    LABEL = "kind = 'simulated'"

    kind: Literal["simulated"] = "simulated"
    accuracy: float = Field(0.95, ge=0, le=1)
    rejection_rate: float = Field(0.02, ge=0, le=1)
    latency_ms: float = Field(300.0, ge=0, le=5000)

    @model_validator(mode="after")
    def _check(self):
        if self.accuracy + self.rejection_rate > 1.0 + 1e-9:
            raise ValueError("accuracy + rejection_rate must not exceed 1")
        return self


class MeasuredVoice(_Voice):
    TAG = "measured"
    LABEL = "kind = 'measured'"

    kind: Literal["measured"] = "measured"
    #: a voice_eval.json written by `brave voice-eval` (held-out speakers)
    eval_file: str
    #: word durations (research/voice/word_durations.py); unset: word_s for all
    durations_file: Optional[str] = None
    #: the endpointer's hangover, speech offset to utterance end (added to latency)
    hangover_ms: float = Field(300.0, ge=0, le=5000)


class SpeechOptions(Section):
    """`voice.options`: the SpeechVoiceChannel keyword arguments a scenario may set; an unset
    one (None) keeps the channel's own default."""

    #: the clip picker's seed; unset: the episode's seed
    seed: Optional[int] = Field(None, ge=0)
    #: where the simulated user's clips come from ("speech-commands" or "espeak")
    clip_source: Optional[str] = None
    #: the folder of the real clips (DIR/<word>/*.wav)
    speech_dir: Optional[str] = None
    #: recognition latencies round up to a multiple of this (seconds)
    latency_quantum_s: Optional[float] = Field(None, gt=0, le=5)
    #: every command this long after its utterance ends (seconds)
    fixed_latency_s: Optional[float] = Field(None, ge=0, le=5)
    #: the recogniser back-end (brave_sim/voice/backends.py); the only option read with input = "mic"
    backend: Optional[str] = None

    def given(self) -> dict:
        """The options the scenario set, as keyword arguments."""
        return self.model_dump(exclude_none=True)


class SpeechVoice(_Voice):
    TAG = "speech"
    LABEL = "kind = 'speech'"

    kind: Literal["speech"] = "speech"
    #: keyword arguments passed to the real SpeechVoiceChannel
    options: SpeechOptions = SpeechOptions()
    #: a voice profile folder (brave voice-enroll) whose enrolled words the recogniser hears
    profile: Optional[str] = None
    #: what the recogniser hears, the simulated user's real "clips" or a live input device
    #: ("mic", through PortAudio; the run then goes in wall time, docs/voice.md)
    input: Literal["clips", "mic"] = "clips"
    #: mic: the input device, by index or (part of its) name; unset: the system's default
    device: Optional[Union[int, str]] = None


class NoVoice(_Voice):
    TAG = "none"
    LABEL = "kind = 'none'"

    kind: Literal["none"] = "none"


VOICE_KINDS = Kinds("voice", {"kind": (("simulated", "measured", "speech", "none"), "simulated")},
                    lambda values: values["kind"], SimulatedVoice, MeasuredVoice, SpeechVoice, NoVoice)
#: the type of `Scenario.voice`: one of the four models
VoiceConfig = VOICE_KINDS.type
