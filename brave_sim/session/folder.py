"""One folder per wearer session, `sessions/<name>/`, and its `session.json`: what each step
made, so a session resumes where it stopped and a report can be built from it.

Layout (every path relative to the session folder; a step writes only under its own entry):

    session.json            the session's header and one line per finished (or failed) step
    signal_check/           signal check: check.json, table.txt, check.rrd
    calibration/            cue-based recording: stream/ (append-only, crash-safe), raw.fif, bids/
    decoder/                the wearer's decoder bundle (trained or adapted from the cohort)
    operating_point/        second cue session for the operating point: stream/, raw.fif
    voice/                  voice enrolment clips and profile
    runs/<k>/               runs on the twin or the arm (`brave run` output folders)
    report.html             the session report (mne.Report)

`session.json` is rewritten atomically (temp file + rename), so a crash leaves the previous
version: a step not on record is simply run again.
"""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

from brave_sim.atomic import write_json_atomic
from brave_sim.errors import BraveError

#: The guided flow's steps, in order (`brave session resume` runs the first not done).
STEPS = ("check", "calibrate", "train", "operating-point", "enrol", "run")
#: Where each step writes (relative to the session folder).
STEP_DIRS = {"check": "signal_check", "calibrate": "calibration", "train": "decoder",
             "operating-point": "operating_point", "enrol": "voice", "run": "runs",
             "report": "."}
REPORT_FILE = "report.html"
SESSION_FILE = "session.json"
DEFAULT_ROOT = Path("sessions")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class SessionFolder:
    """A session folder on disk. Create with `create`, open an existing one with `open`."""

    def __init__(self, path: Path, meta: dict):
        self.path = Path(path)
        self.meta = meta

    # -- creating and opening ------------------------------------------------------------
    @classmethod
    def create(cls, name: str, *, source: str, ch_names, sfreq: float,
               root: Path = DEFAULT_ROOT, extra: dict | None = None) -> "SessionFolder":
        """A new session `name` under `root` for a montage (`ch_names`, `sfreq`) and a source."""
        if not _NAME.match(name):
            raise BraveError(f"the session name {name!r} must be letters, digits, '.', '_' or '-' "
                             "(at most 64, starting with a letter or digit).")
        path = Path(root) / name
        if (path / SESSION_FILE).exists():
            raise BraveError(f"the session {path} already exists; resume it with "
                             f"`brave session resume {name}` or choose another name.")
        path.mkdir(parents=True, exist_ok=True)
        meta = {"name": name, "created": _now(), "source": source,
                "montage": {"ch_names": list(ch_names), "sfreq": float(sfreq)},
                **(extra or {}), "steps": []}
        folder = cls(path, meta)
        folder.save()
        return folder

    @classmethod
    def open(cls, name_or_path, root: Path = DEFAULT_ROOT) -> "SessionFolder":
        """An existing session, by name (under `root`) or by folder path."""
        path = Path(name_or_path)
        if not (path / SESSION_FILE).exists():
            path = Path(root) / str(name_or_path)
        file = path / SESSION_FILE
        if not file.exists():
            raise BraveError(f"no session {name_or_path!r}: {file} does not exist "
                             "(start one with `brave session new NAME --source SPEC`).")
        try:
            meta = json.loads(file.read_text())
            meta["montage"]["ch_names"], meta["montage"]["sfreq"], meta["steps"]
        except (ValueError, KeyError, TypeError):
            raise BraveError(f"{file} is damaged (not a session file this version wrote).") from None
        return cls(path, meta)

    # -- reading -------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.meta["name"]

    @property
    def ch_names(self) -> list[str]:
        return list(self.meta["montage"]["ch_names"])

    @property
    def sfreq(self) -> float:
        return float(self.meta["montage"]["sfreq"])

    def step_dir(self, step: str, make: bool = True) -> Path:
        """The folder a step writes into (created unless `make` is False)."""
        try:
            sub = STEP_DIRS[step]
        except KeyError:
            raise BraveError(f"unknown session step {step!r}; steps: {', '.join(STEP_DIRS)}.") from None
        d = self.path / sub
        if make:
            d.mkdir(parents=True, exist_ok=True)
        return d

    def last(self, step: str, status: str | None = "done") -> dict | None:
        """The latest line of `step` with `status` (None: any status), or None."""
        for line in reversed(self.meta["steps"]):
            if line["step"] == step and status in (None, line["status"]):
                return line
        return None

    def done(self, step: str) -> bool:
        return self.last(step) is not None

    def next_step(self, steps=STEPS) -> str | None:
        """The first step of the flow not done yet (None: all done)."""
        return next((s for s in steps if not self.done(s)), None)

    def output(self, step: str, key: str) -> Path | None:
        """A path the last successful `step` recorded under `key`, made absolute (None if none)."""
        line = self.last(step)
        rel = (line or {}).get("outputs", {}).get(key)
        return self.path / rel if rel else None

    def check_montage(self, ch_names, sfreq: float, what: str = "the source") -> None:
        """One sentence, exit 2, when `what` has another montage or rate than the session."""
        if [str(c) for c in ch_names] != self.ch_names or abs(float(sfreq) - self.sfreq) > 1e-6:
            raise BraveError(
                f"{what} has {len(list(ch_names))} channels at {float(sfreq):g} Hz "
                f"({', '.join(list(ch_names)[:4])}...), but the session {self.name} was started "
                f"with {len(self.ch_names)} at {self.sfreq:g} Hz ({', '.join(self.ch_names[:4])}...); "
                "start a new session for another montage.")

    # -- writing -------------------------------------------------------------------------
    def record_step(self, step: str, status: str = "done", outputs: dict | None = None,
                    summary: dict | None = None) -> dict:
        """Append one line for `step` (outputs: key -> path inside the folder) and save."""
        if status not in ("done", "failed"):
            raise ValueError(f"status must be 'done' or 'failed', not {status!r}")
        rel = {}
        for key, p in (outputs or {}).items():
            p = Path(p)
            rel[key] = str(p.resolve().relative_to(self.path.resolve())) if p.is_absolute() else str(p)
        line = {"step": step, "status": status, "at": _now(), "outputs": rel,
                "summary": summary or {}}
        self.meta["steps"].append(line)
        self.save()
        return line

    def save(self) -> None:
        """Rewrite session.json atomically (a crash leaves the previous version)."""
        write_json_atomic(self.path / SESSION_FILE, self.meta)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")
