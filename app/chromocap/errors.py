"""The exceptions whose messages users see.

Every error that bad input can cause is one of these; the command line and the
GUI catch `ChromocapError` and show its message, which names the file and the
problem in one line.
"""

from __future__ import annotations

from pathlib import Path


class ChromocapError(Exception):
    """An error caused by the user's input, with a one-line message.

    Parameters
    ----------
    message : what is wrong, in words a user understands.
    path : the file or folder the problem is in, if any; it is named first.
    """

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = Path(path) if path is not None else None
        self.problem = message
        super().__init__(f"{self.path}: {message}" if self.path is not None else message)

    def __reduce__(self) -> tuple:
        # Rebuild from (message, path), so errors cross process boundaries intact.
        return (type(self), (self.problem, self.path))


class SessionError(ChromocapError):
    """session.toml is missing, malformed or inconsistent."""


class CalibrationError(ChromocapError):
    """calibration.toml is missing, malformed or lacks a camera."""


class VideoError(ChromocapError):
    """A video file is missing, unreadable or has the wrong size."""


class FormatError(ChromocapError):
    """A motion file (CSM, joints.csv, ...) cannot be read."""


class OutputError(ChromocapError):
    """An output file or folder cannot be written."""


class UsageError(ChromocapError):
    """A command-line option or a setting has a value that cannot work."""
