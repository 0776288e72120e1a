"""Scenario files: one TOML per experiment, validated strictly so a typo never runs silently.

Sections: [task] [control] [eeg] [decoder] [voice] [user] [record] (all keys in docs/loop.md).
[decoder], [voice] and [control] come in kinds (brave_sim/config/): the table stays flat and its
`kind` / `model` / `design` key picks the model that validates it, so a key of another kind is
an error that names that kind. Every problem (unknown key, key of another kind, value out of
range, missing file, bad TOML) becomes one BraveError sentence that names the file and the key.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Optional

from pydantic import Field, PrivateAttr, ValidationError, model_validator

from brave_sim.config import (
    KINDS, ControlConfig, DecoderConfig, DiscreteControl, SimulatedConfusionDecoder, SimulatedVoice,
    UserConfig, VoiceConfig,
)
from brave_sim.config._kinds import Section
from brave_sim.eeg.spec import SourceSpec
from brave_sim.errors import BraveError


class TaskConfig(Section):
    object: str = "cup"
    timeout_s: float = Field(60.0, gt=0, le=3600)
    seed: int = Field(0, ge=0)
    physics_dt: float = Field(0.005, gt=0, le=0.01)
    #: after success, keep running this long (shows the hold), within timeout_s; 0 ends at once
    linger_s: float = Field(0.0, ge=0, le=60)
    #: objects on the table: 1, or a goal selection among 2-4 cups (one of them the goal,
    #: drawn per episode; lifting another fails): the task that control.design = "goal_select"
    #: is built for
    candidates: int = Field(1, ge=1, le=4)


class EEGConfig(Section):
    #: the source spec (brave_sim/eeg/spec.py): "none", "synthetic", "replay:FILE",
    #: "intent-replay:FILE[,FILE...]", "lsl:NAME", "brainflow:BOARD[,KEY=VALUE...]"
    source: str = "none"
    #: subject index (synthetic cohort member; 0 is the first)
    subject: int = Field(0, ge=0, le=200)
    #: seed of the synthetic cohort the subject is drawn from; unset: the episode's seed (a new
    #: cohort per seed). Set it to name one person of a known cohort, e.g. a held-out subject
    #: of the cohort a decoder bundle was trained on.
    cohort_seed: Optional[int] = Field(None, ge=0)
    filter: bool = True
    #: intent-replay: play each movement trial from this long after its cue (brain-only input:
    #: the first second after an EEGMMIDB cue holds the eyes following the target)
    replay_movement_from_s: float = Field(0.0, ge=0, le=10)
    band: tuple[float, float] = (0.5, 45.0)
    notch: Optional[float] = Field(50.0, gt=0)
    _spec: SourceSpec = PrivateAttr()

    @model_validator(mode="after")
    def _check(self):
        try:
            self._spec = SourceSpec.parse(self.source)
        except BraveError as exc:
            raise ValueError(str(exc)) from None
        if not 0 < self.band[0] < self.band[1]:
            raise ValueError("band must be (low, high) with 0 < low < high")
        return self

    @property
    def spec(self) -> SourceSpec:
        """The source string, parsed (once, at validation)."""
        return self._spec


class RecordConfig(Section):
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


class Scenario(Section):
    name: str = "scenario"
    description: str = ""
    task: TaskConfig = TaskConfig()
    control: ControlConfig = DiscreteControl()
    eeg: EEGConfig = EEGConfig()
    decoder: DecoderConfig = SimulatedConfusionDecoder()
    voice: VoiceConfig = SimulatedVoice()
    user: UserConfig = UserConfig()
    record: RecordConfig = RecordConfig()
    #: folder that relative paths in the file are resolved against
    base_dir: str = "."

    @model_validator(mode="after")
    def _check(self):
        if self.decoder.kind == "bundle" and self.eeg.spec.kind == "none":
            raise ValueError("decoder.kind = 'bundle' needs EEG: set eeg.source")
        return self

    def resolve(self, relative: str) -> Path:
        path = Path(relative).expanduser()
        return path if path.is_absolute() else Path(self.base_dir) / path

    def with_overrides(self, **overrides) -> "Scenario":
        """A copy with some values changed: `ka=0.05`, `control__ka=0.05` or `user={...}`.

        A bare key must name exactly one key across the sections (of any kind). An override
        that changes a section's kind (`control__design`, `decoder__kind`, `voice__kind`, ...)
        drops the keys of the old kind the new one lacks; a key given for a kind the section
        does not end up with is an error. Bad values raise BraveError.
        """
        data = self.model_dump()
        sections = [name for name in Scenario.model_fields if isinstance(data.get(name), dict)]
        keys = {name: KINDS[name].keys if name in KINDS else set(data[name]) for name in sections}
        given: dict[str, set] = {}
        for key, value in _expand(overrides, sections):
            if "__" in key:
                section, field = key.split("__", 1)
            elif key in data and key not in sections:
                data[key] = value
                continue
            else:
                owners = [s for s in sections if key in keys[s]]
                if len(owners) != 1:
                    raise BraveError(f"override {key!r} names {'no' if not owners else 'more than one'} "
                                     "scenario key; use section__key.")
                section, field = owners[0], key
            if section not in sections or field not in keys[section]:
                raise BraveError(f"override {key!r} names no scenario key.")
            data[section][field] = value
            given.setdefault(section, set()).add(field)
        for section, fields in given.items():
            model = KINDS[section].model_for(data[section]) if section in KINDS else None
            if model is not None:
                data[section] = {k: v for k, v in data[section].items()
                                 if k in model.model_fields or k in fields}
        return scenario_from_dict(data, f"scenario {self.name!r} with overrides")


def _expand(overrides: dict, sections: list[str]):
    """(key, value) pairs, a whole section's dict (`user={...}`) as one pair per key."""
    for key, value in overrides.items():
        if key in sections and isinstance(value, dict):
            yield from ((f"{key}__{field}", v) for field, v in value.items())
        else:
            yield key, value


