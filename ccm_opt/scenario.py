"""Scenario objects of the reactive avoidance simulation: vehicle, obstacle, encounter (Chs. 4-5).

A :class:`Scenario` is everything a replay needs: where the vehicle starts, its commanded
velocity (the commanded trajectory is the straight line through the start along it), the
obstacle, the avoidance-zone radius ``r_sphere``, the detection distance and the plane of the
maneuver: ``"horizontal"`` or ``"vertical"`` (Ch. 4, Tables 1-2), or ``"3d"`` (Ch. 5,
Table 3: any direction of flight, the avoidance plane chosen by ``avoidance``). Scenarios
are frozen, validated on construction (every check before any work, each error naming its
field), and load from and save to TOML files so that a study can be kept::

    name = "thesis-1"
    plane = "horizontal"
    start = [0.0, 0.0, 10.0]
    velocity = [30.0, 30.0, 0.0]
    r_sphere = 50.0            # or "optimal": sized by optimize_radius for the vehicle
    detection_distance = 75.0

    [obstacle]
    center = [150.0, 150.0, 10.0]
    radius = 0.0

    [vehicle]                  # optional; limits default to none
    a_max = 49.03325

A 3D scenario adds ``plane = "3d"`` and, optionally, ``avoidance = "away"`` (the default),
``"horizontal"``, ``"vertical"``, an angle about the velocity [rad] or a NED vector
``[n, e, d]`` (see :mod:`ccm_opt.avoidance`). Planar files need no ``avoidance`` key and are
written without one.

:func:`thesis_scenario` builds the scenarios of Tables 1, 2 and 3.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .avoidance import avoidance_direction, parse_avoidance
from .errors import InvalidParameterError
from .geometry import G0
from .kinematics import velocity_ned

__all__ = [
    "PLANES",
    "Obstacle",
    "Scenario",
    "Vehicle",
    "load_scenario",
    "save_scenario",
    "thesis_scenario",
]

PLANES = ("horizontal", "vertical", "3d")
"""Planes of the maneuver: heading changes (Table 1), elevation changes (Table 2), or any
direction of flight with the avoidance plane of the scenario's ``avoidance`` (Table 3)."""

_TURNS = {"horizontal": ("right", "left"), "vertical": ("up", "down")}
_LEVEL_TOL = 1e-9  # relative vertical speed below which flight counts as level


def _finite(name: str, value, *, positive=False, nonneg=False, allow_inf=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidParameterError(name, value, "must be a real number")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise InvalidParameterError(name, value, "must be finite (not NaN or inf)")
    if positive and not x > 0:
        raise InvalidParameterError(name, value, "must be positive")
    if nonneg and not x >= 0:
        raise InvalidParameterError(name, value, "must be non-negative")
    return x


def _vector3(name: str, value) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "must be three numbers") from None
    if arr.shape != (3,):
        raise InvalidParameterError(name, value, "must be three numbers [north, east, down]")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "must be finite (not NaN or inf)")
    return tuple(float(x) + 0.0 for x in arr)


@dataclass(frozen=True)
class Vehicle:
    """Flight-envelope limits of the vehicle (Sec. 6.4: Eqs. 6.9-6.13).

    Parameters
    ----------
    a_max : float, default inf
        Lateral-acceleration limit [m/s^2]. A maneuver that needs more still flies; the
        :class:`~ccm_opt.simulate.Trajectory` flags it.
    speed_min, speed_max : float, default 0 and inf
        Speed limits [m/s] (stall and maximum speed; 20 and 200 m/s in the thesis's joint
        study). A scenario whose speed is outside them cannot be flown.

    Raises
    ------
    InvalidParameterError
        For a non-positive ``a_max``, negative or NaN limits, or ``speed_min > speed_max``.

    Examples
    --------
    >>> from ccm_opt.scenario import Vehicle
    >>> round(Vehicle(a_max=5 * 9.80665).a_max_g, 6)
    5.0
    """

    a_max: float = math.inf
    speed_min: float = 0.0
    speed_max: float = math.inf

    def __post_init__(self) -> None:
        a_max = _finite("a_max", self.a_max, positive=True, allow_inf=True)
        lo = _finite("speed_min", self.speed_min, nonneg=True)
        hi = _finite("speed_max", self.speed_max, positive=True, allow_inf=True)
        if lo > hi:
            raise InvalidParameterError("speed_min", lo, f"exceeds speed_max={hi}")
        object.__setattr__(self, "a_max", a_max)
        object.__setattr__(self, "speed_min", lo)
        object.__setattr__(self, "speed_max", hi)

    @property
    def a_max_g(self) -> float:
        """The acceleration limit in g."""
        return self.a_max / G0


