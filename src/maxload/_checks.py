"""Validators shared by every module that takes numbers from a user.

Two channels, one family: the functions raise
:class:`~maxload.errors.InvalidValueError` naming the argument (library
calls); :class:`TableReader` reads a task document's tables and raises
:class:`~maxload.errors.TaskError` naming the dotted TOML field.  Each returns
the value converted (a float or a float array), so every bad number gets the
same kind of one-line message.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from maxload.errors import InvalidValueError, TaskError


def finite_scalar(name: str, value: object, expected: str) -> float:
    """``value`` as a finite float; InvalidValueError naming ``name`` otherwise."""
    if isinstance(value, bool):
        raise InvalidValueError(name, value, expected)
    try:
        val = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise InvalidValueError(name, value, expected) from None
    if not np.isfinite(val):
        raise InvalidValueError(name, value, expected)
    return val


def finite_vector(name: str, value: object, n: int, expected: str) -> np.ndarray:
    """``value`` flattened to a finite float vector of length ``n``."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise InvalidValueError(name, value, expected) from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InvalidValueError(name, arr.tolist(), expected)
    return arr


def float_vector(name: str, value: object, n: int | None = None) -> np.ndarray:
    """``value`` (a number or a sequence) as a finite 1-D float array, of length ``n`` if given."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (n is not None and arr.shape != (n,)):
        shape = f"({n},)" if n is not None else "a vector"
        raise InvalidValueError(name, value, f"shape {shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError(name, value, "finite numbers")
    return arr


def finite_array(name: str, value: object, shape: tuple[int, ...], unit: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape``; the message gives the shape and unit."""
    expected = f"{shape[0]} finite numbers [{unit}]" if len(shape) == 1 else f"shape {shape}"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidValueError(name, value, expected) from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InvalidValueError(name, arr.tolist(), expected)
    return arr


def check_payload(mass: object) -> float:
    """``mass`` as a finite float ≥ 0 [kg]; InvalidValueError naming ``payload`` otherwise."""
    if isinstance(mass, bool):
        raise InvalidValueError("payload", mass, "a finite mass ≥ 0 [kg]")
    try:
        m = float(mass)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise InvalidValueError("payload", mass, "a finite mass ≥ 0 [kg]") from None
    if not math.isfinite(m) or m < 0.0:
        raise InvalidValueError("payload", mass, "a finite mass ≥ 0 [kg]")
    return m


#: Two final times closer than this are the same [s] (one tolerance for the package).
TIME_MATCH = 1e-12


def same_time(a: float, b: float) -> bool:
    """Whether two final times are equal within :data:`TIME_MATCH` [s]."""
    return abs(float(a) - float(b)) <= TIME_MATCH


#: Smallest accuracy e of the payload search [kg]: finer brackets than this are below
#: the solver's own resolution, and the trial payloads are kept to 10 decimals.
ACCURACY_MIN_KG = 1e-6
#: Smallest accuracy of the minimum-time search [s].
ACCURACY_MIN_S = 1e-6


def check_search_steps(
    step: float, accuracy: float, step_name: str, accuracy_name: str, minimum: float
) -> None:
    """Check a bisection's first jump against its accuracy (both > 0).

    Fig. 1 halves the jump until it is below the accuracy, so a first jump
    smaller than the accuracy would stop before any bracket exists.

    Raises
    ------
    InvalidValueError
        ``accuracy`` below ``minimum``, or ``step`` below ``accuracy``.
    """
    if not accuracy >= minimum:
        raise InvalidValueError(accuracy_name, accuracy, f"an accuracy ≥ {minimum:g}")
    if not step >= accuracy:
        raise InvalidValueError(
            step_name, step, f"a first jump ≥ {accuracy_name} = {accuracy:g} (Fig. 1 halves it)"
        )


#: Why R must be diagonal when the torques are bounded (Eq. 32).
DIAGONAL_R_REASON = (
    "with actuator bounds the per-joint clip of Eq. 32 minimises the Hamiltonian only "
    "for diagonal R"
)


