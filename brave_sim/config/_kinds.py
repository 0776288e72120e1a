"""A section that comes in kinds: one pydantic model per kind, chosen from a flat table.

A scenario file keeps one flat table per section (`[decoder] kind = "bundle" bundle = ...`);
`Kinds` reads the keys that choose the kind (`kind`, `model`, `design`) and validates the table
as that kind's model, so each kind's keys live only on its model. It also says which kind a key
belongs to, for the error about a key given to another kind, and which keys to drop when an
override switches the kind.
"""
from __future__ import annotations

from typing import Annotated, Callable, ClassVar, Optional, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Tag


class Section(BaseModel):
    """A scenario section: unknown keys are errors, values never change after validation."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class KindSection(Section):
    """One kind of a section with kinds: `TAG` names it, `LABEL` says it in a sentence."""

    TAG: ClassVar[str]
    LABEL: ClassVar[str]


class Kinds:
    """The kinds of section `section`: `choosers` are the keys that pick the kind, in order,
    each with its values and default; `tag_of(values)` maps their values to a kind's TAG."""

    def __init__(self, section: str, choosers: dict[str, tuple[tuple[str, ...], str]],
                 tag_of: Callable[[dict], str], *models: type[KindSection]):
        self.section, self.choosers, self.tag_of = section, choosers, tag_of
        self.models = {m.TAG: m for m in models}
        self.type = Annotated[Union[tuple(Annotated[m, Tag(m.TAG)] for m in models)],
                              Discriminator(self._tag)]
        self.keys = {key for m in models for key in m.model_fields}

    def _values(self, value, strict: bool) -> dict | None:
        if isinstance(value, BaseModel):
            return {key: getattr(value, key, default) for key, (_, default) in self.choosers.items()}
        if not isinstance(value, dict):
            return None
        values = {key: value.get(key, default) for key, (_, default) in self.choosers.items()}
        if any(values[key] not in allowed for key, (allowed, _) in self.choosers.items()):
            return None
        model = self.models[self.tag_of(values)]
        if strict and any(key in value and key not in model.model_fields for key in self.choosers):
            return None  # e.g. model = "temporal" given to kind = "bundle": see bad_key
        return values

    def _tag(self, value) -> Optional[str]:
        values = self._values(value, strict=True)
        return None if values is None else self.tag_of(values)

    def model_for(self, table: dict) -> Optional[type[KindSection]]:
        """The kind's model the choosing keys of a table name (None: they are invalid)."""
        values = self._values(table, strict=False)
        return None if values is None else self.models[self.tag_of(values)]

    def bad_key(self, table: dict) -> str:
        """Why no kind fits a table: its first invalid choosing key, as a sentence."""
        values = {key: table.get(key, default) for key, (_, default) in self.choosers.items()}
        # the kind the valid choosing keys name (an invalid one read as its default)
        valid = {key: values[key] if values[key] in allowed else default
                 for key, (allowed, default) in self.choosers.items()}
        model = self.models[self.tag_of(valid)]
        for key, (allowed, _) in self.choosers.items():
            if key in table and key not in model.model_fields:
                return self.foreign(key, model)  # e.g. model = ... given to kind = 'bundle'
            if values[key] not in allowed:
                return (f"'{self.section}.{key}' is invalid: input should be "
                        + " or ".join(repr(a) for a in allowed))
        return f"'{self.section}' fits no kind"

    def foreign(self, key: str, model: type[KindSection]) -> Optional[str]:
        """The sentence for `key` given to `model`'s kind when another kind owns it (else None)."""
        owners = [m.LABEL for m in self.models.values() if key in m.model_fields]
        if not owners:
            return None
        return (f"'{self.section}.{key}' belongs to {self.section} {' or '.join(owners)}, "
                f"not to {model.LABEL}")
