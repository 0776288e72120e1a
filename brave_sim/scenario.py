"""Scenario files: one TOML per experiment, validated strictly so a typo never runs silently.

Sections: [task] [control] [eeg] [decoder] [voice] [user] [record] (all keys in docs/loop.md).
Every problem (unknown key, value out of range, missing file, bad TOML) becomes one BraveError
sentence that names the file and the key.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from brave_sim.errors import BraveError


EEG_KINDS = ("none", "synthetic", "replay", "intent-replay", "lsl", "brainflow")


def eeg_files(source: str) -> list[str]:
    """The recording files an EEG source spec names (replay and intent-replay)."""
    kind, _, arg = source.partition(":")
    if kind not in ("replay", "intent-replay"):
        return []
    return [f for f in arg.split(",") if f]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TaskConfig(_Section):
    object: str = "cup"
    timeout_s: float = Field(60.0, gt=0, le=3600)
    seed: int = Field(0, ge=0)
    physics_dt: float = Field(0.005, gt=0, le=0.01)
    #: after success, keep running this long (shows the hold), within timeout_s; 0 ends at once
    linger_s: float = Field(0.0, ge=0, le=60)


class ControlConfig(_Section):
    #: 0 = the decoder moves nothing (voice alone), for measuring the decoder's share
    ka: float = Field(0.03, ge=0, le=0.5)
    kh: float = Field(0.05, ge=0, le=0.5)
    decision_rate_hz: float = Field(15.0, ge=1, le=100)
    control_period_s: float = Field(0.01, ge=0.001, le=0.1)
    initial_mode: Literal["base", "elbow", "fingers"] = "base"
    #: voice step halving (bisection): a nudge that reverses the joint's last nudge halves its
    #: step, down to nudge_min x K_h; a mode switch or nudge_reset_s without a nudge restores K_h
    nudge_halving: bool = False
    nudge_min: float = Field(0.125, gt=0, le=1)
    nudge_reset_s: float = Field(3.0, gt=0)
    nudge_reset_on_mode: bool = True
    #: > 1: the step grows back by this factor (up to K_h) from the third nudge in a row the
    #: same way (Rprop-like); 1 = off, the step only halves
    nudge_growth: float = Field(1.0, ge=1, le=4)
    #: a pose word (grip, open, ...) restores K_h for every joint: what follows a pose (the
    #: lift after the grip) is a new sub-task, not the bisection of the last target
    nudge_reset_on_pose: bool = False
    #: how the decoder's output becomes the law's a(t) (brave_sim/control/designs.py): the
    #: 3-class label ("discrete"), left vs right while a voice word holds the gate open
    #: ("voice_gated"), or a continuous speed from p(right) - p(left) ("velocity")
    design: Literal["discrete", "voice_gated", "velocity"] = "discrete"
    #: voice_gated: |p_r - p_l| / (p_r + p_l) needed to move; unset: the per-wearer margin of
    #: the bundle's calibration (its manifest's `gate` trade-off) at gate_rest_budget
    gate_margin: Optional[float] = Field(None, ge=0, lt=1)
    #: voice_gated, margin from the bundle: the lowest margin whose steps at rest stayed within
    #: this share of the calibration session's rest decisions
    gate_rest_budget: float = Field(0.1, ge=0, le=1)
    #: voice_gated: seconds after it opened that the gate closes by itself (0: only stop / pose)
    gate_timeout_s: float = Field(0.0, ge=0, le=600)
    #: voice_gated: the gate is open from the start for the initial mode (the mode shown)
    gate_at_start: bool = True
    #: velocity: a = sign(e) min(1, gain (|e| - dead band)), e the (leaky) p_r - p_l
    velocity_gain: float = Field(2.0, gt=0, le=100)
    velocity_dead_band: float = Field(0.1, ge=0, lt=1)
    #: voice_gated / velocity: evidence accumulation (a leaky integrator) of the left-vs-right
    #: evidence, e = leak e + (1 - leak) x; 0 = each decision alone
    evidence_leak: float = Field(0.0, ge=0, lt=1)


class EEGConfig(_Section):
    #: "none", "synthetic", "replay:FILE", "intent-replay:FILE[,FILE...]", "lsl:NAME",
    #: "brainflow:BOARD"
    source: str = "none"
    #: subject index (synthetic cohort member; 0 is the first)
    subject: int = Field(0, ge=0, le=200)
    #: seed of the synthetic cohort the subject is drawn from; unset: the episode's seed (a new
    #: cohort per seed). Set it to name one person of a known cohort, e.g. a held-out subject
    #: of the cohort a decoder bundle was trained on.
    cohort_seed: Optional[int] = Field(None, ge=0)
    filter: bool = True
    band: tuple[float, float] = (0.5, 45.0)
    notch: Optional[float] = Field(50.0, gt=0)

    @model_validator(mode="after")
    def _check(self):
        kind = self.source.split(":", 1)[0]
        if kind not in EEG_KINDS:
            raise ValueError(f"unknown source {self.source!r} (none, synthetic, replay:FILE, "
                             "intent-replay:FILE[,FILE...], lsl:NAME, brainflow:BOARD)")
        if kind in ("replay", "intent-replay", "brainflow") and ":" not in self.source:
            raise ValueError(f"source {kind!r} needs an argument, e.g. {kind}:...")
        if not 0 < self.band[0] < self.band[1]:
            raise ValueError("band must be (low, high) with 0 < low < high")
        return self


class DecoderConfig(_Section):
    kind: Literal["simulated", "bundle"] = "simulated"
    bundle: Optional[str] = None
    #: the command (run from the repository root) that builds `bundle` when it is missing: the
    #: missing-file error names it (bundles too heavy to build on first use or to ship)
    bundle_command: Optional[str] = None
    #: simulated: which MODEL of a decoder: "confusion" (each decision drawn independently
    #: through `confusion` / `accuracy`) or "temporal" (a semi-Markov model of the decoded
    #: label given the intent, fitted on a real decoder: brave_sim/sim/temporal_decoder.py)
    model: Literal["confusion", "temporal"] = "confusion"
    #: temporal: the fit file (unset: the shipped brave_sim/sim/temporal_decoder_fit.json)
    fit_file: Optional[str] = None
    #: temporal: whose fit ("pooled" or a subject of the fit file, e.g. "S003")
    fit_subject: str = "pooled"
    #: temporal: balanced accuracy of independent decisions on the fit's cue protocol (the
    #: model moved toward a perfect decoder to reach it); unset: as fitted
    temporal_accuracy: Optional[float] = Field(None, gt=0, lt=1)
    #: rows: true left/right/idle; columns: decoded left/right/idle (simulated decoder)
    confusion: Optional[list[list[float]]] = None
    accuracy: float = Field(0.8, ge=0, le=1)
    latency_ms: float = Field(200.0, ge=0, le=5000)
    #: decisions below this confidence count as idle
    threshold: float = Field(0.0, ge=0, le=1)
    #: bundle: the Schmitt trigger's half-width around the threshold (unset: the bundle's)
    hysteresis: Optional[float] = Field(None, ge=0, lt=1)
    #: bundle: filter the EEG as the bundle's manifest says (its training band and notch)
    #: instead of with eeg.band / eeg.notch
    bundle_filters: bool = True
    #: pass each HITL confirmation / rejection with its EEG window to the decoder's adapt()
    adapt: bool = False
    #: bundle: how the OnlineDecoder adapts when adapt = true
    adaptation: Literal["meta", "recentre", "session"] = "meta"
    #: bundle: evidence accumulation before the threshold: the class probabilities averaged
    #: over the last smoothing_s seconds of decisions (0 = off, each window alone)
    smoothing_s: float = Field(0.0, ge=0, le=10)
    #: bundle: "boxcar" (plain mean of those decisions) or "exponential" (time constant smoothing_s)
    smoothing_kind: Literal["boxcar", "exponential"] = "boxcar"

    @model_validator(mode="after")
    def _check(self):
        if self.confusion is not None:
            if len(self.confusion) != 3 or any(len(r) != 3 for r in self.confusion):
                raise ValueError("confusion must be a 3x3 table (left, right, idle)")
            if any(v < 0 for r in self.confusion for v in r) or any(sum(r) <= 0 for r in self.confusion):
                raise ValueError("confusion entries must be >= 0 with positive row sums")
        if self.kind == "bundle" and not self.bundle:
            raise ValueError("kind = 'bundle' needs bundle = PATH")
        if self.model != "temporal" and (self.temporal_accuracy is not None or self.fit_file):
            raise ValueError("temporal_accuracy and fit_file belong to model = 'temporal'")
        if self.model == "temporal" and self.confusion is not None:
            raise ValueError("confusion belongs to model = 'confusion', not 'temporal'")
        return self


class VoiceConfig(_Section):
    #: "simulated": the flat-rate model (accuracy / rejection_rate below, a named option);
    #: "measured": the model at the per-word rates of a `brave voice-eval` file (eval_file);
    #: "speech": real clips through the real recogniser; "none"
    kind: Literal["simulated", "measured", "speech", "none"] = "simulated"
    #: measured: a voice_eval.json written by `brave voice-eval` (held-out speakers)
    eval_file: Optional[str] = None
    #: measured: word durations (research/voice/word_durations.py); unset: word_s for all
    durations_file: Optional[str] = None
    #: measured: the endpointer's hangover, speech offset to utterance end (added to latency)
    hangover_ms: float = Field(300.0, ge=0, le=5000)
    accuracy: float = Field(0.95, ge=0, le=1)
    rejection_rate: float = Field(0.02, ge=0, le=1)
    latency_ms: float = Field(300.0, ge=0, le=5000)
    word_s: float = Field(0.6, gt=0, le=5)
    #: keyword arguments passed to the real SpeechVoiceChannel (kind = "speech")
    options: dict = Field(default_factory=dict)
    #: speech: a voice profile folder (brave voice-enroll) whose enrolled words the recogniser hears
    profile: Optional[str] = None
    #: speech: what the recogniser hears, the simulated user's real "clips" or a live input
    #: device ("mic", through PortAudio; the run then goes in wall time, docs/voice.md)
    input: Literal["clips", "mic"] = "clips"
    #: mic: the input device, by index or (part of its) name; unset: the system's default
    device: Optional[Union[int, str]] = None

    @model_validator(mode="after")
    def _check(self):
        if self.accuracy + self.rejection_rate > 1.0 + 1e-9:
            raise ValueError("accuracy + rejection_rate must not exceed 1")
        if self.kind == "measured" and not self.eval_file:
            raise ValueError("kind = 'measured' needs eval_file = PATH (a voice_eval.json)")
        if self.input == "mic" and self.kind != "speech":
            raise ValueError("input = 'mic' needs kind = 'speech'")
        return self


class UserConfig(_Section):
    reaction_delay_s: float = Field(0.35, ge=0, le=5)
    perception_noise_rad: float = Field(0.01, ge=0, le=0.5)
    tolerance_rad: float = Field(0.03, gt=0, le=0.5)
    nudge_zone_rad: float = Field(0.12, ge=0, le=1)
    word_gap_s: float = Field(0.3, ge=0, le=5)
    patience_s: float = Field(2.0, gt=0, le=30)
    reject_wrong: bool = True
    use_poses: bool = False
    squeeze_s: float = Field(0.6, ge=0, le=10)
    dwell_s: float = Field(0.3, ge=0, le=10)
    decoder_lag_s: float = Field(0.3, ge=0, le=5)
    recheck_factor: float = Field(1.5, ge=1, le=100)
    expect_latency_s: float = Field(0.4, ge=0, le=10)
    #: shortest burst of imagery the simulated user plans (the real decoder needs ~1-1.5 s)
    min_imagery_s: float = Field(0.0, ge=0, le=10)
    #: "no" after this many wrong decoded movements among the last `reject_memory` perceived
    reject_after: int = Field(3, ge=1, le=100)
    reject_memory: int = Field(4, ge=1, le=100)
    # how a trained user plays the HITL law (docs/study.md, "the trained user"); off by default
    #: coarse travel by voice nudges (K_h), imagery for the fine rest
    coarse_by_voice: bool = False
    #: ... while at least this fraction of a nudge step is left to travel
    coarse_fraction: float = Field(0.75, gt=0, le=5)
    #: say the next nudge before the last is seen landing (same direction, a whole step left)
    pipeline_nudges: bool = False
    #: fine travel by imagery inside the nudge zone too (instead of nudges)
    fine_by_imagery: bool = False
    #: the words for +1 / -1 nudges (up/right = +1, down/left = -1)
    nudge_plus: Literal["up", "right"] = "up"
    nudge_minus: Literal["down", "left"] = "down"
    #: end planned imagery this much early (the decoder's lag as the user learned it)
    anticipate_s: float = Field(0.0, ge=0, le=5)
    #: after a mode switch, fix an earlier joint that drifted before moving on
    recheck_on_switch: bool = False
    #: with use_poses: say "grip" in the active mode, no switch to fingers and back
    pose_without_mode: bool = False
    #: lifting with an empty hand for regrasp_after_s: open it and reach again
    regrasp: bool = False
    regrasp_after_s: float = Field(1.0, ge=0.1, le=10)
    #: judge a joint placed only once the user's own last nudge could be seen landed
    accept_after_landing: bool = False
    #: say the next fine nudge only once the last one could be seen landed (the same time as
    #: accept_after_landing), not as soon as the word could have been heard
    nudge_after_landing: bool = False
    #: with fine_by_imagery: once this many planned bursts' worth of imagery time (summed, cut
    #: short ones too) on one target has not brought the joint a tolerance closer, travel to it
    #: by voice nudges (0: imagery every time)
    imagery_tries: int = Field(0, ge=0, le=100)

    @model_validator(mode="after")
    def _check_reject(self):
        if self.reject_after > self.reject_memory:
            raise ValueError("reject_after must not exceed reject_memory")
        return self


class RecordConfig(_Section):
    rerun: bool = False
    video: bool = False
    events: bool = True
    eeg: bool = True
    arm_rate_hz: float = Field(30.0, gt=0, le=500)
    #: rate of "arm" lines (joint positions, targets, grasp) in events.jsonl; 0 = none
    arm_events_hz: float = Field(10.0, ge=0, le=100)
    video_fps: float = Field(15.0, ge=1, le=60)
    width: int = Field(320, ge=16, le=1920)
    height: int = Field(240, ge=16, le=1080)


class Scenario(_Section):
    name: str = "scenario"
    description: str = ""
    task: TaskConfig = TaskConfig()
    control: ControlConfig = ControlConfig()
    eeg: EEGConfig = EEGConfig()
    decoder: DecoderConfig = DecoderConfig()
    voice: VoiceConfig = VoiceConfig()
    user: UserConfig = UserConfig()
    record: RecordConfig = RecordConfig()
    #: folder that relative paths in the file are resolved against
    base_dir: str = "."

    @model_validator(mode="after")
    def _check(self):
        if self.decoder.kind == "bundle" and self.eeg.source == "none":
            raise ValueError("decoder.kind = 'bundle' needs EEG: set eeg.source")
        return self

    def resolve(self, relative: str) -> Path:
        path = Path(relative).expanduser()
        return path if path.is_absolute() else Path(self.base_dir) / path

    def with_overrides(self, **overrides) -> "Scenario":
        """A copy with some values changed: `ka=0.05`, `control__ka=0.05` or `user={...}`.

        A bare key must name exactly one field across the sections; bad values raise BraveError.
        """
        data = self.model_dump()
        sections = [name for name, f in Scenario.model_fields.items()
                    if isinstance(data.get(name), dict)]
        for key, value in overrides.items():
            if "__" in key:
                section, field = key.split("__", 1)
            elif key in data and not isinstance(data[key], dict):
                data[key] = value
                continue
            elif key in sections and isinstance(value, dict):
                data[key].update(value)
                continue
            else:
                owners = [s for s in sections if key in data[s]]
                if len(owners) != 1:
                    raise BraveError(f"override {key!r} names {'no' if not owners else 'more than one'} "
                                     "scenario key; use section__key.")
                section, field = owners[0], key
            if section not in sections or field not in data[section]:
                raise BraveError(f"override {key!r} names no scenario key.")
            data[section][field] = value
        return scenario_from_dict(data, f"scenario {self.name!r} with overrides")


def _location(loc: tuple) -> str:
    parts = [str(p) for p in loc if not isinstance(p, int)]
    return ".".join(parts) if parts else "(top level)"


def scenario_from_dict(data: dict, origin: str) -> Scenario:
    """Validate a parsed scenario table; `origin` names it in the one-sentence error."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = _location(err["loc"])
        if err["type"] == "extra_forbidden":
            raise BraveError(f"{origin}: unknown key '{where}'.") from None
        message = err["msg"].removeprefix("Value error, ").rstrip(".")
        message = message[:1].lower() + message[1:]
        raise BraveError(f"{origin}: '{where}' is invalid: {message}.") from None


