"""Every input check of ccm_opt, in one place: run before any work, raise our own errors.

Each check takes the parameter's name as the user wrote it and returns the value in the form
the code uses (a float, a tuple, an array); a bad value raises
:class:`~ccm_opt.errors.InvalidParameterError` naming the parameter and the value. Python's
convention for a keyword the function does not take is :class:`TypeError`
(:func:`no_unknown_keywords`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from .errors import InvalidParameterError

__all__ = [
    "broadcast_named",
    "check_choice",
    "no_unknown_keywords",
    "positive_array",
    "positive_scalar",
    "real_number",
    "time_weight",
    "unique_grid",
    "vector3",
    "whole_number",
]

_REAL = (int, float, np.integer, np.floating)


def real_number(
    name: str,
    value,
    *,
    positive: bool = False,
    nonneg: bool = False,
    allow_inf: bool = False,
    allow_none: bool = False,
    below: float | None = None,
) -> float | None:
    """``value`` as a float, a real number (not a bool), finite unless ``allow_inf``.

    Parameters
    ----------
    name : str
        The parameter, as the user wrote it.
    value : object
        What was given.
    positive, nonneg : bool, default False
        Require ``value > 0`` or ``value >= 0``.
    allow_inf : bool, default False
        Accept +-inf (NaN never).
    allow_none : bool, default False
        Return None for None.
    below : float, optional
        Require ``value < below``.

    Returns
    -------
    float or None

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and ``value``.

    Examples
    --------
    >>> real_number("dt", 1)
    1.0
    >>> real_number("dt", True)
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: dt=True: must be a real number
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, _REAL):
        raise InvalidParameterError(name, value, "must be a real number")
    x = float(value)
    if np.isnan(x) or (np.isinf(x) and not allow_inf):
        raise InvalidParameterError(name, value, "must be finite (not NaN or inf)")
    if positive and not x > 0:
        raise InvalidParameterError(name, value, "must be positive")
    if nonneg and not x >= 0:
        raise InvalidParameterError(name, value, "must be non-negative")
    if below is not None and not x < below:
        raise InvalidParameterError(name, value, f"must be below {below:g}")
    return x


def whole_number(name: str, value, *, minimum: int = 1, allow_none: bool = False) -> int | None:
    """``value`` as an int of at least ``minimum`` (Python or numpy integers, not bools).

    Examples
    --------
    >>> whole_number("workers", 2)
    2
    >>> whole_number("workers", 2.0)
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: workers=2.0: must be a whole number >= 1
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise InvalidParameterError(name, value, f"must be a whole number >= {minimum}")
    if value < minimum:
        raise InvalidParameterError(name, value, f"must be a whole number >= {minimum}")
    return int(value)


def vector3(name: str, value) -> tuple[float, float, float]:
    """``value`` as a tuple of three finite floats ``(north, east, down)``.

    Examples
    --------
    >>> vector3("start", [0, 0, 10])
    (0.0, 0.0, 10.0)
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "must be three numbers") from None
    if arr.shape != (3,):
        raise InvalidParameterError(name, value, "must be three numbers [north, east, down]")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "must be finite (not NaN or inf)")
    return tuple(float(x) + 0.0 for x in arr)


def positive_array(name: str, value, *, allow_zero: bool = False) -> np.ndarray:
    """``value`` as a float array, finite and positive (or non-negative), else raise.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and the first offending value.

    Examples
    --------
    >>> positive_array("speed", [20, 30]).tolist()
    [20.0, 30.0]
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


def positive_scalar(name: str, value) -> float:
    """A single positive, finite number (a Python or numpy scalar, or a 0-d array).

    Examples
    --------
    >>> positive_scalar("detection_distance", 300)
    300.0
    >>> positive_scalar("detection_distance", [300.0, 400.0])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: detection_distance=[300.0, 400.0]: must be a scalar
    """
    if np.ndim(value) != 0:
        raise InvalidParameterError(name, value, "must be a scalar")
    return float(positive_array(name, value))


def unique_grid(name: str, value) -> np.ndarray:
    """A grid axis: a positive number or a 1-D sequence of distinct positive numbers.

    Examples
    --------
    >>> unique_grid("radii", [100, 120]).tolist()
    [100.0, 120.0]
    >>> unique_grid("radii", [100, 100])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: radii=100.0: appears twice in the grid
    """
    arr = positive_array(name, value)
    if arr.ndim > 1:
        raise InvalidParameterError(name, value, "must be a number or a 1-D sequence")
    arr = np.atleast_1d(arr)
    _, first = np.unique(arr, return_index=True)
    if first.size != arr.size:
        dup = np.delete(arr, first)[0]
        raise InvalidParameterError(name, float(dup), "appears twice in the grid")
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
    """Return ``value`` if it is one of ``choices``, else raise naming the choices.

    Examples
    --------
    >>> check_choice("form", "thesis", ("geometric", "thesis"))
    'thesis'
    """
    choices = list(choices)
    if not isinstance(value, str) or value not in choices:
        raise InvalidParameterError(name, value, f"must be one of {choices}")
    return value


def time_weight(objective: str, value) -> np.ndarray:
    """The price on time of an objective: needed by ``"energy_time"``, refused by the others.

    Parameters
    ----------
    objective : str
        The objective (already checked against the objectives' names).
    value : float, array_like or None
        The ``time_weight`` given [m^2/s^4].

    Returns
    -------
    ndarray
        The weight (non-negative, any shape), or a 0-d zero for the objectives without one.

    Examples
    --------
    >>> float(time_weight("energy_time", 2.0)), float(time_weight("thesis", None))
    (2.0, 0.0)
    """
    if objective == "energy_time":
        if value is None:
            raise InvalidParameterError(
                "time_weight", None, "objective='energy_time' needs a price on time [m^2/s^4]"
            )
        return positive_array("time_weight", value, allow_zero=True)
    if value is not None:
        raise InvalidParameterError(
            "time_weight", value, "applies to objective='energy_time' only"
        )
    return np.zeros(())


def no_unknown_keywords(function: str, given: Mapping, known: Iterable[str]) -> None:
    """Raise :class:`TypeError` for a keyword that ``function`` does not take.

    Examples
    --------
    >>> no_unknown_keywords("simulate", {"dt": 0.1}, ["dt"])
    >>> no_unknown_keywords("simulate", {"tfinal": 1.0}, ["dt", "t_final"])
    Traceback (most recent call last):
    ...
    TypeError: simulate() got an unexpected keyword argument 'tfinal' (it takes dt, t_final)
    """
    known = list(known)
    for key in given:
        if key not in known:
            raise TypeError(
                f"{function}() got an unexpected keyword argument {key!r} "
                f"(it takes {', '.join(known)})"
            )
