"""Validators shared by every module that takes numbers from a user.

Each returns the value converted (a float or a float array) or raises
:class:`~maxload.errors.InvalidValueError` naming the field and what was
expected, so every bad number gets the same kind of one-line message.
"""

from __future__ import annotations

import numpy as np

from maxload.errors import InvalidValueError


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


def diagonal_matrix_required(name: str, matrix: np.ndarray) -> None:
    """Raise unless ``matrix`` is diagonal.

    Eq. 32 clips each torque on its own; that is the minimiser of the
    Hamiltonian over the box of bounds only when R is diagonal.
    """
    if np.any(matrix != np.diag(np.diag(matrix))):
        raise InvalidValueError(name, matrix.tolist(), "a diagonal matrix when torques are bounded")


__all__ = ["diagonal_matrix_required", "finite_array", "finite_scalar", "finite_vector"]