def read_scenario_toml(path: str | Path) -> dict:
    """The raw tables of a scenario file; a missing or malformed file is one sentence."""
    path = Path(path)
    if not path.is_file():
        raise BraveError(f"scenario file {path} does not exist.")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise BraveError(f"scenario {path.name} is not valid TOML ({exc}).") from None
    except UnicodeDecodeError:
        raise BraveError(f"scenario {path.name} is not a UTF-8 text file.") from None


def load_scenario(path: str | Path, overrides: dict | None = None) -> Scenario:
    """Read and validate a scenario file, with `overrides` (as `Scenario.with_overrides`) on
    top; then check that the files it names exist (a file an override replaces is not needed)."""
    path = Path(path)
    data = read_scenario_toml(path)
    data.pop("sweep", None)  # a sweep file's grid (brave sweep reads it); a run ignores it
    data.setdefault("name", path.stem)
    data["base_dir"] = str(path.resolve().parent)
    scenario = scenario_from_dict(data, f"scenario {path.name}")
    if overrides:
        scenario = scenario.with_overrides(**overrides)
    check_files(scenario, path.name)
    return scenario


def check_files(scenario: Scenario, origin: str) -> None:
    """Fail early, naming the key, when a file the scenario points at is missing."""
    if scenario.decoder.kind == "bundle":
        bundle = scenario.resolve(scenario.decoder.bundle)
        if not bundle.exists():
            build = scenario.decoder.bundle_command
            raise BraveError(f"{origin}: decoder.bundle file {bundle} does not exist"
                             + (f"; build it with: {build}" if build else "") + ".")
    for key in ("eval_file", "durations_file"):
        name = getattr(scenario.voice, key) if scenario.voice.kind == "measured" else None
        if name and not scenario.resolve(name).is_file():
            raise BraveError(f"{origin}: voice.{key} file {scenario.resolve(name)} does not exist.")
    if scenario.voice.kind == "speech" and scenario.voice.profile:
        profile = scenario.resolve(scenario.voice.profile) / "profile.json"
        if not profile.is_file():
            raise BraveError(f"{origin}: voice.profile {profile.parent} holds no profile.json (brave voice-enroll).")
    for name in eeg_files(scenario.eeg.source):
        recording = scenario.resolve(name)
        if not recording.exists():
            raise BraveError(f"{origin}: eeg.source file {recording} does not exist.")


_validate = scenario_from_dict  # the former private name