def is_diagonal(matrix: np.ndarray) -> bool:
    """Whether a square matrix has exact zeros off its diagonal."""
    return not np.any(matrix != np.diag(np.diag(matrix)))


def diagonal_matrix_required(name: str, matrix: np.ndarray) -> None:
    """Raise InvalidValueError naming ``name`` unless ``matrix`` is diagonal.

    Eq. 32 clips each torque on its own; that is the minimiser of the
    Hamiltonian over the box of bounds only when R is diagonal
    (:data:`DIAGONAL_R_REASON`).
    """
    if not is_diagonal(matrix):
        raise InvalidValueError(name, matrix.tolist(), "a diagonal matrix when torques are bounded")


# ------------------------------------------------------------ TOML tables
def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (huge integers, long strings)."""
    try:
        text = repr(value)
    except ValueError:  # an integer with more digits than repr allows
        return f"an integer of {value.bit_length()} bits"
    return text if len(text) <= limit else text[: limit - 3] + "..."


class TableReader:
    """Typed access to a TOML table; every error is a TaskError naming the dotted field.

    Parameters
    ----------
    table
        The table (a dict).
    prefix
        Its dotted name in the document (``""`` for the top level).
    source
        The file or label the document came from, for messages.
    """

    def __init__(self, table: Any, prefix: str, source: str | None) -> None:
        if not isinstance(table, dict):
            raise TaskError(
                prefix or "task", f"expected a table, got {type(table).__name__}", source
            )
        self.table = table
        self.prefix = prefix
        self.source = source
        self.used: set[str] = set()

    def name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def err(self, key: str, msg: str) -> TaskError:
        return TaskError(self.name(key), msg, self.source)

    def has(self, key: str) -> bool:
        return key in self.table

    def get(self, key: str, default: Any = ..., kind: str = "any") -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.err(key, "missing (required)")
            return default
        return self.table[key]

    def number(
        self,
        key: str,
        default: Any = ...,
        minimum: float | None = None,
        strict: bool = False,
        maximum: float | None = None,
        max_abs: float | None = None,
    ) -> float:
        val = self.get(key, default)
        if val is None:
            return val
        if isinstance(val, bool) or not isinstance(val, int | float):
            raise self.err(key, f"expected a number, got {type(val).__name__} {short_repr(val)}")
        try:
            val = float(val)
        except OverflowError:
            raise self.err(key, f"expected a finite number, got {short_repr(val)}") from None
        if not math.isfinite(val):
            raise self.err(key, f"expected a finite number, got {val}")
        if minimum is not None and (val < minimum or (strict and val == minimum)):
            op = ">" if strict else "≥"
            raise self.err(key, f"expected a number {op} {minimum:g}, got {val:g}")
        if maximum is not None and val > maximum:
            raise self.err(key, f"expected a number ≤ {maximum:g}, got {val:g}")
        if max_abs is not None and abs(val) > max_abs:
            raise self.err(key, f"expected a number of magnitude ≤ {max_abs:g}, got {val:g}")
        return val

    def integer(self, key: str, default: Any = ..., minimum: int = 1) -> int:
        val = self.get(key, default)
        if isinstance(val, bool) or not isinstance(val, int):
            raise self.err(key, f"expected an integer, got {type(val).__name__} {short_repr(val)}")
        if val < minimum:
            raise self.err(key, f"expected an integer ≥ {minimum}, got {short_repr(val)}")
        return int(val)

    def string(self, key: str, default: Any = ...) -> str:
        val = self.get(key, default)
        if val is None:
            return val
        if not isinstance(val, str):
            raise self.err(key, f"expected a string, got {type(val).__name__} {val!r}")
        return val

    def boolean(self, key: str, default: Any = ...) -> bool:
        val = self.get(key, default)
        if not isinstance(val, bool):
            raise self.err(key, f"expected true or false, got {val!r}")
        return val

    def vector(
        self,
        key: str,
        n: int | None = None,
        default: Any = ...,
        minimum: float | None = None,
        strict: bool = False,
        max_abs: float | None = None,
    ) -> np.ndarray | None:
        val = self.get(key, default)
        if val is None:
            return None
        if isinstance(val, int | float) and not isinstance(val, bool) and n is not None:
            val = [val] * n
        if not isinstance(val, list) or not all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in val
        ):
            raise self.err(key, f"expected a list of numbers, got {short_repr(val)}")
        try:
            arr = np.asarray(val, dtype=float)
        except OverflowError:
            raise self.err(key, f"expected finite numbers, got {short_repr(val)}") from None
        if n is not None and arr.size != n:
            raise self.err(key, f"expected {n} numbers, got {arr.size}")
        if not np.all(np.isfinite(arr)):
            raise self.err(key, "expected finite numbers")
        if minimum is not None and (np.any(arr < minimum) or (strict and np.any(arr == minimum))):
            op = ">" if strict else "≥"
            raise self.err(key, f"expected numbers {op} {minimum:g}, got {short_repr(val)}")
        if max_abs is not None and np.any(np.abs(arr) > max_abs):
            raise self.err(
                key, f"expected numbers of magnitude ≤ {max_abs:g}, got {short_repr(arr.tolist())}"
            )
        return arr

    def matrix(
        self, key: str, n: int, default: Any = ..., max_abs: float | None = None
    ) -> np.ndarray:
        """A weight: a number (times identity), n diagonal entries or an n×n matrix."""
        val = self.get(key, default)
        if isinstance(val, int | float) and not isinstance(val, bool):
            try:
                arr = np.eye(n) * float(val)
            except OverflowError:
                raise self.err(key, f"expected a finite number, got {short_repr(val)}") from None
        elif isinstance(val, list) and val and all(isinstance(r, list) for r in val):
            if any(isinstance(x, bool) for r in val for x in r):
                raise self.err(key, "expected a matrix of numbers")
            try:
                arr = np.asarray(val, dtype=float)
            except (TypeError, ValueError, OverflowError):
                raise self.err(key, "expected a matrix of (finite) numbers") from None
            if arr.shape != (n, n):
                raise self.err(key, f"expected an {n}×{n} matrix, got shape {arr.shape}")
        else:
            arr = np.diag(self.vector(key, n, default))
        if not np.all(np.isfinite(arr)):
            raise self.err(key, "expected finite numbers")
        if max_abs is not None and np.any(np.abs(arr) > max_abs):
            raise self.err(key, f"expected entries of magnitude ≤ {max_abs:g}")
        if not np.allclose(arr, arr.T):
            raise self.err(key, "expected a symmetric matrix")
        return arr

    def table_of(self, key: str, required: bool = False) -> TableReader | None:
        val = self.get(key, ... if required else None)
        if val is None:
            return None
        return TableReader(val, self.name(key), self.source)

    def check_unknown(self, allowed: set[str]) -> None:
        extra = sorted(set(self.table) - allowed)
        if extra:
            raise self.err(extra[0], f"unknown field; expected one of {sorted(allowed)}")


def printable_string(reader: TableReader, key: str, default: str, limit: int) -> str:
    """A one-line string without control characters (no terminal escapes, no newlines)."""
    text = reader.string(key, default)
    if key == "name" and not text.strip():
        raise reader.err(key, "expected a non-empty name")
    if len(text) > limit:
        raise reader.err(key, f"expected at most {limit} characters, got {len(text)}")
    if not text.isprintable():
        bad = next(c for c in text if not c.isprintable())
        raise reader.err(
            key, f"expected printable text on one line, got the control character {bad!r}"
        )
    return text


__all__ = [
    "ACCURACY_MIN_KG",
    "ACCURACY_MIN_S",
    "DIAGONAL_R_REASON",
    "TIME_MATCH",
    "TableReader",
    "check_payload",
    "check_search_steps",
    "diagonal_matrix_required",
    "finite_array",
    "finite_scalar",
    "finite_vector",
    "float_vector",
    "is_diagonal",
    "printable_string",
    "same_time",
    "short_repr",
]
