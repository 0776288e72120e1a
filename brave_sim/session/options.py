"""`SessionOptions`: everything a session step needs besides the folder, stored in session.json
at `brave session new` and overridable per step.

An unset option is None and means "the default" named beside it (the shipped cohort bundle, the
scenario's seed, ...). session.json files written before the options were typed used sentinels
("" for unset, "none" for no cohort, -1 for the scenario's seed, 0 for the scenario's time
limit); `SessionOptions` reads those as the unset (or no-cohort) value they meant.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

from brave_sim.paths import MODELS, SCENARIOS

#: the pretrained decoder a wearer's session adapts when its montage, rate and classes match
COHORT_BUNDLE = MODELS / "eegmmidb_cohort"
DEFAULT_SCENARIO = SCENARIOS / "grasp_synthetic.toml"
#: the options whose old sentinel "" meant unset
_EMPTY_IS_UNSET = ("classes", "cohort", "train_options", "voice_words", "voice_clips", "scenario", "port")


class SessionOptions(BaseModel):
    """The options of one session (see the module text); unknown keys are ignored on read."""

    model_config = ConfigDict(extra="ignore", frozen=True)

    seed: int = 0
    #: synthetic source: member of the cohort
    subject: int = 0
    check_seconds: float = 10.0
    #: the operator goes on after a no-go (recorded)
    accept_no_go: bool = False
    #: calibration cues per class
    trials: int = 10
    trial_s: float = 4.0
    rest_s: float = 2.0
    cues: Literal["web", "terminal", "none"] = "terminal"
    #: web: seconds to wait for the wearer's page to open
    cue_wait_s: float = 60.0
    #: cues also as the LSL marker stream "brave-cues"
    lsl_markers: bool = True
    #: classes to cue, e.g. "left,right"; unset: the cohort's where it fits, else left,right,idle
    classes: Optional[str] = None
    #: the pretrained bundle to adapt; unset: models/eegmmidb_cohort
    cohort: Optional[str] = None
    #: never adapt a cohort bundle: train from scratch (`--cohort none` on the command line)
    from_scratch: bool = False
    adapt: str = "recentre_meta"
    #: `brave train` options for training from scratch; unset: its defaults
    train_options: Optional[str] = None
    operating_trials: int = 10
    rest_false: float = 0.05
    #: words to enrol, e.g. "marvin=grip,sheila=open"
    voice_words: Optional[str] = None
    #: DIR/<word>/*.wav
    voice_clips: Optional[str] = None
    mic: bool = False
    takes: int = 5
    #: the run's scenario TOML; unset: scenarios/grasp_synthetic.toml
    scenario: Optional[str] = None
    #: sim (the MuJoCo twin) | serial (the arm)
    backend: str = "sim"
    port: Optional[str] = None
    #: the run's episode seed; unset: the scenario's
    run_seed: Optional[int] = Field(None, ge=0)
    #: the run's time limit; unset: the scenario's task.timeout_s
    timeout_s: Optional[float] = Field(None, gt=0)

    @model_validator(mode="before")
    @classmethod
    def _sentinels(cls, data):
        """Read the sentinels of older session.json files (and `--cohort none`) as None."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for key in _EMPTY_IS_UNSET:
            if isinstance(data.get(key), str) and not data[key].strip():
                data[key] = None
        if isinstance(data.get("cohort"), str) and data["cohort"].strip().lower() == "none":
            data["cohort"], data["from_scratch"] = None, True
        if data.get("run_seed") is not None and data["run_seed"] < 0:
            data["run_seed"] = None
        if data.get("timeout_s") is not None and data["timeout_s"] <= 0:
            data["timeout_s"] = None
        return data

    @classmethod
    def of(cls, folder, **overrides) -> "SessionOptions":
        """The options stored in `folder` (a SessionFolder), with the non-None `overrides` on top."""
        stored = dict(folder.meta.get("options") or {})
        if overrides.get("cohort") is not None:
            stored["from_scratch"] = False  # a cohort given now replaces a stored "none"
        stored.update({k: v for k, v in overrides.items() if v is not None})
        return cls.model_validate(stored)

    def stored(self) -> dict:
        """The options as session.json keeps them."""
        return self.model_dump(mode="json")

    @property
    def cohort_bundle(self) -> Path | None:
        """The pretrained bundle to adapt (None: train from scratch)."""
        if self.from_scratch:
            return None
        return Path(self.cohort) if self.cohort else COHORT_BUNDLE

    @property
    def scenario_file(self) -> Path:
        return Path(self.scenario) if self.scenario else DEFAULT_SCENARIO
