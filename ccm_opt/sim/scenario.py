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
    # pop_up_time = 4.0        # optional: unseen until then [s]

    [vehicle]                  # optional; limits default to none
    a_max = 49.03325

A moving obstacle (an intruder) adds its constant NED velocity [m/s] to the obstacle table,
or a ``[obstacle.track]`` table of times [s] and NED waypoints [m], flown in straight segments
and continued at the last segment's velocity (see :class:`~ccm_opt.sim.obstacles.Track`; the
``center`` may then be left out, it is the track's position at ``t = 0``)::

    [obstacle]                 # an intruder on a straight course
    center = [1100.0, 0.0, 0.0]
    radius = 20.0
    velocity = [-25.0, 0.0, 0.0]

or, for an intruder that turns (no ``velocity`` then)::

    [obstacle]
    radius = 20.0

    [obstacle.track]
    times = [0.0, 20.0, 40.0]
    waypoints = [[1100.0, 0.0, 0.0], [600.0, 0.0, 0.0], [600.0, 500.0, 0.0]]

Several obstacles (static and moving mixed, flown by
:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`) are an array of tables, each with the
keys of ``[obstacle]``::

    [[obstacles]]
    center = [300.0, 10.0, 0.0]
    radius = 5.0

    [[obstacles]]              # an intruder that pops up out of cloud at t = 6 s
    center = [900.0, -20.0, 0.0]
    velocity = [-10.0, 0.0, 0.0]
    pop_up_time = 6.0

A radius sized by :func:`ccm_opt.optimize_radius` is written as its number with the whole
solution in a ``[radius_solution]`` table, so that a saved scenario reads back equal, with the
same ``radius_source``.

A 3D scenario adds ``plane = "3d"`` and, optionally, ``avoidance = "away"`` (the default),
``"horizontal"``, ``"vertical"``, an angle about the velocity [rad] or a NED vector
``[n, e, d]`` (see :mod:`ccm_opt.models.frames`). Planar files need no ``avoidance`` key and are
written without one.

:func:`ccm_opt.studies.thesis.scenario` builds the scenarios of Tables 1, 2 and 3.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .._validation import (
    check_choice,
    check_given,
    check_instance,
    check_known_fields,
    check_length,
    check_output_path,
    check_position,
    check_radius_solution,
    check_required_fields,
    check_speed,
    check_zone,
    path_value,
    vector3,
    within_limits,
)
from ..errors import InvalidParameterError
from ..models.frames import avoidance_direction, parse_avoidance
from ..optimize.radius import INPUT_RANGE, optimize_radius
from ..optimize.results import RadiusSolution
from .obstacles import ConstantVelocity, Obstacle, Static, Track, is_moving
from .vehicles import PointMass, Vehicle

__all__ = ["PLANES", "Scenario", "load_scenario", "resolve_radius", "save_scenario"]

PLANES = ("horizontal", "vertical", "3d")
"""Planes of the maneuver: heading changes (Table 1), elevation changes (Table 2), or any
direction of flight with the avoidance plane of the scenario's ``avoidance`` (Table 3)."""

_TURNS = {"horizontal": ("right", "left"), "vertical": ("up", "down")}
_LEVEL_TOL = 1e-9  # relative vertical speed below which flight counts as level
_VEHICLE_KEYS = ("a_max", "speed_min", "speed_max")  # the vehicle as a TOML table
_OBSTACLE_KEYS = {"center", "radius", "velocity", "track", "pop_up_time"}


class _Derived(tuple):
    """``Scenario.obstacles`` of a single-obstacle scenario: derived from ``obstacle``.

    A ``dataclasses.replace(s, obstacle=other)`` carries the old tuple over; being derived,
    it gives way to the new ``obstacle`` instead of counting as obstacles given twice.
    """

    __slots__ = ()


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
    obstacle : Obstacle, optional
        The obstacle (Chs. 4-5 have one). Either this or ``obstacles``.
    r_sphere : float, ``"optimal"`` or RadiusSolution
        Avoidance-zone radius R_sphere [m]. ``"optimal"`` asks for the radius that
        :func:`ccm_opt.optimize_radius` gives for the vehicle's ``a_max`` and ``objective``:
        the scenario keeps the request, and :func:`resolve_radius` (which
        :func:`ccm_opt.sim.replay` and :func:`ccm_opt.optimal_avoidance` call) solves it for
        the scenario as it is, so a copy with another speed is sized for that speed. A
        ``RadiusSolution`` is flown as it is, if it was sized for this speed, detection
        distance and obstacle radius. The solution is kept in ``radius_solution`` and
        described by :attr:`radius_source`.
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
        :mod:`ccm_opt.models.frames`. None for the planar planes.
    obstacles : sequence of Obstacle, optional
        Keyword: several obstacles, static and moving mixed, each with its own
        ``pop_up_time`` (Sec. 7.1's cluttered world), in the horizontal or vertical plane;
        flown by :class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`. A list of one is
        the single form: ``obstacle`` is then that obstacle. With several, ``obstacle`` is
        None, and the tools that handle one obstacle only say so. After construction
        ``obstacles`` always holds every obstacle (one or more), and ``r_sphere`` is the
        avoidance radius of each.

    Raises
    ------
    InvalidParameterError
        Naming the field, for a scenario that cannot be flown: ``r_sphere <= obstacle.radius``,
        ``detection_distance <= r_sphere``, a radius solution sized for another case or
        infeasible, ``"optimal"`` without a finite ``vehicle.a_max``, zero velocity or a
        speed outside the vehicle's limits, a start inside the avoidance zone, NaN anywhere,
        a velocity that does not fit the plane (climbing flight in the horizontal plane,
        vertical flight in the vertical plane), an unknown or zero-length ``avoidance`` (or
        one parallel to the velocity), or ``avoidance`` with a planar plane; a speed, radius
        or detection distance outside :data:`~ccm_opt.optimize.radius.INPUT_RANGE` (1e-50 to
        1e50, SI units; the obstacle's radius may be 0), or a position or an obstacle's
        velocity component beyond 1e50 (the replay squares them); obstacles given
        both as ``obstacle=`` and ``obstacles=``, none at all, several with ``plane="3d"``,
        or ``"optimal"`` for obstacles of different radii (each check of the zone names the
        obstacle, ``obstacles[k]``).

    Notes
    -----
    A scenario is validated once. The public constructor (and :meth:`replace`, which goes
    through it) runs every check of :mod:`ccm_opt._validation` in ``__post_init__``; a copy
    that the package makes from values already checked (a guidance law's plan, the radius
    :func:`resolve_radius` has just sized) is built by the private classmethod ``_trusted``
    instead, which makes the instance with ``object.__new__`` and sets each field with
    ``object.__setattr__``, as a frozen dataclass's own ``__init__`` does, without calling
    ``__post_init__``. A flag on ``dataclasses.replace`` would have to be a field (and would
    show in ``repr``, equality and the TOML form); a classmethod keeps the trusted path out of
    the public signature and of the data.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario
    >>> s = Scenario([0, 0, 10], [30, 30, 0], Obstacle([150, 150, 10]), 50.0, 75.0)
    >>> round(s.speed, 4), s.turn, s.radius_source
    (42.4264, 'right', 'given')
    >>> field = Scenario([0, 0, 0], [30, 0, 0], obstacles=[Obstacle([300, 10, 0]),
    ...                  Obstacle([700, -20, 0], velocity=[-5, 0, 0])], r_sphere=50.0,
    ...                  detection_distance=150.0)
    >>> field.obstacle_count, field.obstacle
    (2, None)
    """

    start: tuple[float, float, float]
    velocity: tuple[float, float, float]
    obstacle: Obstacle | None = None
    r_sphere: float | str | None = None
    detection_distance: float | None = None
    plane: str = "horizontal"
    vehicle: Vehicle = field(default_factory=Vehicle)
    turn: str | None = None
    objective: str = "thesis"
    name: str = ""
    radius_solution: Any = field(default=None, repr=False)
    avoidance: Any = None
    obstacles: tuple[Obstacle, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self._plain():  # the common case: every check below holds, made cheaply
            return
        start = check_position("start", self.start, INPUT_RANGE[1], source="INPUT_RANGE")
        velocity = vector3("velocity", self.velocity)
        obstacles = self._resolve_obstacles()
        for key in ("r_sphere", "detection_distance"):
            check_given(key, getattr(self, key), "missing scenario field")
        check_instance("vehicle", self.vehicle, Vehicle, "a Vehicle")
        check_choice("plane", self.plane, PLANES)
        check_instance("name", self.name, str, "a string")
        check_instance("objective", self.objective, str, "a string")
        avoidance = self._resolve_avoidance()
        turns = _TURNS.get(self.plane if avoidance is None else avoidance, (None,))
        turn = turns[0] if self.turn is None else self.turn
        if turns[0]:
            check_choice("turn", turn, turns)
        elif turn is not None:
            raise InvalidParameterError(
                "turn",
                self.turn,
                f"must be None with avoidance={avoidance!r} (it names its own side)",
            )
        dd = check_length(
            "detection_distance", self.detection_distance, INPUT_RANGE, source="INPUT_RANGE"
        )
        lim = self.vehicle
        speed = check_speed(
            "velocity",
            self.velocity,
            velocity,
            INPUT_RANGE,
            (lim.speed_min, lim.speed_max),
            source="INPUT_RANGE",
        )
        _check_obstacle_magnitudes(obstacles)
        if self.plane == "horizontal" and abs(velocity[2]) > _LEVEL_TOL * speed:
            raise InvalidParameterError(
                "velocity", self.velocity, 'must be level (down-velocity 0) for plane="horizontal"'
            )
        if self.plane == "vertical" and math.hypot(*velocity[:2]) <= _LEVEL_TOL * speed:
            raise InvalidParameterError(
                "velocity", self.velocity, 'must not be vertical for plane="vertical"'
            )
        r_sphere, solution = self._check_radius(speed, dd, obstacles)
        if r_sphere != "optimal":
            _check_zones(r_sphere, dd, start, obstacles)
        if avoidance not in (None, "optimal"):  # a vector parallel to the velocity: no plane
            avoidance_direction(velocity, avoidance, start, obstacles[0].center)
        pairs = [("start", start), ("velocity", velocity), ("turn", turn)]
        for key, value in [*pairs, ("avoidance", avoidance)]:
            object.__setattr__(self, key, value)
        object.__setattr__(self, "detection_distance", dd)
        object.__setattr__(self, "r_sphere", r_sphere)
        object.__setattr__(self, "radius_solution", solution)
        if len(obstacles) == 1:  # one obstacle: the single form, whichever way it was given
            object.__setattr__(self, "obstacle", obstacles[0])
            object.__setattr__(self, "obstacles", _Derived(obstacles))
        else:
            object.__setattr__(self, "obstacle", None)
            object.__setattr__(self, "obstacles", tuple(obstacles))

    def _plain(self) -> bool:
        """Validate and normalize a plain scenario, if it is one, as :meth:`__post_init__` would.

        A plain scenario is planar (no ``avoidance``), with one obstacle at rest (motion
        exactly :class:`~ccm_opt.sim.obstacles.Static`), a numeric ``r_sphere`` without a
        solution, and its numbers Python floats: the form the package's own cases take (a
        study's grid, :func:`~ccm_opt.studies.experiment.case_scenario`). For it each check of
        the general path reduces to comparisons of floats, made here on the same numbers
        (the speed as :func:`~ccm_opt._validation.vector_norm` measures it, the start's
        distance from the obstacle as :func:`~ccm_opt._validation.check_zone` does), so a
        plain scenario passes here exactly when it passes there, with the same fields.
        Anything else, or a check that fails, returns False without setting a field: the
        general path then runs every check from the start and raises its own error.
        """
        plane, ob, given = self.plane, self.obstacle, self.obstacles
        if not (
            type(plane) is str
            and plane in _TURNS
            and self.avoidance is None
            and isinstance(ob, Obstacle)
            and type(ob.motion) is Static
            and (isinstance(given, _Derived) or (type(given) is tuple and not given))
            and type(self.r_sphere) is float
            and self.radius_solution is None
            and type(self.detection_distance) is float
            and isinstance(self.vehicle, Vehicle)
            and isinstance(self.name, str)
            and isinstance(self.objective, str)
        ):
            return False
        turns, turn = _TURNS[plane], self.turn
        if turn is None:
            turn = turns[0]
        elif not (type(turn) is str and turn in turns):
            return False
        lo, hi = INPUT_RANGE
        start = _plain_vector(self.start, hi)
        velocity = _plain_vector(self.velocity, math.inf)
        if start is None or velocity is None:
            return False
        dd, r_sphere, radius = self.detection_distance, self.r_sphere, abs(ob.radius)
        largest = max(abs(velocity[0]), abs(velocity[1]), abs(velocity[2]))
        if largest == 0.0:
            return False
        speed = largest * math.sqrt(_self_dot(*(x / largest for x in velocity)))
        lim = self.vehicle
        if not (
            lo <= dd <= hi
            and lo <= speed <= hi
            and lim.speed_min <= speed <= lim.speed_max
            and lo <= r_sphere <= hi
            and (radius == 0.0 or lo <= radius <= hi)
            and all(abs(c) <= hi for c in ob.center)
            and radius < r_sphere < dd
        ):
            return False
        if plane == "horizontal" and abs(velocity[2]) > _LEVEL_TOL * speed:
            return False
        if plane == "vertical" and math.hypot(*velocity[:2]) <= _LEVEL_TOL * speed:
            return False
        gap = (s - c for s, c in zip(start, ob.center, strict=True))  # as check_zone measures
        if not math.sqrt(_self_dot(*gap)) > r_sphere:
            return False
        for key, value in (("start", start), ("velocity", velocity), ("turn", turn)):
            object.__setattr__(self, key, value)
        object.__setattr__(self, "obstacles", _Derived((ob,)))
        return True

    def _resolve_obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles as given by ``obstacle=`` or ``obstacles=`` (not both)."""
        given = self.obstacles
        if isinstance(given, _Derived):  # carried over by a replace() of the single form
            given = () if self.obstacle is not None else tuple(given)
        if self.obstacle is not None and len(given):
            raise InvalidParameterError(
                "obstacles",
                f"{len(given)} obstacles and obstacle={self.obstacle!r}",
                "give the obstacles either as obstacle= (one) or as obstacles= (a list), not both",
            )
        if self.obstacle is not None:
            return (check_instance("obstacle", self.obstacle, Obstacle, "an Obstacle"),)
        if isinstance(given, Obstacle) or not isinstance(given, list | tuple):
            raise InvalidParameterError(
                "obstacles", given, "must be a list of Obstacle (or give obstacle= for one)"
            )
        if not given:
            raise InvalidParameterError("obstacle", None, "missing scenario field")
        for k, obstacle in enumerate(given):
            check_instance(f"obstacles[{k}]", obstacle, Obstacle, "an Obstacle")
        if len(given) > 1 and self.plane == "3d":
            raise InvalidParameterError(
                "plane",
                self.plane,
                "several obstacles are avoided in the horizontal or vertical plane; the "
                "clutter law has no 3D form",
            )
        return tuple(given)

    @property
    def obstacle_count(self) -> int:
        """How many obstacles the scenario holds (``len(obstacles)``)."""
        return len(self.obstacles)

    @classmethod
    def _trusted(cls, **fields) -> Scenario:
        """A scenario from fields already checked, built without :meth:`__post_init__`.

        The one way inside :mod:`ccm_opt.sim` to make a scenario that is not validated: every
        field must be given, in the form the validating constructor leaves it in (tuples of
        floats, ``obstacles`` as ``_Derived((obstacle,))`` for the single form, a float or
        ``"optimal"`` for ``r_sphere``). See :meth:`_copy`.
        """
        scenario = object.__new__(cls)
        for f in dataclasses.fields(cls):
            object.__setattr__(scenario, f.name, fields.pop(f.name))
        if fields:
            raise TypeError(f"Scenario._trusted() got unknown fields {sorted(fields)}")
        return scenario

    def _copy(self, **changes) -> Scenario:
        """A copy with ``changes``, trusted: the changed values are checked by the caller."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return Scenario._trusted(**{**fields, **changes})

    def _planning(self, start, velocity, r_sphere, detection_distance, obstacle) -> Scenario:
        """A copy for a guidance law's own plan, not validated as a user's scenario: the
        vehicle's state and one obstacle (a field's threat, an enclosing sphere) at the
        instant of a re-plan, where the checks at ``t = 0`` (the start outside a moving
        obstacle's zone then) do not apply."""
        return self._copy(
            start=tuple(float(x) for x in start),
            velocity=tuple(float(x) for x in velocity),
            r_sphere=float(r_sphere),
            detection_distance=float(detection_distance),
            obstacle=obstacle,
            obstacles=_Derived((obstacle,)),
            radius_solution=None,
            name="",
        )

    def single_obstacle(self, what: str) -> Obstacle:
        """The obstacle of a single-obstacle scenario, for a tool that handles one only.

        Parameters
        ----------
        what : str
            The tool asking (named in the error).

        Returns
        -------
        Obstacle
            ``obstacle``.

        Raises
        ------
        InvalidParameterError
            Naming ``scenario``, when it holds several obstacles.

        Examples
        --------
        >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
        >>> thesis_scenario(1).single_obstacle("this tool").center
        (150.0, 150.0, 10.0)
        """
        if self.obstacle is None:
            raise InvalidParameterError(
                "scenario",
                self.name or f"{self.obstacle_count} obstacles",
                f"holds {self.obstacle_count} obstacles; {what} handles one (a field is flown "
                "by ClutterGuidance, the default of simulate)",
            )
        return self.obstacle

    def _resolve_avoidance(self):
        if self.plane != "3d":
            if self.avoidance not in (None, self.plane):
                raise InvalidParameterError(
                    "avoidance", self.avoidance, f'needs plane="3d" (plane is {self.plane!r})'
                )
            return None
        return parse_avoidance("away" if self.avoidance is None else self.avoidance)

    def _check_radius(self, speed: float, dd: float, obstacles) -> tuple[float | str, Any]:
        spec, solution = self.r_sphere, self.radius_solution
        if isinstance(spec, str):
            if spec != "optimal":
                raise InvalidParameterError("r_sphere", spec, 'must be a number or "optimal"')
            if not math.isfinite(self.vehicle.a_max):
                raise InvalidParameterError(
                    "r_sphere", spec, '"optimal" needs a finite vehicle.a_max'
                )
            if solution is not None:
                raise InvalidParameterError(
                    "radius_solution", solution, 'must be None with r_sphere="optimal"'
                )
            if len({obstacle.radius for obstacle in obstacles}) > 1:
                raise InvalidParameterError(
                    "r_sphere", spec, '"optimal" sizes one radius: the obstacles\' radii differ'
                )
            return spec, None
        if hasattr(spec, "r_sphere") and hasattr(spec, "feasible"):
            solution, spec = spec, spec.r_sphere
        r_sphere = check_length("r_sphere", spec, INPUT_RANGE, source="INPUT_RANGE")
        if solution is not None:
            lead = float(self.vehicle.dynamics.lead)
            for obstacle in obstacles:
                case = {
                    "speed": speed,
                    "detection_distance": dd,
                    "obstacle_radius": obstacle.radius,
                    "lead": lead,
                }
                check_radius_solution(solution, r_sphere, case)
        return r_sphere, solution

    @property
    def speed(self) -> float:
        """The constant speed V = |velocity| [m/s]."""
        v = np.asarray(self.velocity, dtype=float)
        return math.sqrt(v.dot(v))  # numpy.linalg.norm's own operations on a vector

    @property
    def radius_source(self) -> str:
        """Why this ``r_sphere``: ``"given"`` or the sizing that chose it."""
        sol = self.radius_solution
        if self.r_sphere == "optimal":
            return f"optimize_radius(objective={self.objective!r}) when flown"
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
        >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
        >>> thesis_scenario(1).replace(r_sphere=60.0).r_sphere
        60.0

        Replacing ``obstacles`` (a list) or ``obstacle`` (one) replaces them all:

        >>> from ccm_opt import Obstacle
        >>> two = thesis_scenario(1).replace(obstacles=[Obstacle([150, 150, 10]),
        ...                                             Obstacle([400, 350, 10])])
        >>> two.obstacle_count, two.obstacle is None
        (2, True)
        """
        if "obstacles" in changes and "obstacle" not in changes:
            changes["obstacle"] = None
        elif "obstacle" in changes and "obstacles" not in changes:
            changes["obstacles"] = ()
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain data for a TOML file (see the module notes for the layout).

        A radius chosen by ``optimize_radius`` is written as its number, with the whole solution
        (multipliers and certificate included) in the table ``[radius_solution]`` and, for the
        reader of the file, the reason in the informational key ``radius_source``; so
        ``Scenario.from_dict(s.to_dict()) == s``. A moving obstacle is written as its
        ``velocity`` (:class:`~ccm_opt.sim.obstacles.ConstantVelocity`) or its ``track`` table
        (:class:`~ccm_opt.sim.obstacles.Track`); another motion model or vehicle dynamics
        model has no TOML form and raises :class:`~ccm_opt.errors.InvalidParameterError`.
        A pop-up obstacle's ``pop_up_time = 4.0`` is written in ``[obstacle]`` only when set.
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
            out["radius_solution"] = self.radius_solution.to_dict()
        if self.vehicle.dynamics != PointMass():
            raise InvalidParameterError(
                "vehicle.dynamics", self.vehicle.dynamics, "only the point mass has a TOML form"
            )
        if self.obstacle is not None:
            out["obstacle"] = _obstacle_dict(self.obstacle, "obstacle")
        else:
            out["obstacles"] = [
                _obstacle_dict(obstacle, f"obstacles[{k}]")
                for k, obstacle in enumerate(self.obstacles)
            ]
        out["vehicle"] = {key: getattr(self.vehicle, key) for key in _VEHICLE_KEYS}
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Scenario:
        """Build a scenario from the plain data of :meth:`to_dict` (unknown keys raise)."""
        if not isinstance(data, dict):
            raise InvalidParameterError("scenario", data, "must be a table of fields")
        data = dict(data)
        data.pop("radius_source", None)  # informational only
        known = {f.name for f in dataclasses.fields(cls)}
        for key in data:
            if key not in known:
                raise InvalidParameterError(
                    key, data[key], f"unknown scenario field; {sorted(known)}"
                )
        required = ("start", "velocity", "r_sphere", "detection_distance")
        check_required_fields("", data, required, "missing scenario field")
        if "obstacle" not in data and "obstacles" not in data:
            raise InvalidParameterError("obstacle", None, "missing scenario field")
        if isinstance(data.get("obstacle"), dict):
            data["obstacle"] = _obstacle_from(data["obstacle"], "obstacle")
        if isinstance(data.get("obstacles"), list):
            data["obstacles"] = [
                _obstacle_from(item, f"obstacles[{k}]") if isinstance(item, dict) else item
                for k, item in enumerate(data["obstacles"])
            ]
        vehicle = data.get("vehicle")
        if isinstance(vehicle, dict):
            check_known_fields("vehicle", vehicle, _VEHICLE_KEYS)
            data["vehicle"] = Vehicle(**vehicle)
        if isinstance(data.get("radius_solution"), dict):
            data["radius_solution"] = RadiusSolution.from_dict(data["radius_solution"])
        return cls(**data)

    def to_toml(self, path: str | Path) -> Path:
        """Write the scenario to a TOML file; returns the path."""
        return save_scenario(self, path)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file."""
        return load_scenario(path)


def _obstacle_dict(obstacle: Obstacle, name: str) -> dict:
    """One obstacle as a TOML table (``[obstacle]`` or one of ``[[obstacles]]``)."""
    out = {"center": list(obstacle.center), "radius": obstacle.radius}
    motion = obstacle.motion
    if type(motion) is ConstantVelocity:
        out["velocity"] = list(motion.vector)
    elif type(motion) is Track:
        waypoints = [list(point) for point in motion.waypoints]
        out["track"] = {"times": list(motion.times), "waypoints": waypoints}
    elif type(motion) is not Static:
        raise InvalidParameterError(
            f"{name}.motion",
            motion,
            "has no TOML form: only the built-in motion models (Static, ConstantVelocity, "
            "Track) are written to a file",
        )
    if obstacle.pop_up_time is not None:
        out["pop_up_time"] = obstacle.pop_up_time
    return out


def _obstacle_from(table: dict, name: str) -> Obstacle:
    """The obstacle of a TOML table (:func:`_obstacle_dict`'s inverse; unknown keys raise)."""
    table = dict(table)
    check_known_fields(name, table, _OBSTACLE_KEYS)
    if "center" not in table and "track" not in table:
        raise InvalidParameterError(f"{name}.center", None, "missing obstacle field")
    if "velocity" in table and "track" in table:
        raise InvalidParameterError(
            f"{name}.track", table["track"], "give either velocity or track, not both"
        )
    if "track" in table:
        track = table.pop("track")
        if not isinstance(track, dict):
            raise InvalidParameterError(
                f"{name}.track", track, "must be a table with times and waypoints"
            )
        keys = ("times", "waypoints")
        check_known_fields(f"{name}.track", track, keys)
        check_required_fields(f"{name}.track", track, keys, "missing track field")
        table["motion"] = Track(track["times"], track["waypoints"])
    return Obstacle(**table)


def _self_dot(a: float, b: float, c: float) -> float:
    """``x . x`` of the vector ``(a, b, c)`` as ``numpy.dot`` gives it: with two components
    zero, the square of the third (the one rounding any order of summation makes); else
    numpy's own dot product (:func:`~ccm_opt._validation.vector_norm` and
    ``numpy.linalg.norm`` measure with it)."""
    if b == 0.0 and c == 0.0:
        return a * a
    if a == 0.0 and c == 0.0:
        return b * b
    if a == 0.0 and b == 0.0:
        return c * c
    x = np.array((a, b, c))
    return float(x.dot(x))


def _plain_vector(value, largest: float) -> tuple[float, float, float] | None:
    """Three Python floats of magnitude at most ``largest`` (below it when it is inf), as
    :func:`~ccm_opt._validation.vector3` returns them; None for anything else."""
    if type(value) not in (tuple, list) or len(value) != 3:
        return None
    a, b, c = value
    if not (type(a) is float and type(b) is float and type(c) is float):
        return None
    if largest == math.inf:
        ok = abs(a) < largest and abs(b) < largest and abs(c) < largest
    else:
        ok = abs(a) <= largest and abs(b) <= largest and abs(c) <= largest
    return (a + 0.0, b + 0.0, c + 0.0) if ok else None


def _check_obstacle_magnitudes(obstacles) -> None:
    """Every obstacle's radius within :data:`~ccm_opt.optimize.radius.INPUT_RANGE` (it may be 0),
    its position and velocity at ``t = 0`` bounded above: the replay squares and divides them."""
    limits, above, source = INPUT_RANGE, (0.0, INPUT_RANGE[1]), "INPUT_RANGE"
    for k, obstacle in enumerate(obstacles):
        name = "obstacle" if len(obstacles) == 1 else f"obstacles[{k}]"
        within_limits(f"{name}.radius", obstacle.radius, limits, allow_zero=True, source=source)
        # at t = 0: the center given, or the track's start
        center = tuple(np.asarray(obstacle.position(0.0), dtype=float).tolist())
        within_limits(f"{name}.center", center, above, source=source)
        motion = tuple(np.asarray(obstacle.velocity(0.0), dtype=float).tolist())
        within_limits(f"{name}.velocity", motion, above, source=source)


def _check_zones(r_sphere: float, dd: float, start, obstacles) -> None:
    """Each obstacle's avoidance zone between it and the detection distance, the start outside."""
    for k, obstacle in enumerate(obstacles):
        name = "obstacle" if len(obstacles) == 1 else f"obstacles[{k}]"
        check_zone(r_sphere, dd, start, obstacle.position(0.0), obstacle.radius, name)


def resolve_radius(scenario: Scenario) -> Scenario:
    """The scenario with ``r_sphere="optimal"`` replaced by the radius Ipopt gives for it.

    Parameters
    ----------
    scenario : Scenario
        Any scenario; one with a numeric radius comes back as it is.

    Returns
    -------
    Scenario
        With ``r_sphere`` the optimum of :func:`ccm_opt.optimize_radius` for the scenario's
        speed, detection distance, obstacle radius, ``vehicle.a_max`` and ``objective``, and
        the solution in ``radius_solution``; for a vehicle whose dynamics lag (a ``lead``),
        with ``optimize_radius(..., lead=lead)`` (the lag's clearance loss in the obstacle
        constraint, as :func:`~ccm_opt.optimize.vehicle_radius.optimize_radius_for_vehicle`).
        Solved once per distinct scenario (cached).

    Raises
    ------
    InvalidParameterError
        When no radius is admissible (naming ``r_sphere`` and the solution's status), or the
        sized zone leaves the start inside it.

    Examples
    --------
    >>> from ccm_opt import G0, Obstacle, Scenario, Vehicle, resolve_radius
    >>> s = Scenario([0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), "optimal", 300.0,
    ...              vehicle=Vehicle(a_max=5 * G0))
    >>> s.r_sphere, round(resolve_radius(s).r_sphere, 2)
    ('optimal', 157.04)
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    if scenario.r_sphere != "optimal":
        return scenario
    return _sized(scenario)


@functools.lru_cache(maxsize=512)
def _sized(scenario: Scenario) -> Scenario:
    moving = any(
        is_moving(obstacle) or not isinstance(obstacle.motion, Static | ConstantVelocity | Track)
        for obstacle in scenario.obstacles
    )
    if moving:
        # optimize_radius sizes a static obstacle: against a moving one it would be wrong
        raise InvalidParameterError(
            "r_sphere",
            "optimal",
            "sizes a static obstacle; against a moving one give r_sphere "
            "as a number, or size the encounter with ccm_opt.optimize_encounter",
        )
    case = (
        scenario.speed,
        scenario.detection_distance,
        scenario.obstacles[0].radius,  # the same for all (checked on construction)
        scenario.vehicle.a_max,
    )
    # a vehicle that lags is sized with the lag's clearance loss in (6.11); none: lead 0
    lead = float(scenario.vehicle.dynamics.lead)
    sol = optimize_radius(*case, objective=scenario.objective, lead=lead)
    if not sol.feasible:
        raise InvalidParameterError(
            "r_sphere",
            "optimal",
            f"the radius solution is infeasible: {sol.status}: {getattr(sol, 'detail', '')}",
        )
    # the copy is trusted: sol was sized for this very case (no need to compare it with the
    # case again), and its radius is Ipopt's, within the detection distance; only the zone
    # it draws around each obstacle, with the start outside, is new
    _check_zones(sol.r_sphere, scenario.detection_distance, scenario.start, scenario.obstacles)
    return scenario._copy(r_sphere=sol.r_sphere, radius_solution=sol)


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
        When ``scenario`` is not a :class:`Scenario`, ``path`` is not a path ending in
        ``.toml``, its folder does not exist or the file cannot be written (before writing).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from ccm_opt import load_scenario, save_scenario
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "t1.toml"
    >>> load_scenario(save_scenario(thesis_scenario(1), path)) == thesis_scenario(1)
    True
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    path = check_output_path("path", path, [".toml"])
    text = tomli_w.dumps(scenario.to_dict())
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InvalidParameterError("path", str(path), f"cannot be written: {err}") from None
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
        For a path that is not one, a missing or unreadable file, a file that is not UTF-8,
        TOML syntax errors, unknown or missing fields, and every check of :class:`Scenario`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from ccm_opt import load_scenario, save_scenario
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> path = save_scenario(thesis_scenario(2), pathlib.Path(tempfile.mkdtemp()) / "t2.toml")
    >>> load_scenario(path).plane
    'vertical'
    """
    path = path_value("path", path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise InvalidParameterError("path", str(path), f"cannot be read: {err}") from None
    except UnicodeDecodeError as err:
        raise InvalidParameterError(
            "path",
            str(path),
            f"is not UTF-8 text, as TOML must be: {err.reason} at byte {err.start}",
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InvalidParameterError("path", str(path), f"is not valid TOML: {err}") from None
    return Scenario.from_dict(data)
