"""Every input check of ccm_opt, in one place: run before any work, raise our own errors.

Each check takes the parameter's name as the user wrote it and returns the value in the form
the code uses (a float, a tuple, an array); a bad value raises
:class:`~ccm_opt.errors.InvalidParameterError` naming the parameter and the value. Python's
convention for a keyword the function does not take is :class:`TypeError`
(:func:`no_unknown_keywords`).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from .errors import InvalidParameterError

__all__ = [
    "broadcast_named",
    "check_choice",
    "check_flag",
    "check_given",
    "check_hashable",
    "check_instance",
    "check_known_fields",
    "check_length",
    "check_output_folder",
    "check_output_path",
    "check_position",
    "check_radius_solution",
    "check_required_fields",
    "check_scalars",
    "check_speed",
    "check_zone",
    "implements",
    "in_range",
    "no_unknown_keywords",
    "path_value",
    "positive_array",
    "positive_scalar",
    "real_array",
    "real_number",
    "time_weight",
    "unique_grid",
    "vector3",
    "vector_norm",
    "whole_number",
    "within_interval",
    "within_limits",
    "writable_folder",
]

_REAL = (int, float, np.integer, np.floating)


def real_array(name: str, value, what: str = "a number or an array of numbers") -> np.ndarray:
    """``value`` as a float array if it holds real numbers only: not strings, bools or None.

    NumPy would turn ``"75"`` and ``True`` into floats; a research tool must not, so the
    dtype NumPy infers *before* any conversion decides (integers and floats pass). Values are
    not checked for finiteness here (see :func:`positive_array`).

    Examples
    --------
    >>> real_array("speed", [20, 30.5]).tolist()
    [20.0, 30.5]
    >>> real_array("speed", "75")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: speed='75': must be a number or an array of numbers
    """
    if value is None:
        raise InvalidParameterError(name, value, f"must be {what}, not None")
    if isinstance(value, np.ndarray):
        raw = value
    else:  # a Python sequence may hide a bool (NumPy makes [True, 0] an int array): look
        try:
            raw = np.asarray(value, dtype=object)
        except (TypeError, ValueError):  # ragged nesting
            raise InvalidParameterError(name, value, f"must be {what}") from None
    if raw.dtype.kind == "O":  # accept it only if every element is a real number
        if not all(isinstance(x, _REAL) and not isinstance(x, bool | np.bool_) for x in raw.flat):
            raise InvalidParameterError(name, value, f"must be {what}")
    elif raw.dtype.kind not in "iuf":
        raise InvalidParameterError(name, value, f"must be {what}")
    return raw.astype(float)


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
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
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
    arr = real_array(name, value, "three numbers [north, east, down]")
    if arr.shape != (3,):
        raise InvalidParameterError(name, value, "must be three numbers [north, east, down]")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "must be finite (not NaN or inf)")
    return tuple(float(x) + 0.0 for x in arr)


def vector_norm(value) -> float:
    """The Euclidean norm of a finite vector, scaled so that it neither overflows nor underflows.

    ``numpy.linalg.norm`` squares the components: ``[1e200, 0, 0]`` gives inf and
    ``[1e-200, 0, 0]`` gives 0. Divided first by its largest absolute component ``m`` the
    vector has components in [-1, 1], whose norm is computed exactly enough, and
    ``m * |x / m|`` is the norm whenever it is a finite float. Every check of a vector's
    length (a speed, a direction that must not be zero) measures it with this.

    Parameters
    ----------
    value : array_like
        The components (finite; checked before, e.g. by :func:`vector3`).

    Returns
    -------
    float
        ``|value|``: 0.0 only for the zero vector.

    Examples
    --------
    >>> vector_norm([3.0, 4.0, 0.0])
    5.0
    >>> vector_norm([1e-200, 0.0, 0.0]), vector_norm([1e200, 0.0, 0.0])
    (1e-200, 1e+200)
    """
    arr = np.asarray(value, dtype=float).ravel()
    largest = float(np.max(np.abs(arr))) if arr.size else 0.0
    if largest == 0.0:
        return 0.0
    return largest * float(np.linalg.norm(arr / largest))


def within_limits(
    name: str,
    value,
    limits: tuple[float, float],
    *,
    magnitude=None,
    allow_zero: bool = False,
    what: str = "",
    source: str = "",
) -> None:
    """Raise unless every magnitude of ``value`` lies within ``limits`` (zero if allowed).

    The range of numbers a computation can take without an intermediate overflowing or
    underflowing (such as :data:`ccm_opt.optimize.radius.INPUT_RANGE`, 1e-50 to 1e50 in SI
    units) is checked with this, before any work.

    Parameters
    ----------
    name : str
        The parameter, as the user wrote it.
    value : object
        What was given (finite, already checked), shown in the error.
    limits : tuple of float
        ``(smallest, largest)`` magnitude allowed; a smallest of 0 bounds only from above.
    magnitude : float or array_like, optional
        The magnitudes to check (a speed for a velocity); default ``abs(value)``, elementwise.
    allow_zero : bool, default False
        Accept a magnitude of exactly 0 below ``smallest``.
    what : str, optional
        What the magnitude is, for the message (``"its speed 1e+60"``); default the value.
    source : str, optional
        Where the limits are documented (``"INPUT_RANGE"``), named in the message.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and ``value``, with the limits.

    Examples
    --------
    >>> within_limits("dd", 300.0, (1e-50, 1e50))
    >>> within_limits("dd", 1e300, (1e-50, 1e50))
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: dd=1e+300: must lie between 1e-50 and 1e+50 (SI units)
    """
    lo, hi = limits
    given = value if magnitude is None else magnitude
    # plain floats for the common cases (a number, three of them): a scenario is checked on
    # every replace(), and numpy's overhead on three numbers is most of the check's time
    if isinstance(given, _REAL):
        mags = (given,)
    elif isinstance(given, tuple | list) and all(isinstance(x, _REAL) for x in given):
        mags = given
    else:
        mags = np.asarray(given, dtype=float).ravel().tolist()
    bad = False
    for x in mags:
        x = abs(x)
        if x > hi or (x < lo and not (x == 0.0 and allow_zero)):
            bad = True
            break
    if bad:
        bound = f"between {lo:g} and {hi:g}" if lo > 0 else f"at most {hi:g}"
        subject = f"{what} must" if what else "must"
        units = f"({source}, SI units)" if source else "(SI units)"
        raise InvalidParameterError(name, value, f"{subject} lie {bound} {units}")


def in_range(
    name: str, value, limits: tuple[float, float], *, allow_zero: bool = False, source: str = ""
) -> np.ndarray:
    """``value`` (already finite and positive, or non-negative) within ``limits``, elementwise.

    Unlike :func:`within_limits`, the error shows the first element outside, not the array.

    Parameters
    ----------
    name : str
        The parameter, as the user wrote it.
    value : array_like
        The magnitudes to check.
    limits : tuple of float
        ``(smallest, largest)`` allowed.
    allow_zero : bool, default False
        Accept exactly 0 below ``smallest``.
    source : str, optional
        Where the limits are documented (``"INPUT_RANGE"``), named in the message.

    Returns
    -------
    ndarray
        ``value`` as an array.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and the first value outside.

    Examples
    --------
    >>> in_range("speed", [1.0, 1e60], (1e-50, 1e50), source="INPUT_RANGE")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: speed=1e+60: must lie between 1e-50 and 1e+50 \
