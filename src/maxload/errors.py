"""Exceptions of maxload.

Two error channels (see DESIGN.md): bad input raises a subclass of
:class:`MaxloadError` early, naming the field and what was expected; a
numerical failure (a boundary-value problem that does not converge) is a
*status* on a result object, never an exception.
"""

from __future__ import annotations

from collections.abc import Iterable


class MaxloadError(Exception):
    """Base class of every error maxload raises on purpose."""


class RobotFileError(MaxloadError, ValueError):
    """A robot description file is missing, unreadable, malformed or unsafe."""


class UnknownNameError(MaxloadError, ValueError):
    """A joint, frame, robot or task name that does not exist.

    Parameters
    ----------
    kind
        What was looked up (``"frame"``, ``"joint"``, ``"robot"``, ...).
    name
        The name asked for.
    known
        The names that exist; they are listed in the message.
    """

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        shown = ", ".join(repr(k) for k in self.known[:40])
        more = "" if len(self.known) <= 40 else f", ... ({len(self.known)} in all)"
        super().__init__(f"unknown {kind} {name!r}; known {kind}s: {shown}{more}")


class InvalidValueError(MaxloadError, ValueError):
    """A numeric argument outside its admissible set (negative mass, NaN, bad shape)."""

    def __init__(self, field: str, value: object, expected: str) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field}: expected {expected}, got {value!r}")


class TaskError(MaxloadError, ValueError):
    """A task description (TOML) with a missing, mistyped or inconsistent field."""

    def __init__(self, field: str, message: str, source: str | None = None) -> None:
        self.field = field
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field}: {message}")


class SingularConfigurationError(MaxloadError, ArithmeticError):
    """The augmented Jacobian (Eq. 4) is singular at the named configuration."""


class ResultFileError(MaxloadError, ValueError):
    """A path that should hold a maxload result directory does not."""


class MissingDependencyError(MaxloadError, ImportError):
    """An optional dependency is not installed; the message names the extra that installs it.

    Parameters
    ----------
    feature
        What needs it (``"--dask"``).
    module
        The module that failed to import.
    extra
        The extra of maxload that installs it (``"dask"``).
    """

    def __init__(self, feature: str, module: str, extra: str) -> None:
        self.feature = feature
        self.module = module
        self.extra = extra
        super().__init__(
            f"{feature} needs the optional dependency {module!r}: "
            f"install the extra with pip install 'maxload[{extra}]'"
        )


__all__ = [
    "InvalidValueError",
    "MaxloadError",
    "MissingDependencyError",
    "ResultFileError",
    "RobotFileError",
    "SingularConfigurationError",
    "TaskError",
    "UnknownNameError",
]
