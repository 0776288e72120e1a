"""Progress and time left for the long commands (eval, train, calibrate, sweep, voice-eval).

A command opens one `Progress` (quiet or not); library code is handed it, or None, and opens
`task(total, description)`s on it, calling `advance()` as units of work finish and
`update(description)` as it moves on. Library code never prints: with None it gets a silent
task (`tasks_of(None)`), so library users and tests see nothing.

On a terminal (stdout and stderr both TTYs) the tasks are rich bars with the unit count, the time
elapsed and the time left. Anywhere else (CI logs, pipes, files) they are plain lines on stderr,
never a carriage return: one when a top-level task starts and ends, and in between at most one
every `interval_s` (when a unit finishes or the description changes), each with the unit count,
the time elapsed and the time left. Time left is the mean time per finished unit so far times
the units left.
"""
from __future__ import annotations

import sys
import time

PLAIN_INTERVAL_S = 15.0


def _clock(seconds: float) -> str:
    seconds = int(round(max(seconds, 0.0)))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{s:02d}s" if m else f"{s}s")


class Task:
    """One unit count: `advance()` when a unit finishes, `update(description)` as work moves on.
    Closing it (or leaving its `with` block) removes it from the display."""

    def __init__(self, owner: "Progress", total: int | None, description: str, parent: "Task | None"):
        self.owner, self.total, self.description, self.parent = owner, total, description, parent
        self.completed = 0
        self.started = time.monotonic()
        self.ended: float | None = None
        self.closed = False

    def advance(self, n: int = 1, description: str | None = None) -> None:
        self.completed += n
        if description is not None:
            self.description = description
        self.owner._changed(self)

    def update(self, description: str | None = None, total: int | None = None) -> None:
        if description is not None:
            self.description = description
        if total is not None:
            self.total = total
        self.owner._changed(self)

    def elapsed_s(self) -> float:
        return (self.ended if self.ended is not None else time.monotonic()) - self.started

    def eta_s(self) -> float | None:
        """Seconds left at the mean pace so far (None until a unit has finished, or when closed)."""
        if not self.total or not self.completed or self.closed:
            return None
        return self.elapsed_s() / self.completed * max(self.total - self.completed, 0)

    def counts(self) -> str:
        return f"{self.completed}/{self.total}" if self.total else f"{self.completed}"

    def close(self) -> None:
        if not self.closed:
            self.closed, self.ended = True, time.monotonic()
            self.owner._closed(self)

    def __enter__(self) -> "Task":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Progress:
    """The progress display of one command run (a context manager).

    label: what prefixes plain lines, e.g. "brave eval". quiet: show nothing at all.
    live: force the rich display on (True) or off (False); default: when stdout and stderr are
    both terminals. stream: where plain lines go (default sys.stderr).
    """

    def __init__(self, label: str = "brave", quiet: bool = False, live: bool | None = None,
                 stream=None, interval_s: float = PLAIN_INTERVAL_S):
        self.label, self.quiet, self.interval_s = label, quiet, interval_s
        self.live = (not quiet) and (live if live is not None else _terminal())
        self.stream = stream
        self.open: list[Task] = []
        self._rich = None
        self._ids: dict[int, int] = {}
        self._last_line = -float("inf")

    # ------------------------------------------------------------ context
    def __enter__(self) -> "Progress":
        if self.live:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress as RichProgress, TextColumn

            self._rich = RichProgress(TextColumn("{task.description}"), BarColumn(),
                                      MofNCompleteColumn(), _time_column(),
                                      console=Console(stderr=True), transient=False)
            self._rich.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        failed = exc[0] is not None
        for task in list(self.open):
            if failed:  # no "done" line for work that stopped on an error
                self.open.remove(task)
            else:
                task.close()
        if self._rich is not None:
            self._rich.__exit__(*exc)
            self._rich = None

    # ------------------------------------------------------------ the API
    def task(self, total: int | None, description: str) -> Task:
        """A new unit count; nested under the innermost task still open."""
        task = Task(self, total, description, self.open[-1] if self.open else None)
        self.open.append(task)
        if self._rich is not None:
            self._ids[id(task)] = self._rich.add_task(description, total=total, brave_task=task)
        elif not self.quiet and task.parent is None:
            self._line(task, force=True)
        return task

    # ------------------------------------------------------------ internals
    def _changed(self, task: Task) -> None:
        if self.quiet or task.closed:
            return
        if self._rich is not None:
            self._rich.update(self._ids[id(task)], completed=task.completed, total=task.total,
                              description=task.description)
        else:
            self._line(task, force=False)

    def _closed(self, task: Task) -> None:
        if task in self.open:
            self.open.remove(task)
        if self.quiet:
            return
        if self._rich is not None:
            task_id = self._ids.pop(id(task), None)
            if task_id is not None and task.parent is not None:
                self._rich.remove_task(task_id)
        elif task.parent is None:
            self._line(task, force=True, done=True)

    def _line(self, task: Task, force: bool, done: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_line < self.interval_s:
            return
        self._last_line = now
        top = task if done else (self.open[0] if self.open else task)
        chain = [top] if done else self.open
        parts = " | ".join(f"{t.description}: {t.counts()}" for t in chain)
        timing = f"{_clock(top.elapsed_s())} elapsed"
        if done:
            timing = f"done in {_clock(top.elapsed_s())}"
        elif top.eta_s() is not None:
            timing += f", about {_clock(top.eta_s())} left"
        print(f"[{self.label}] {parts} ({timing})", file=self.stream or sys.stderr, flush=True)


def _terminal() -> bool:
    try:
        return sys.stdout.isatty() and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def _time_column():
    """Built on first use, so that importing this module does not import rich."""
    from rich.progress import ProgressColumn
    from rich.text import Text

    class TimeColumn(ProgressColumn):
        """Elapsed and time left at the mean pace so far (rich's own estimate needs fast units)."""

        def render(self, rich_task):
            task = rich_task.fields.get("brave_task")
            if task is None:
                return Text("")
            if task.closed:
                return Text(f"done in {_clock(task.elapsed_s())}", style="progress.elapsed")
            eta = task.eta_s()
            left = f" · about {_clock(eta)} left" if eta is not None else ""
            return Text(f"{_clock(task.elapsed_s())}{left}", style="progress.remaining")

    return TimeColumn()


class _Silent:
    """What library code gets when no progress display was given: every call does nothing."""

    def task(self, total=None, description=""):
        return _SilentTask()


class _SilentTask:
    def advance(self, n: int = 1, description: str | None = None) -> None:
        pass

    def update(self, description: str | None = None, total: int | None = None) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


SILENT = _Silent()


def tasks_of(progress) -> "Progress | _Silent":
    """`progress` itself, or the silent stand-in when it is None (the library default)."""
    return SILENT if progress is None else progress


def add_quiet_flag(parser) -> None:
    """The same --quiet on every long command."""
    parser.add_argument("--quiet", action="store_true",
                        help="no progress display (results are still printed)")