(INPUT_RANGE, SI units)
    """
    arr = np.asarray(value)
    lo, hi = limits
    bad = (arr > hi) | ((arr < lo) & ~((arr == 0) & allow_zero))
    if np.any(bad):
        units = f"({source}, SI units)" if source else "(SI units)"
        raise InvalidParameterError(
            name, arr[bad].flat[0].item(), f"must lie between {lo:g} and {hi:g} {units}"
        )
    return arr


def check_length(name: str, value, limits: tuple[float, float], *, source: str = "") -> float:
    """A positive, finite length (a radius, a detection distance) within ``limits``.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and ``value``: not a real number, not finite, not positive, or outside
        ``limits`` (:func:`within_limits`).

    Examples
    --------
    >>> check_length("detection_distance", 300, (1e-50, 1e50))
    300.0
    """
    length = real_number(name, value, positive=True)
    within_limits(name, length, limits, source=source)
    return length


def check_position(name: str, value, largest: float, *, source: str = "") -> tuple:
    """A NED position: three finite numbers (:func:`vector3`), none larger than ``largest``.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and ``value``.

    Examples
    --------
    >>> check_position("start", [0, 0, 10], 1e50)
    (0.0, 0.0, 10.0)
    """
    point = vector3(name, value)
    within_limits(name, point, (0.0, largest), source=source)
    return point


def check_speed(
    name: str,
    value,
    vector,
    limits: tuple[float, float],
    vehicle_limits: tuple[float, float] = (0.0, np.inf),
    *,
    source: str = "",
) -> float:
    """The speed of a velocity: not zero, within ``limits`` and within the vehicle's limits.

    Parameters
    ----------
    name : str
        The parameter, as the user wrote it.
    value : object
        The velocity as given (shown in the error).
    vector : tuple of float
        The velocity, checked by :func:`vector3`.
    limits : tuple of float
        The speeds a computation takes (:func:`within_limits`).
    vehicle_limits : tuple of float, default (0, inf)
        ``(speed_min, speed_max)`` of the vehicle that flies it [m/s].
    source : str, optional
        Where ``limits`` are documented, named in the message.

    Returns
    -------
    float
        ``|vector|`` (:func:`vector_norm`).

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and ``value``.

    Examples
    --------
    >>> check_speed("velocity", [3, 4, 0], (3.0, 4.0, 0.0), (1e-50, 1e50))
    5.0
    """
    speed = vector_norm(vector)  # scaled: [1e-200, 0, 0] is not zero, [1e200, 0, 0] not inf
    if speed == 0.0:
        raise InvalidParameterError(name, value, "must not be zero")
    within_limits(name, value, limits, magnitude=speed, what=f"its speed {speed:g}", source=source)
    lo, hi = vehicle_limits
    if not lo <= speed <= hi:
        raise InvalidParameterError(
            name, value, f"speed {speed:g} m/s is outside the vehicle's limits [{lo:g}, {hi:g}]"
        )
    return speed


def check_zone(r_sphere: float, dd: float, start, center, radius: float, name: str) -> None:
    """The avoidance zone between the obstacle and the detection distance, the start outside.

    Parameters
    ----------
    r_sphere, dd : float
        The zone's radius and the detection distance [m].
    start, center : array_like (3,)
        The start and the obstacle's position at ``t = 0`` [m].
    radius : float
        The obstacle's radius [m].
    name : str
        The obstacle as the message names it (``"obstacle"``, ``"obstacles[2]"``).

    Raises
    ------
    InvalidParameterError
        Naming ``r_sphere`` (not above the obstacle's radius), ``detection_distance`` (not
        above ``r_sphere``) or ``start`` (inside the zone).

    Examples
    --------
    >>> check_zone(50.0, 75.0, (0, 0, 0), (150, 150, 0), 0.0, "obstacle")
    """
    if r_sphere <= radius:
        raise InvalidParameterError("r_sphere", r_sphere, f"must exceed {name}.radius={radius:g}")
    if dd <= r_sphere:
        raise InvalidParameterError("detection_distance", dd, f"must exceed r_sphere={r_sphere:g}")
    gap = float(np.linalg.norm(np.subtract(start, center)))
    if gap <= r_sphere:
        where = "" if name == "obstacle" else f" of {name}"
        raise InvalidParameterError(
            "start", start, f"lies inside the avoidance zone{where} (distance {gap:g} m)"
        )


def check_radius_solution(solution, r_sphere: float, case: Mapping[str, float]) -> None:
    """A radius solution flies only the case it was sized for, and only if it is feasible.

    Parameters
    ----------
    solution : object
        The solution (a :class:`~ccm_opt.optimize.results.RadiusSolution`).
    r_sphere : float
        The radius to be flown [m].
    case : mapping of str to float
        ``speed``, ``detection_distance``, ``obstacle_radius``, ``lead`` of the case flown;
        each must equal the solution's own (to 1e-12).

    Raises
    ------
    InvalidParameterError
        Naming ``r_sphere`` (an infeasible solution, another radius) or ``radius_solution``
        (another case).
    """
    if not getattr(solution, "feasible", False):
        status = ": ".join(filter(None, (getattr(solution, k, "") for k in ("status", "detail"))))
        raise InvalidParameterError(
            "r_sphere", solution.r_sphere, f"the radius solution is infeasible: {status}"
        )
    if not math.isclose(r_sphere, solution.r_sphere, rel_tol=1e-12):
        raise InvalidParameterError(
            "r_sphere",
            r_sphere,
            f"differs from radius_solution.r_sphere={solution.r_sphere!r}; "
            "pass radius_solution=None to fly another radius",
        )
    for key, value in case.items():
        sized = getattr(solution, key, value)
        if not math.isclose(sized, value, rel_tol=1e-12, abs_tol=1e-12):
            raise InvalidParameterError(
                "radius_solution",
                f"{key}={sized!r}",
                f"was sized for another case (this scenario has {key}={value!r}); pass "
                'r_sphere="optimal" to size it again, or radius_solution=None',
            )


def check_instance(name: str, value, kind: type | tuple[type, ...], what: str):
    """Return ``value`` if it is an instance of ``kind``, else raise ``must be {what}``.

    Examples
    --------
    >>> check_instance("name", "t1", str, "a string")
    't1'
    >>> check_instance("name", 1, str, "a string")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: name=1: must be a string
    """
    if not isinstance(value, kind):
        raise InvalidParameterError(name, value, f"must be {what}")
    return value


def check_flag(name: str, value, *, numpy: bool = True, allow_none: bool = False):
    """Return ``value`` if it is True or False (a numpy bool too, unless ``numpy=False``).

    Examples
    --------
    >>> check_flag("progress", True)
    True
    >>> check_flag("progress", 1)
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: progress=1: must be True or False
    """
    kinds = (bool, np.bool_) if numpy else bool
    if not (isinstance(value, kinds) or (allow_none and value is None)):
        raise InvalidParameterError(name, value, "must be True or False")
    return value


def check_given(name: str, value, reason: str = "missing field"):
    """Return ``value`` unless it is None (a field that must be given).

    Examples
    --------
    >>> check_given("r_sphere", None, "missing scenario field")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: r_sphere=None: missing scenario field
    """
    if value is None:
        raise InvalidParameterError(name, None, reason)
    return value


def check_hashable(name: str, value) -> None:
    """Raise unless ``value`` hashes (the models that caches are keyed by).

    Examples
    --------
    >>> check_hashable("motion", [1, 2])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: motion=[1, 2]: must be hashable (a frozen dataclass)
    """
    try:
        hash(value)
    except TypeError:
        raise InvalidParameterError(name, value, "must be hashable (a frozen dataclass)") from None


def check_known_fields(prefix: str, table: Mapping, known: Iterable[str]) -> None:
    """Raise for a key of ``table`` not in ``known``, naming ``prefix.key`` (first in order).

    Examples
    --------
    >>> check_known_fields("vehicle", {"a_max": 1.0, "mass": 2.0}, ["a_max"])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: vehicle.mass=2.0: unknown field
    """
    unknown = set(table) - set(known)
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidParameterError(f"{prefix}.{key}", table[key], "unknown field")


def check_required_fields(
    prefix: str, table: Mapping, required: Iterable[str], reason: str = "missing field"
) -> None:
    """Raise for the first of ``required`` missing from ``table``, naming ``prefix.key``.

    Examples
    --------
    >>> check_required_fields("track", {"times": [0.0]}, ["times", "waypoints"])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: track.waypoints=None: missing field
    """
    for key in required:
        if key not in table:
            raise InvalidParameterError(f"{prefix}.{key}" if prefix else key, None, reason)


def check_scalars(values: Mapping[str, object], batch: str) -> None:
    """Raise for a value of ``values`` (None skipped) that is an array, pointing to ``batch``.

    Examples
    --------
    >>> check_scalars({"speed": [70.0, 75.0]}, "optimize_radius_batch")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: speed=[70.0, 75.0]: must be a scalar; use \