@dataclass(frozen=True)
class Obstacle:
    """A stationary spherical obstacle (Sec. 3.1: positions known a priori).

    Parameters
    ----------
    center : array_like, shape (3,)
        NED position of the centre [m].
    radius : float, default 0
        Physical radius r_obstacle [m]; the avoidance zone ``r_sphere`` must exceed it.

    Examples
    --------
    >>> from ccm_opt.scenario import Obstacle
    >>> Obstacle([150, 150, 10]).center
    (150.0, 150.0, 10.0)
    """

    center: tuple[float, float, float]
    radius: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector3("obstacle.center", self.center))
        object.__setattr__(self, "radius", _finite("obstacle.radius", self.radius, nonneg=True))


@dataclass(frozen=True)
class Scenario:
    """One encounter: commanded straight flight, an obstacle, the CCM parameters (Tables 1-2).

    Parameters
    ----------
    start : array_like, shape (3,)
        NED start position [m]; the commanded trajectory is the line through it along
        ``velocity``.
    velocity : array_like, shape (3,)
        Commanded NED velocity [m/s]; its norm is the constant speed V.
    obstacle : Obstacle
        The obstacle.
    r_sphere : float, ``"optimal"`` or RadiusSolution
        Avoidance-zone radius R_sphere [m]. ``"optimal"`` sizes it with
        :func:`ccm_opt.optimize_radius` for the vehicle's ``a_max`` and ``objective``; a
        ``RadiusSolution`` from that function is flown as it is. Either way the solution is
        kept in ``radius_solution`` and described by :attr:`radius_source`.
    detection_distance : float
        Detection distance dd [m] (Sec. 3.2).
    plane : {"horizontal", "vertical", "3d"}, default "horizontal"
        Plane of the maneuver: heading changes in level flight (Table 1), elevation changes
        in the vertical plane of the velocity (Table 2), or ``"3d"``: any direction of flight
        (Table 3, Ch. 5), in the plane of the velocity and the ``avoidance`` direction.
    vehicle : Vehicle, optional
        Flight-envelope limits (default: none).
    turn : str, optional
        Side to turn to when the obstacle lies on the commanded path, as in the thesis:
        ``"right"``/``"left"`` (horizontal plane or avoidance, default right) or
        ``"up"``/``"down"`` (vertical, default up); None for the other 3D avoidance
        directions, which name the side themselves. An obstacle off the path is always avoided
        on the far side.
    objective : str, default "thesis"
        Objective passed to :func:`ccm_opt.optimize_radius` when ``r_sphere="optimal"``.
    name : str, default ""
        Label used in tables, plots and files.
    radius_solution : RadiusSolution, optional
        The sizing result behind ``r_sphere`` (set from ``r_sphere`` when that is a solution
        or ``"optimal"``).
    avoidance : str, float or array_like (3,), optional
        Only with ``plane="3d"`` (default there ``"away"``): the avoidance direction that,
        with the velocity, spans the plane of the maneuver: ``"horizontal"``,
        ``"vertical"``, an angle about the velocity vector [rad] (0 up, pi/2 right), a NED
        vector (its part perpendicular to the velocity), or ``"away"`` (away from the
        obstacle's offset; for an obstacle on the path, the thesis's own turn). See
        :mod:`ccm_opt.avoidance`. None for the planar planes.

    Raises
    ------
    InvalidParameterError
        Naming the field, for a scenario that cannot be flown: ``r_sphere <= obstacle.radius``,
        ``detection_distance <= r_sphere``, zero velocity or a speed outside the vehicle's
        limits, a start inside the avoidance zone, NaN anywhere, a velocity that does not fit
        the plane (climbing flight in the horizontal plane, vertical flight in the vertical
        plane), an infeasible radius solution, an unknown or zero-length ``avoidance``
        (or one parallel to the velocity), or ``avoidance`` with a planar plane.

    Examples
    --------
    >>> from ccm_opt.scenario import Obstacle, Scenario
    >>> s = Scenario([0, 0, 10], [30, 30, 0], Obstacle([150, 150, 10]), 50.0, 75.0)
    >>> round(s.speed, 4), s.turn, s.radius_source
    (42.4264, 'right', 'given')
    """

    start: tuple[float, float, float]
    velocity: tuple[float, float, float]
    obstacle: Obstacle
    r_sphere: float
    detection_distance: float
    plane: str = "horizontal"
    vehicle: Vehicle = field(default_factory=Vehicle)
    turn: str | None = None
    objective: str = "thesis"
    name: str = ""
    radius_solution: Any = field(default=None, repr=False)
    avoidance: Any = None

    def __post_init__(self) -> None:
        start = _vector3("start", self.start)
        velocity = _vector3("velocity", self.velocity)
        if not isinstance(self.obstacle, Obstacle):
            raise InvalidParameterError("obstacle", self.obstacle, "must be an Obstacle")
        if not isinstance(self.vehicle, Vehicle):
            raise InvalidParameterError("vehicle", self.vehicle, "must be a Vehicle")
        if self.plane not in PLANES:
            raise InvalidParameterError("plane", self.plane, f"must be one of {list(PLANES)}")
        if not isinstance(self.name, str):
            raise InvalidParameterError("name", self.name, "must be a string")
        if not isinstance(self.objective, str):
            raise InvalidParameterError("objective", self.objective, "must be a string")
        avoidance = self._resolve_avoidance()
        turns = _TURNS.get(self.plane if avoidance is None else avoidance, (None,))
        turn = turns[0] if self.turn is None else self.turn
        if turn not in turns:
            raise InvalidParameterError(
                "turn", self.turn, f"must be one of {list(turns)}" if turns[0] else
                f"must be None with avoidance={avoidance!r} (it names its own side)"
            )  # fmt: skip
        dd = _finite("detection_distance", self.detection_distance, positive=True)
        speed = float(np.linalg.norm(velocity))
        if speed == 0.0:
            raise InvalidParameterError("velocity", self.velocity, "must not be zero")
        lim = self.vehicle
        if not lim.speed_min <= speed <= lim.speed_max:
            raise InvalidParameterError(
                "velocity",
                self.velocity,
                f"speed {speed:g} m/s is outside the vehicle's limits "
                f"[{lim.speed_min:g}, {lim.speed_max:g}]",
            )
        if self.plane == "horizontal" and abs(velocity[2]) > _LEVEL_TOL * speed:
            raise InvalidParameterError(
                "velocity", self.velocity, 'must be level (down-velocity 0) for plane="horizontal"'
            )
        if self.plane == "vertical" and math.hypot(*velocity[:2]) <= _LEVEL_TOL * speed:
            raise InvalidParameterError(
                "velocity", self.velocity, 'must not be vertical for plane="vertical"'
            )
        r_sphere, solution = self._resolve_radius(speed, dd)
        if r_sphere <= self.obstacle.radius:
            raise InvalidParameterError(
                "r_sphere", r_sphere, f"must exceed obstacle.radius={self.obstacle.radius:g}"
            )
        if dd <= r_sphere:
            raise InvalidParameterError(
                "detection_distance", dd, f"must exceed r_sphere={r_sphere:g}"
            )
        gap = float(np.linalg.norm(np.subtract(start, self.obstacle.center)))
        if gap <= r_sphere:
            raise InvalidParameterError(
                "start", self.start, f"lies inside the avoidance zone (distance {gap:g} m)"
            )
        if avoidance is not None:  # a vector parallel to the velocity names no plane
            avoidance_direction(velocity, avoidance, start, self.obstacle.center)
        pairs = [("start", start), ("velocity", velocity), ("turn", turn)]
        for key, value in [*pairs, ("avoidance", avoidance)]:
            object.__setattr__(self, key, value)
        object.__setattr__(self, "detection_distance", dd)
        object.__setattr__(self, "r_sphere", r_sphere)
        object.__setattr__(self, "radius_solution", solution)

    def _resolve_avoidance(self):
        if self.plane != "3d":
            if self.avoidance not in (None, self.plane):
                raise InvalidParameterError(
                    "avoidance", self.avoidance, f'needs plane="3d" (plane is {self.plane!r})'
                )
            return None
        return parse_avoidance("away" if self.avoidance is None else self.avoidance)

    def _resolve_radius(self, speed: float, dd: float) -> tuple[float, Any]:
        spec, solution = self.r_sphere, self.radius_solution
        if isinstance(spec, str):
            if spec != "optimal":
                raise InvalidParameterError("r_sphere", spec, 'must be a number or "optimal"')
            if not math.isfinite(self.vehicle.a_max):
                raise InvalidParameterError(
                    "r_sphere", spec, '"optimal" needs a finite vehicle.a_max'
                )
            from .optimize import optimize_radius  # lazy: scenarios do not need the solver

            solution = optimize_radius(
                speed, dd, self.obstacle.radius, self.vehicle.a_max, objective=self.objective
            )
            spec = solution
        if hasattr(spec, "r_sphere") and hasattr(spec, "feasible"):
            solution, spec = spec, spec.r_sphere
        if solution is not None:
            if not getattr(solution, "feasible", False):
                status = getattr(solution, "status", "?")
                raise InvalidParameterError(
                    "r_sphere", solution.r_sphere, f"the radius solution is infeasible: {status}"
                )
        r_sphere = _finite("r_sphere", spec, positive=True)
        if solution is not None and not math.isclose(r_sphere, solution.r_sphere, rel_tol=1e-12):
            raise InvalidParameterError(
                "r_sphere",
                r_sphere,
                f"differs from radius_solution.r_sphere={solution.r_sphere!r}; "
                "pass radius_solution=None to fly another radius",
            )
        return r_sphere, solution

    @property
    def speed(self) -> float:
        """The constant speed V = |velocity| [m/s]."""
        return float(np.linalg.norm(self.velocity))

    @property
    def radius_source(self) -> str:
        """Why this ``r_sphere``: ``"given"`` or the sizing that chose it."""
        sol = self.radius_solution
        if sol is None:
            return "given"
        parts = [f"objective={sol.objective!r}"]
        for key in ("status", "active"):
            if getattr(sol, key, None):
                parts.append(f"{key}={getattr(sol, key)!r}")
        return f"optimize_radius({', '.join(parts)})"

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed, validated again (``dataclasses.replace``).

        Examples
        --------
        >>> from ccm_opt.scenario import thesis_scenario
        >>> thesis_scenario(1).replace(r_sphere=60.0).r_sphere
        60.0
        """
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain data for a TOML file (see the module notes for the layout).

        A radius chosen by ``optimize_radius`` is written as its number, with the reason in the
        informational key ``radius_source``.
        """
        out: dict[str, Any] = {}
        if self.name:
            out["name"] = self.name
        out["plane"] = self.plane
        out["start"] = list(self.start)
        out["velocity"] = list(self.velocity)
        out["r_sphere"] = self.r_sphere
        out["detection_distance"] = self.detection_distance
        if self.turn is not None:
            out["turn"] = self.turn
        if self.avoidance is not None:
            spec = self.avoidance
            out["avoidance"] = list(spec) if isinstance(spec, tuple) else spec
        if self.objective != "thesis":
            out["objective"] = self.objective
        if self.radius_solution is not None:
            out["radius_source"] = self.radius_source
        out["obstacle"] = {"center": list(self.obstacle.center), "radius": self.obstacle.radius}
        out["vehicle"] = dataclasses.asdict(self.vehicle)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Scenario:
        """Build a scenario from the plain data of :meth:`to_dict` (unknown keys raise)."""
        if not isinstance(data, dict):
            raise InvalidParameterError("scenario", data, "must be a table of fields")
        data = dict(data)
        data.pop("radius_source", None)  # informational only
        known = {f.name for f in dataclasses.fields(cls)} - {"radius_solution"}
        for key in data:
            if key not in known:
                raise InvalidParameterError(
                    key, data[key], f"unknown scenario field; {sorted(known)}"
                )
        for key in ("start", "velocity", "obstacle", "r_sphere", "detection_distance"):
            if key not in data:
                raise InvalidParameterError(key, None, "missing scenario field")
        obstacle = data["obstacle"]
        if isinstance(obstacle, dict):
            unknown = set(obstacle) - {"center", "radius"}
            if unknown:
                key = sorted(unknown)[0]
                raise InvalidParameterError(f"obstacle.{key}", obstacle[key], "unknown field")
            if "center" not in obstacle:
                raise InvalidParameterError("obstacle.center", None, "missing obstacle field")
            data["obstacle"] = Obstacle(**obstacle)
        vehicle = data.get("vehicle")
        if isinstance(vehicle, dict):
            names = {f.name for f in dataclasses.fields(Vehicle)}
            unknown = set(vehicle) - names
            if unknown:
                key = sorted(unknown)[0]
                raise InvalidParameterError(f"vehicle.{key}", vehicle[key], "unknown field")
            data["vehicle"] = Vehicle(**vehicle)
        return cls(**data)

    def to_toml(self, path: str | Path) -> Path:
        """Write the scenario to a TOML file; returns the path."""
        return save_scenario(self, path)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file."""
        return load_scenario(path)


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` to the TOML file ``path`` and return the path.

    Parameters
    ----------
    scenario : Scenario
        The scenario to keep.
    path : str or Path
        File to write (overwritten if it exists).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InvalidParameterError
        When ``scenario`` is not a :class:`Scenario`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from ccm_opt.scenario import load_scenario, save_scenario, thesis_scenario
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "t1.toml"
    >>> load_scenario(save_scenario(thesis_scenario(1), path)) == thesis_scenario(1)
    True
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    path = Path(path)
    path.write_text(tomli_w.dumps(scenario.to_dict()))
    return path


def load_scenario(path: str | Path) -> Scenario:
    """Read a :class:`Scenario` from the TOML file ``path``.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`save_scenario` (or by hand, with the same keys).

    Returns
    -------
    Scenario
        The scenario, validated as on construction.

    Raises
    ------
    InvalidParameterError
        For a missing or unreadable file, TOML syntax errors, unknown or missing fields, and
        every check of :class:`Scenario`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from ccm_opt.scenario import load_scenario, save_scenario, thesis_scenario
    >>> path = save_scenario(thesis_scenario(2), pathlib.Path(tempfile.mkdtemp()) / "t2.toml")
    >>> load_scenario(path).plane
    'vertical'
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise InvalidParameterError("path", str(path), f"cannot be read: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InvalidParameterError("path", str(path), f"is not valid TOML: {err}") from None
    return Scenario.from_dict(data)


_THESIS = {
    1: dict(
        name="thesis-1",
        plane="horizontal",
        start=(0.0, 0.0, 10.0),
        velocity=(30.0, 30.0, 0.0),
        obstacle=(150.0, 150.0, 10.0),
        r_sphere=50.0,
        detection_distance=75.0,
    ),
    2: dict(
        name="thesis-2",
        plane="vertical",
        start=(0.0, 0.0, 0.0),
        velocity=(30.0, 0.0, 30.0),
        obstacle=(150.0, 0.0, 150.0),
        r_sphere=50.0,
        detection_distance=75.0,
    ),
    3: dict(
        name="thesis-3",
        plane="3d",
        start=(0.0, 0.0, 0.0),
        velocity=tuple(velocity_ned(30.0, math.radians(60.0), math.radians(30.0))),
        obstacle=tuple(velocity_ned(200.0, math.radians(60.0), math.radians(30.0))),
        r_sphere=50.0,
        detection_distance=100.0,
    ),
}


def thesis_scenario(number: int, **changes) -> Scenario:
    """The simulation scenarios of the thesis: Tables 1 (horizontal), 2 (vertical) and 3 (3D).

    Parameters
    ----------
    number : {1, 2, 3}
        Table number.
    **changes
        Fields to override (e.g. ``r_sphere="optimal", vehicle=Vehicle(a_max=...)``).

    Returns
    -------
    Scenario
        Table 1: start ``[0 0 10]`` m, obstacle ``[150 150 10]`` m, V ``[30 30 0]`` m/s,
        R_sphere 50 m, dd 75 m. Table 2: start ``[0 0 0]``, obstacle ``[150 0 150]``,
        V ``[30 0 30]``, R_sphere 50, dd 75. Table 3 (``plane="3d"``, avoidance ``"away"``):
        start ``[0 0 0]``, heading 60 deg, elevation 30 deg, V 30 m/s (velocity by Eq. 3.8),
        obstacle 200 m ahead on the direction of flight, R_sphere 50, dd 100. The tables give
        no obstacle radius; it is 0.

    Raises
    ------
    InvalidParameterError
        For another table number, or changes that make the scenario invalid.

    Examples
    --------
    >>> from ccm_opt.scenario import thesis_scenario
    >>> thesis_scenario(2).plane
    'vertical'
    >>> s = thesis_scenario(3)
    >>> [round(v, 6) for v in s.velocity], s.avoidance
    ([12.990381, 22.5, -15.0], 'away')
    """
    if number not in _THESIS:
        raise InvalidParameterError("number", number, f"must be one of {sorted(_THESIS)}")
    data = dict(_THESIS[number])
    data["obstacle"] = Obstacle(data["obstacle"])
    data.update(changes)
    return Scenario(**data)
