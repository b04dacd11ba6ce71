"""The exception hierarchy of camtip.

Every error that camtip raises on purpose derives from :class:`CamtipError`; the command
line maps it to a one-line message and exit status 2 (bad input) or 1 (anything else).
"""

from __future__ import annotations


class CamtipError(Exception):
    """Root of every error camtip raises on purpose."""

    exit_status = 1


class InputError(CamtipError, ValueError):
    """Bad usage or bad input: names the file, the line, what was expected and found.

    Parameters
    ----------
    message : str
        What is wrong, in words a user can act on.
    path : str or None
        The offending file.
    line : int or None
        1-based line number in ``path``, where there is one.
    expected, found : str or None
        What the reader expected and what it found.
    """

    exit_status = 2

    def __init__(
        self,
        message: str,
        *,
        path: str | None = None,
        line: int | None = None,
        expected: str | None = None,
        found: str | None = None,
    ) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.expected = expected
        self.found = found
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path + (f", line {self.line}" if self.line is not None else "") + ": "
        text = where + self.message
        if self.expected is not None:
            text += f"; expected {self.expected}"
        if self.found is not None:
            text += f", found {self.found}"
        return text


class MeasurementError(InputError):
    """A measurement file (the widget's CSV) cannot be read."""


class SetupError(InputError):
    """A setup YAML file is missing, malformed or inconsistent."""


class RobotModelError(InputError):
    """A URDF/SRDF robot model does not provide what the setup asks for."""


class OutputError(InputError):
    """An output (file or folder) cannot be written: names the path and the system's reason."""


class EstimationError(CamtipError):
    """The estimation cannot produce an answer (for example no measurement left)."""

    exit_status = 2


class ResultFileError(InputError):
    """A result JSON (written by ``camtip solve --json``) is missing, malformed or inconsistent."""


class RecordingError(InputError):
    """A recording (a ROS 1 or ROS 2 bag) cannot be read or does not hold what was asked for."""


class MissingDependencyError(CamtipError):
    """An optional dependency is not installed; the message says which extra installs it."""

    exit_status = 2


class NotDeterminedError(CamtipError):
    """The data do not determine the answer: nothing may be written into the robot model (exit 3)."""

    exit_status = 3
