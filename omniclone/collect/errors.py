"""Errors of recording setups that the user fixes, and how LeRobot's CLIs show them: one line, no traceback.

`lerobot-record` builds the robot and the teleoperator, then creates the dataset, then connects;
an exception anywhere in that reaches the interpreter as a traceback of LeRobot's and draccus's
frames (draccus wraps a config's `ValueError` in its own `ParsingError`). `install_excepthook()`
(run when `omniclone.collect` is imported, which is how LeRobot's CLIs load the plugin) prints an
uncaught exception whose chain holds a `RecordingError` as `<program>: error: <message>` instead;
every other exception keeps the normal traceback. Python callers get the exception as usual.
"""

from __future__ import annotations

import os
import sys

from omniclone.runtime.backend import BackendError


class RecordingError(RuntimeError):
    """A setting, file, socket, device or robot the user must fix; its message says what and how."""


class RecordingConfigError(RecordingError, ValueError):
    """A `--robot.*` / `--teleop.*` value that is not valid (a ValueError, as draccus expects)."""


def recording_error_in(exc: BaseException | None) -> RecordingError | BackendError | None:
    """The first `RecordingError` (or robot back-end `BackendError`) in the chain of `exc` (its causes and contexts), if any."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, (RecordingError, BackendError)):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def install_excepthook() -> None:
    """Show uncaught `RecordingError`s as one line (idempotent; other exceptions are untouched)."""
    previous = sys.excepthook
    if getattr(previous, "_omniclone", False):
        return

    def hook(kind, value, tb):
        ours = recording_error_in(value)
        if ours is None:
            return previous(kind, value, tb)
        print(f"{os.path.basename(sys.argv[0]) or 'python'}: error: {ours}", file=sys.stderr, flush=True)

    hook._omniclone = True
    sys.excepthook = hook