optimize_radius_batch
    """
    for name, value in values.items():
        if value is not None and np.ndim(value) != 0:
            raise InvalidParameterError(name, value, f"must be a scalar; use {batch}")


def positive_array(
    name: str, value, *, allow_zero: bool = False, allow_inf: bool = False
) -> np.ndarray:
    """``value`` as a float array, finite and positive (or non-negative), else raise.

    With ``allow_inf``, +inf passes (a look-ahead time without end); NaN never does.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and the first offending value.

    Examples
    --------
    >>> positive_array("speed", [20, 30]).tolist()
    [20.0, 30.0]
    >>> positive_array("lookahead_time", float("inf"), allow_inf=True).tolist()
    inf
    """
    arr = real_array(name, value, "a number or an array of numbers")
    if arr.size == 0:
        raise InvalidParameterError(name, value, "must not be empty")
    bad = np.isnan(arr) | (np.isinf(arr) & ((arr < 0) | (not allow_inf)))
    if bad.any():
        raise InvalidParameterError(
            name, arr[bad].flat[0].item(), "must be finite (not NaN or inf)"
        )
    bad = arr < 0 if allow_zero else arr <= 0
    if bad.any():
        what = "non-negative" if allow_zero else "positive"
        raise InvalidParameterError(name, arr[bad].flat[0].item(), f"must be {what}")
    return arr


def within_interval(
    name: str, value, limits: tuple[float, float], *, unit: str = "SI units"
) -> np.ndarray:
    """``value`` as a float array, finite and within ``limits`` (both ends included).

    For a quantity with a natural range rather than a sign: a latitude within +-90 degrees,
    a longitude within +-180 degrees, an altitude the formulas hold at.

    Parameters
    ----------
    name : str
        The parameter, as the user wrote it.
    value : array_like
        The numbers.
    limits : tuple of float
        ``(lowest, highest)`` allowed.
    unit : str, default "SI units"
        The unit of ``limits``, named in the message (``"degrees"``).

    Returns
    -------
    ndarray
        ``value`` as a float array.

    Raises
    ------
    InvalidParameterError
        Naming ``name`` and the first value outside (or not finite).

    Examples
    --------
    >>> within_interval("latitude_deg", [45.0, 91.0], (-90.0, 90.0), unit="degrees")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: latitude_deg=91.0: must lie between -90 and 90 degrees
    """
    arr = real_array(name, value)
    bad = ~np.isfinite(arr)
    if bad.any():
        raise InvalidParameterError(
            name, arr[bad].flat[0].item(), "must be finite (not NaN or inf)"
        )
    lo, hi = limits
    bad = (arr < lo) | (arr > hi)
    if bad.any():
        raise InvalidParameterError(
            name, arr[bad].flat[0].item(), f"must lie between {lo:g} and {hi:g} {unit}"
        )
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
        # scalars broadcast with anything: the conflict is among the arrays, named in full
        shapes = {k: np.shape(v) for k, v in arrays.items() if np.ndim(v)}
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


def path_value(name: str, value, what: str = "file") -> Path:
    """``value`` as a :class:`~pathlib.Path`, if it is a non-empty str or os.PathLike.

    Examples
    --------
    >>> path_value("store", 5, "folder")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: store=5: must be a folder path (str or os.PathLike)
    """
    if not isinstance(value, str | os.PathLike) or not str(value):
        raise InvalidParameterError(name, value, f"must be a {what} path (str or os.PathLike)")
    return Path(value)


def writable_folder(name: str, value, folder: Path) -> None:
    """Raise naming ``name`` and ``value`` unless a file can be made in ``folder``.

    A real write, the only test that holds for every user (root included) and file system.
    """
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        raise InvalidParameterError(
            name, str(value), f"cannot be written: {err.strerror} in {str(folder)!r}"
        ) from None


def check_output_path(name: str, path, suffixes: Iterable[str]) -> Path:
    """An output file that can be written, with a suffix the writer knows: checked before work.

    Parameters
    ----------
    name : str
        The parameter (or command-line flag), as the user wrote it.
    path : str or os.PathLike
        The file to write.
    suffixes : iterable of str
        The suffixes the writer supports, with their dot (``".csv"``); compared ignoring case.

    Returns
    -------
    Path

    Raises
    ------
    InvalidParameterError
        For a value that is not a path, an unsupported suffix (the message lists the supported
        ones), a folder that does not exist or cannot be written, or a path that is a folder.

    Examples
    --------
    >>> check_output_path("--csv", "out.csv", [".csv"]).name
    'out.csv'
    >>> check_output_path("--output", "out.xlsx", [".csv", ".parquet"])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: --output='out.xlsx': must end in .csv or .parquet
    """
    path = path_value(name, path)
    known = [s.lower() for s in suffixes]
    if path.suffix.lower() not in known:
        shown = ", ".join(known[:-1]) + f" or {known[-1]}" if len(known) > 1 else known[0]
        raise InvalidParameterError(name, str(path), f"must end in {shown}")
    if path.is_dir():
        raise InvalidParameterError(name, str(path), "is a folder, not a file")
    folder = path.parent
    if not folder.is_dir():
        raise InvalidParameterError(name, str(path), f"its folder {str(folder)!r} does not exist")
    writable_folder(name, path, folder)
    try:
        if path.exists():
            with open(path, "ab"):
                pass
    except OSError as err:
        raise InvalidParameterError(
            name, str(path), f"cannot be written: {err.strerror}"
        ) from None
    return path


def check_output_folder(name: str, path) -> Path:
    """An output folder, created if needed, that can be written: checked before work.

    Parameters
    ----------
    name : str
        The parameter (or command-line flag), as the user wrote it.
    path : str or os.PathLike
        The folder.

    Returns
    -------
    Path

    Raises
    ------
    InvalidParameterError
        For a value that is not a path, a file in the way, or a folder that cannot be created
        or written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> check_output_folder("out", pathlib.Path(tempfile.mkdtemp()) / "figs").is_dir()
    True
    """
    folder = path_value(name, path, "folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InvalidParameterError(
            name, str(path), f"cannot be written: {err.strerror}"
        ) from None
    writable_folder(name, path, folder)
    return folder


_PROTOCOL_TYPES: dict[tuple[type, type], bool] = {}  # (type, protocol): every member on the type


def implements(obj, protocol: type) -> bool:
    """``isinstance(obj, protocol)`` for a ``runtime_checkable`` Protocol, remembered per type.

    The check of such a Protocol looks up every member on the object, some tens of
    microseconds, and the replay's models are checked each time a scenario or a law is made.
    When the object's type itself carries every member (methods, properties, class
    attributes) each of its instances satisfies the Protocol, and the answer is kept for the
    type; otherwise (a member set per instance) the object is checked itself, each time.

    Parameters
    ----------
    obj : object
        The value to check.
    protocol : type
        A ``typing.Protocol`` decorated with ``typing.runtime_checkable``.

    Returns
    -------
    bool
        Whether ``obj`` has every member of ``protocol``.

    Examples
    --------
    >>> from ccm_opt._validation import implements
    >>> from ccm_opt.sim.sensors import PerfectSensor, SensorModel
    >>> implements(PerfectSensor(), SensorModel), implements(object(), SensorModel)
    (True, False)
    """
    key = (type(obj), protocol)
    if _PROTOCOL_TYPES.get(key):
        return True
    found = isinstance(obj, protocol)
    if found and all(hasattr(type(obj), name) for name in _members(protocol)):
        _PROTOCOL_TYPES[key] = True
    return found


def _members(protocol: type) -> set[str]:
    """The names a Protocol declares: its methods, properties and annotated attributes."""
    names: set[str] = set()
    for base in protocol.__mro__:
        if base is object or base.__name__ in ("Protocol", "Generic"):
            continue
        names.update(getattr(base, "__annotations__", {}))
        names.update(n for n in vars(base) if not n.startswith("_"))
    return names
