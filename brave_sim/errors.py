"""One exception type for bad input: the CLI turns it into one sentence and exit code 2."""


class BraveError(Exception):
    """A user-facing error: its message is one clear sentence, printed without a traceback."""

    exit_code = 2


class InputError(BraveError, ValueError):
    """Bad input found deep in a library call (data too small for a method): one sentence and
    exit 2 at the command line, and still a ValueError for library callers."""


class WindowTooShort(InputError):
    """A decoder window too short for a network's layers."""
