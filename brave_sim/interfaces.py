"""The few types every part of the loop agrees on, so the parts can be built and swapped apart.

Data types (Chunk, Decision, Command, ArmState) and the protocols a stage holds its part to
(EEGSource, Decoder, VoiceChannel, ...). A capability only some parts have (a decoder that
adapts, a channel with a live device) is its own small protocol, checked once when the stage is
built, so no stage probes its part with hasattr.

Conventions (see docs/DESIGN.md): EEG in microvolts (float32) from source to decoder, angles in
radians, time in seconds taken from a `Clock`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

#: The arm's seven actuators, in the order every target / state vector uses.
JOINTS: tuple[str, ...] = ("base", "elbow", "thumb", "index", "middle", "ring", "little")
FINGERS: tuple[str, ...] = JOINTS[2:]

#: OpenBCI Cyton+Daisy channels in BrainFlow's order, and its sampling rate.
CYTON_DAISY_CHANNELS: tuple[str, ...] = (
    "Fp1", "Fp2", "C3", "C4", "P7", "P8", "O1", "O2",
    "F7", "F8", "F3", "F4", "T7", "T8", "P3", "P4",
)
CYTON_DAISY_SFREQ: float = 125.0

#: Decoder classes and the action each one means for the active joint.
CLASSES: tuple[str, ...] = ("left", "right", "idle")
ACTION_OF_CLASS: dict[str, int] = {"left": -1, "right": +1, "idle": 0, "rest": 0}


# ---------------------------------------------------------------- EEG
@dataclass(frozen=True)
class SourceInfo:
    """What an EEG source delivers: channel labels, rate and the unit of its samples."""

    ch_names: tuple[str, ...]
    sfreq: float
    units: str = "uV"
    name: str = "eeg"


@dataclass
class Chunk:
    """A block of EEG: `data` is (n_channels, n_samples) float32 µV, `timestamps` (n_samples,) s."""

    data: np.ndarray
    timestamps: np.ndarray
    #: Quality flags for this chunk, e.g. {"nan": 3, "railed": ["C3"]}; empty when clean.
    faults: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[1])


@runtime_checkable
class EEGSource(Protocol):
    """Every way EEG enters: synthetic, replay, LSL, BrainFlow."""

    info: SourceInfo

    def read(self) -> Chunk:
        """Return every sample that became available since the last call (may be empty)."""

    def close(self) -> None: ...


@runtime_checkable
class IntentDriven(Protocol):
    """A source whose content follows the simulated user's intent (synthetic, intent replay)."""

    def set_intent(self, label: str) -> None: ...


# ---------------------------------------------------------------- decoder
@dataclass(frozen=True)
class Decision:
    """One decoder output: class probabilities and the action they lead to."""

    t: float
    label: str                      # one of CLASSES
    action: int                     # -1, 0, +1
    confidence: float
    probabilities: dict[str, float]
    latency_s: float = 0.0          # compute time of this decision


@runtime_checkable
class Decoder(Protocol):
    """What the decision stage asks of a decoder (a bundle's OnlineDecoder or a decoder model):
    take every filtered chunk, and give a decision at `t` (None: no full window yet)."""

    def push(self, chunk: Chunk) -> None: ...

    def decide(self, t: float) -> Decision | None: ...


@runtime_checkable
class IntentObserver(Protocol):
    """A decoder model that decides from the user's true intent (a model, not from EEG)."""

    def observe_intent(self, label: str, t: float) -> None: ...


@runtime_checkable
class Adaptable(Protocol):
    """A decoder that learns online from a corrected window of `window` samples, given as it
    left the filter (`ica_matrix` cleans it as the decoder's own buffer is cleaned).
    `accepted=False` is the partial label "not `label`"."""

    window: int
    ica_matrix: np.ndarray

    def adapt(self, window: np.ndarray, label: str, accepted: bool = True) -> bool: ...


# ---------------------------------------------------------------- voice
@dataclass(frozen=True)
class Command:
    """A recognised voice command. `kind` is one of
    mode, pose, stop, go, nudge, confirm, reject; `value` its argument (e.g. "elbow", "grip", +1)."""

    kind: str
    value: object
    word: str
    confidence: float
    t: float = 0.0
    latency_s: float = 0.0


@runtime_checkable
class VoiceChannel(Protocol):
    """Where the user's words go (`say`, by the simulated user) and come back recognised
    (`poll`, by the voice stage): the speech channel or a voice model."""

    def say(self, word: str, t: float) -> float:
        """Speak `word` at `t`; returns when the utterance ends."""

    def poll(self, t: float) -> list[Command]:
        """The commands recognised by `t` and not returned before."""

    def close(self) -> None: ...


@runtime_checkable
class DeviceEvents(Protocol):
    """A channel on a live input device, reporting its level and faults as event dicts."""

    def events(self) -> list[dict]: ...


# ---------------------------------------------------------------- the HITL law's answers
@dataclass(frozen=True)
class Answer:
    """What the HITL law did on a heard word (a mode switch, a stop, a nudge...): `event` is
    its line in the event log, `event["event"]` its kind."""

    event: dict

    @property
    def kind(self) -> str:
        return self.event["event"]


@dataclass(frozen=True)
class Correction(Answer):
    """A "yes" (`accepted`) or "no" on the decoded label `decoded`: what an adapting decoder
    learns from."""

    decoded: str = ""
    accepted: bool = True


# ---------------------------------------------------------------- arm
@dataclass
class ArmState:
    """What a back-end reads back: time, joint positions and velocities in JOINTS order."""

    t: float
    positions: np.ndarray
    velocities: np.ndarray
    ok: bool = True
    flags: dict = field(default_factory=dict)


@runtime_checkable
class LinkEvents(Protocol):
    """A back-end on a link (serial) that reports disconnects, NACKs and watchdog trips."""

    def pop_events(self) -> list[dict]: ...


@runtime_checkable
class GraspJudge(Protocol):
    """A back-end that sees the object (the twin) and judges the grasp itself."""

    def task_status(self) -> dict: ...


@runtime_checkable
class CandidateVision(Protocol):
    """A back-end that sees where a goal-selection task's candidates stand (the twin)."""

    def candidate_positions(self) -> np.ndarray: ...


@runtime_checkable
class ArmDriver(Protocol):
    """A control design that sets the arm's targets itself (goal selection's autonomy) from
    where ruckig's command is, instead of the HITL law's."""

    def drive(self, t: float, position: np.ndarray) -> np.ndarray: ...
