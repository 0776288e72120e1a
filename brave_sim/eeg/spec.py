"""The EEG source spec string, parsed in one place: `SourceSpec.parse(text)`.

Grammar: `none`, `synthetic`, `replay:FILE`, `intent-replay:FILE[,FILE...]`, `lsl:NAME` (`lsl:`
for the first stream of type EEG), `brainflow:BOARD[,KEY=VALUE...]` with KEY one of
`BOARD_KEYS` (e.g. `brainflow:cyton_daisy,serial_port=/dev/ttyUSB0`). The kind is read
case-blind. A scenario, a session folder and the command line keep the string; everything that
needs its parts asks the parsed spec.
"""
from __future__ import annotations

from typing import Callable, Literal, Optional

from pydantic import BaseModel, ConfigDict

from brave_sim.errors import BraveError

KINDS = ("none", "synthetic", "replay", "intent-replay", "lsl", "brainflow")
#: what the spec string of a board may set (`brainflow:BOARD,KEY=VALUE,...`)
BOARD_KEYS = ("serial_port", "file", "gain")
GRAMMAR = ("none, synthetic, replay:FILE, intent-replay:FILE[,FILE...], lsl:NAME, "
           "brainflow:BOARD[,KEY=VALUE...]")


class SourceSpec(BaseModel):
    """One EEG source spec, its parts named: the files of a replay, the LSL stream, the board."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["none", "synthetic", "replay", "intent-replay", "lsl", "brainflow"]
    #: replay: one recording; intent-replay: one or more
    files: tuple[str, ...] = ()
    #: lsl: the stream's name (None: the first stream of type EEG)
    stream: Optional[str] = None
    #: brainflow: the board's name (cyton_daisy, cyton, synthetic, playback, ...)
    board: Optional[str] = None
    #: brainflow: serial_port, file and gain given in the spec
    board_options: dict[str, str] = {}

    @classmethod
    def parse(cls, text: "str | SourceSpec") -> "SourceSpec":
        """The spec a string names; a malformed one is a BraveError sentence naming it."""
        if isinstance(text, SourceSpec):
            return text
        kind, colon, arg = str(text).strip().partition(":")
        kind = kind.strip().lower()
        if kind not in KINDS:
            raise BraveError(f"unknown EEG source {text!r}; use one of {GRAMMAR}")
        if kind in ("none", "synthetic"):
            if arg.strip():
                raise BraveError(f"EEG source {kind!r} takes no argument (got {text!r})")
            return cls(kind=kind)
        if kind in ("replay", "intent-replay", "brainflow") and not colon:
            raise BraveError(f"EEG source {kind!r} needs an argument, e.g. {kind}:...")
        if kind == "lsl":
            return cls(kind=kind, stream=arg.strip() or None)
        if kind == "brainflow":
            board, options = _board(arg)
            return cls(kind=kind, board=board, board_options=options)
        files = tuple(f.strip() for f in arg.split(",") if f.strip())
        if not files:
            raise BraveError(f"{kind} needs a file: {kind}:FILE" + ("[,FILE...]" if kind == "intent-replay" else ""))
        if kind == "replay" and len(files) > 1:
            raise BraveError(f"replay plays one file ({text!r} names {len(files)}); "
                             "intent-replay:FILE,FILE... takes several")
        return cls(kind=kind, files=files)

    @property
    def live(self) -> bool:
        """A source that runs in wall time (a stream or a board), not on the simulated clock."""
        return self.kind in ("lsl", "brainflow")

    def with_files(self, resolve: Callable[[str], object]) -> "SourceSpec":
        """The same spec with each file passed through `resolve` (e.g. to an absolute path)."""
        return self.model_copy(update={"files": tuple(str(resolve(f)) for f in self.files)})

    def __str__(self) -> str:
        if self.kind in ("none", "synthetic"):
            return self.kind
        if self.kind == "lsl":
            return f"lsl:{self.stream or ''}"
        if self.kind == "brainflow":
            return ",".join([f"brainflow:{self.board}",
                             *(f"{k}={v}" for k, v in self.board_options.items())])
        return f"{self.kind}:{','.join(self.files)}"


def _board(arg: str) -> tuple[str, dict[str, str]]:
    """ "cyton_daisy,serial_port=/dev/ttyUSB0" -> ("cyton_daisy", {"serial_port": "/dev/ttyUSB0"})."""
    board, *items = [part.strip() for part in arg.split(",")]
    options = {}
    for item in filter(None, items):
        key, eq, value = item.partition("=")
        if not eq or key.strip() not in BOARD_KEYS:
            raise BraveError(f"brainflow:{arg}: {item!r} is not KEY=VALUE with KEY one of "
                             f"{', '.join(BOARD_KEYS)}.")
        options[key.strip()] = value.strip()
    return board or "cyton_daisy", options
