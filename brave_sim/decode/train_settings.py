"""What training from scratch is told: the user's choices (TrainOptions) and what the bundle
records of them (TrainSettings).

Kept apart from brave_sim.decode.train (mne, torch) so that `brave --help` and a session's
options check stay light.
"""
from __future__ import annotations

import shlex
from dataclasses import dataclass, field
from typing import Literal

from pydantic import (BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator,
                      model_validator)

from brave_sim.decode.models.members import BUNDLED_MEMBERS, GRAPH_MEMBERS, MEMBER_NAMES
from brave_sim.errors import BraveError


@dataclass
class TrainSettings:
    """How recordings become training windows (stored in the bundle's manifest)."""

    band: tuple[float, float] = (8.0, 30.0)
    notch: float | None = 50.0
    filter_order: int = 4
    ica: bool = True
    window: int = 150
    step: int = 25
    tmin: float = 0.5           # skip the first 0.5 s after the cue (ERD onset latency)
    ensemble: dict = field(default_factory=dict)


class TrainOptions(BaseModel):
    """What a user chooses about training from scratch, checked once: `brave train`'s and
    `brave calibrate`'s options and a session's --train-options all build one, and
    `settings()` turns it into the TrainSettings that `train_bundle` takes and the bundle records.

    Defaults are `brave train`'s. `of(**values)` and `parse("epochs=10 members=cnn,ts")` raise
    a one-sentence BraveError for a bad value or an unknown name.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    members: tuple[str, ...] = MEMBER_NAMES
    epochs: int = 30
    align: Literal["none", "euclidean"] = "none"
    band: tuple[float, float] = (8.0, 30.0)
    notch: float = 50.0                 # 0: none
    ica: bool = True
    window: int = 150
    step: int = 25
    tmin: float = 0.5
    val_fraction: float = 0.0           # early stopping on this share of the subjects (0: off)
    patience: int | None = None
    stack_cv: Literal["trial", "subject"] = "trial"
    seed: int = 0

    @field_validator("members", mode="before")
    @classmethod
    def _split_members(cls, value):
        return tuple(m.strip() for m in value.split(",") if m.strip()) if isinstance(value, str) \
            else value

    @field_validator("band", mode="before")
    @classmethod
    def _split_band(cls, value):
        if isinstance(value, str):
            try:
                lo, hi = (float(v) for v in value.split(","))
            except ValueError:
                raise ValueError(f"{value!r} is not LOW,HIGH in Hz, e.g. 8,30") from None
            return lo, hi
        return value

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo):
        n = _namer(info.context)
        bad = [m for m in self.members if m not in BUNDLED_MEMBERS]
        if bad or not any(m in GRAPH_MEMBERS for m in self.members):
            raise ValueError(f"{n('members')} {','.join(self.members)!r} must name some of "
                             f"{', '.join(BUNDLED_MEMBERS)} (ts only beside another member)")
        if not 0 < self.band[0] < self.band[1]:
            raise ValueError(f"{n('band')} {self.band[0]:g},{self.band[1]:g} needs 0 < LOW < HIGH")
        if self.epochs < 1 or self.window < 16 or self.step < 1:
            raise ValueError(f"{n('epochs')}, {n('window')} (>= 16) and {n('step')} must be "
                             "positive")
        if not 0.0 <= self.val_fraction < 0.5 or self.tmin < 0 or (self.patience is not None
                                                                   and self.patience < 1):
            raise ValueError(f"{n('val_fraction')} must be in [0, 0.5), {n('tmin')} >= 0 and "
                             f"{n('patience')} >= 1")
        return self

    @classmethod
    def of(cls, flags: bool = False, **values) -> "TrainOptions":
        """The options from `values`; `flags`: name them in errors as command-line flags
        (--val-fraction) rather than as NAME=VALUE words (val_fraction)."""
        context = {"flags": flags}
        try:
            return cls.model_validate(values, context=context)
        except ValidationError as exc:
            raise BraveError(f"training options: {_first_error(exc, _namer(context))}.") from None

    @classmethod
    def parse(cls, text: str) -> "TrainOptions":
        """Options written as NAME=VALUE words (a dash may stand for the underscore)."""
        values = {}
        for word in shlex.split(text or ""):
            name, eq, value = word.partition("=")
            if not eq or not name:
                raise BraveError(f"training options: {word!r} is not NAME=VALUE (e.g. epochs=10, "
                                 f"members=cnn,ts, ica=false); names: {', '.join(cls.model_fields)}.")
            values[name.replace("-", "_")] = value
        return cls.of(**values)

    def settings(self) -> TrainSettings:
        ensemble = {"members": self.members, "epochs": self.epochs,
                    "align": None if self.align == "none" else self.align, "random_state": self.seed}
        if self.val_fraction > 0:
            ensemble.update(val_fraction=self.val_fraction, patience=self.patience)
        if self.stack_cv != "trial":
            ensemble["stack_cv"] = self.stack_cv
        return TrainSettings(band=self.band, notch=self.notch or None, ica=self.ica,
                             window=self.window, step=self.step, tmin=self.tmin, ensemble=ensemble)


def _namer(context):
    if (context or {}).get("flags"):
        return lambda name: "--" + name.replace("_", "-")
    return lambda name: name


def _first_error(exc: ValidationError, n) -> str:
    error = exc.errors()[0]
    where = ".".join(n(str(p)) for p in error["loc"][:1])
    message = error["msg"].removeprefix("Value error, ")
    if error["type"] == "extra_forbidden":
        return f"{where} is not one of {', '.join(map(n, TrainOptions.model_fields))}"
    return f"{where}: {message}" if where else message