def _location(loc: tuple) -> str:
    parts = [str(p) for p in loc if not isinstance(p, int)]
    return ".".join(parts) if parts else "(top level)"


def scenario_from_dict(data: dict, origin: str) -> Scenario:
    """Validate a parsed scenario table; `origin` names it in the one-sentence error."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise BraveError(f"{origin}: {_explain(exc.errors()[0], data)}.") from None


def _explain(err: dict, data: dict) -> str:
    """One validation error as a clause naming the key (and, for a key of another kind, it)."""
    loc = list(err["loc"])
    kinds = KINDS.get(loc[0]) if loc else None
    if kinds is not None and err["type"] in ("union_tag_not_found", "union_tag_invalid"):
        table = data.get(loc[0])
        return kinds.bad_key(table) if isinstance(table, dict) else f"'{loc[0]}' is invalid: input should be a table"
    if kinds is not None and len(loc) > 1 and loc[1] in kinds.models:
        model = kinds.models[loc.pop(1)]
        if err["type"] == "extra_forbidden" and len(loc) == 2:
            foreign = kinds.foreign(str(loc[1]), model)
            if foreign:
                return foreign
    where = _location(tuple(loc))
    if err["type"] == "extra_forbidden":
        return f"unknown key '{where}'"
    message = err["msg"].removeprefix("Value error, ").rstrip(".")
    return f"'{where}' is invalid: {message[:1].lower() + message[1:]}"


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
    for key in ("eval_file", "durations_file") if scenario.voice.kind == "measured" else ():
        name = getattr(scenario.voice, key)
        if name and not scenario.resolve(name).is_file():
            raise BraveError(f"{origin}: voice.{key} file {scenario.resolve(name)} does not exist.")
    if scenario.voice.kind == "speech" and scenario.voice.profile:
        profile = scenario.resolve(scenario.voice.profile) / "profile.json"
        if not profile.is_file():
            raise BraveError(f"{origin}: voice.profile {profile.parent} holds no profile.json (brave voice-enroll).")
    for name in scenario.eeg.spec.files:
        recording = scenario.resolve(name)
        if not recording.exists():
            raise BraveError(f"{origin}: eeg.source file {recording} does not exist.")

