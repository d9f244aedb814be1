"""Input checks shared by the public functions: run before any work, raise our own errors."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .errors import InvalidParameterError

__all__ = ["broadcast_named", "check_choice", "positive_array"]


def positive_array(name: str, value, *, allow_zero: bool = False) -> np.ndarray:
    """``value`` as a float array, finite and positive (or non-negative), else raise.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and the first offending value.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            name, value, "must be a number or an array of numbers"
        ) from None
    if arr.size == 0:
        raise InvalidParameterError(name, value, "must not be empty")
    bad = ~np.isfinite(arr)
    if bad.any():
        raise InvalidParameterError(
            name, arr[bad].flat[0].item(), "must be finite (not NaN or inf)"
        )
    bad = arr < 0 if allow_zero else arr <= 0
    if bad.any():
        what = "non-negative" if allow_zero else "positive"
        raise InvalidParameterError(name, arr[bad].flat[0].item(), f"must be {what}")
    return arr


def broadcast_named(**arrays: np.ndarray) -> list[np.ndarray]:
    """Broadcast arrays against each other; on mismatch name every shape in the error."""
    try:
        return list(np.broadcast_arrays(*arrays.values()))
    except ValueError:
        shapes = {k: np.shape(v) for k, v in arrays.items()}
        raise InvalidParameterError(
            "shapes", shapes, "these array shapes do not broadcast together"
        ) from None


def check_choice(name: str, value, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming the choices."""
    choices = list(choices)
    if not isinstance(value, str) or value not in choices:
        raise InvalidParameterError(name, value, f"must be one of {choices}")
    return value
