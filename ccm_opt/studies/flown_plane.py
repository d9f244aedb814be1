"""The avoidance direction chosen on what the vehicle flies: the flown plane angle (Ch. 5).

:func:`~ccm_opt.optimize.direction.optimal_direction` chooses the plane of the 3D maneuver
on the ideal geometry of Eq. 4.8: the point mass that flies the three arcs exactly at
constant speed. A vehicle with dynamics of its own does not: under gravity
(:class:`~ccm_opt.sim.dynamic_models.GravityPointMass`) a climb slows it and a dive speeds it up,
so the same turn-rate command flies arcs of another radius; a lag flies the command late.
:func:`flown_direction` asks the same question of the replay: the plane angle ``theta``
whose *flown* maneuver (:func:`ccm_opt.simulate` of the scenario with ``avoidance=theta``)
minimises a measure of :class:`~ccm_opt.sim.trajectory.TrajectoryMetrics`, solved by Ipopt
over the one variable ``theta`` with the replay as a black box, and sets the ideal answer,
flown on the same vehicle, beside it. :func:`flown_direction_curves` flies the measure over
the planes for the vehicle and for the ideal point mass, with the answer's marks (what
:func:`~ccm_opt.plots.dynamics_figures.plot_flown_direction` draws).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pandas as pd

from .._casadi import default_options, scalar_call
from .._validation import check_choice, check_instance, real_number, whole_number
from ..errors import InvalidParameterError
from ..models.frames import away_angle, flight_frame, plane_angle
from ..models.geometry import effective_detection_distance
from ..optimize.direction import DirectionSolution, optimal_direction
from ..sim.obstacles import is_moving
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius
from ..sim.vehicles import PointMass

__all__ = [
    "FAILED",
    "FLOWN_MEASURES",
    "FlownDirection",
    "FlownDirectionCurves",
    "flown_direction",
    "flown_direction_curves",
]

FLOWN_MEASURES = {
    "lateral_energy": "energy",
    "potential_energy": "potential_energy_peak",
    "kinetic_energy_lost": "kinetic_energy_lost",
    "duration": "maneuver_duration",
}
"""What the flown direction minimises, and the field of
:class:`~ccm_opt.sim.trajectory.TrajectoryMetrics` that measures it: the energy integral of
the lateral acceleration over the flight (Eq. 6.8), the most potential energy held above
the commanded line (``G0 max(h - h_line)``, 0 for a maneuver that stays below it), the most
kinetic energy given up (``(V_start**2 - min V**2) / 2``) and the time from detection to
the rejoin."""

_IDEAL_MEASURE = {
    "lateral_energy": "lateral_energy",
    "potential_energy": "potential_energy",
    "duration": "duration",
    "kinetic_energy_lost": "lateral_energy",  # the ideal point mass holds its speed: no such cost
}

FAILED = (
    "Integrator_Failed",
    "Guidance_Stalled",
    "Simulation_Incomplete",
    "Collision",
    "Cannot_Avoid",
    "Detection_Missed",
    "No_Detection",
    "No_Maneuver",
)
"""Replay statuses that count as failed (the measure is NaN there): the replay did not fly
a complete maneuver, or flew into the obstacle. A flight that enters the avoidance sphere
(``Sphere_Violated``), ends off the line (``Not_Rejoined``) or exceeds ``a_max`` is
measured: its status and clearance are reported in :class:`FlownDirection`."""

_FIXED = (("up", 0.0), ("right", math.pi / 2), ("down", math.pi), ("left", -math.pi / 2))
_TOL = {"abstol": 1e-12, "reltol": 1e-12}  # the replay's default tolerance here
_OWN_KEYWORDS = ("guidance", "form")  # what flown_direction decides itself
_ON_PATH_TOL = 1e-9  # relative offset below which the obstacle is on the path (as the law's)
_FLAT = 1e-9  # a range over the grid below this, in the measure's natural unit, is flat
IPOPT_DEFAULTS = {
    "hessian_approximation": "limited-memory",
    "nlp_scaling_method": "none",
    "tol": 1e-9,
    "acceptable_tol": 1e-6,
    "max_iter": 20,
    "tiny_step_tol": 1e-7,
}
"""Ipopt options of the flown direction's one-variable search (silence comes from the
registry, :data:`~ccm_opt._casadi.NLP_SOLVERS`)."""


@dataclass(frozen=True)
class FlownDirection:
    """The plane angle of least flown cost, the fixed choices and the ideal one beside it.

    The answer on what the vehicle flies is a :class:`DirectionSolution` (``flown``) as the
    ideal geometry's is (``ideal``); its fields read as this result's own (``angle``,
    ``value``, ...), and the replay's account of the answer comes beside them.

    Attributes
    ----------
    flown : DirectionSolution
        The flown answer. Its fields are read through this result as well:

        ``angle`` (float): the plane angle ``theta`` [rad] of the direction flown, in
        ``(-pi, pi]`` (0 up, pi/2 right, :mod:`~ccm_opt.models.frames`): for an obstacle
        off the path the replay turns to its far side, so ``theta`` and ``theta + pi`` fly
        the same maneuver and the angle is that of the side turned to.
        ``direction`` (ndarray (3,)): the avoidance direction flown, NED (the plan's
        ``avoid_direction``).
        ``measure`` (str): a key of :data:`FLOWN_MEASURES`.
        ``value`` (float): the measure of the replay flown at ``angle``.
        ``choices`` (dict of str to float): the same measure flown on the same vehicle at
        ``"up"`` (0), ``"right"`` (pi/2), ``"down"`` (pi), ``"left"`` (-pi/2), ``"away"``
        (the scenario's ``avoidance="away"``) and ``"ideal"`` (the angle of :attr:`ideal`);
        NaN where the replay failed (:data:`FAILED`).
        ``stationarity`` (float): ``|f'(angle)|`` by central differences, relative to the
        measure's range over the grid [1/rad].
        ``curvature`` (float): ``f''(angle)`` by central differences (non-negative at a
        minimum) [unit/rad^2].
        ``status`` (str): Ipopt's return status (Ipopt is not run for ``"Flat"``, a measure
        that does not depend on the plane, nor for ``"Minimal_At_Start"``, a grid angle
        already no worse than the angles a ``step`` either side of it, as at a kink), with
        ``"; at a plane edge"`` when the answer is at the end of the directions flown (the
        obstacle's offset in the plane vanishes) or a replay beside it failed, ``"; at the
        grid bracket"`` when it is on a bound of the bracket Ipopt searched, and ``"; grid
        point kept"`` when Ipopt ended worse than the grid's best (which is then the answer).
    ideal : DirectionSolution
        :func:`~ccm_opt.optimize.direction.optimal_direction` on the ideal geometry, for the
        same measure (for ``"kinetic_energy_lost"``, which the constant-speed point mass
        never pays, for ``"lateral_energy"``: the scenario's ``avoidance="optimal"``).
    flown_status : str
        The replay's status at the answer (``"ok"``, ``"Sphere_Violated"``, ...).
    clearance : float
        The replay's clearance at the answer [m] (negative inside the avoidance sphere).
    step : float
        The finite-difference step [rad].
    replays : int
        How many replays the answer took (each angle flown once, then cached).
    """

    flown: DirectionSolution
    ideal: DirectionSolution
    flown_status: str
    clearance: float
    step: float
    replays: int

    @property
    def angle(self) -> float:
        """The plane angle flown [rad] (``flown.angle``)."""
        return self.flown.angle

    @property
    def direction(self) -> np.ndarray:
        """The avoidance direction flown, NED (``flown.direction``)."""
        return self.flown.direction

    @property
    def measure(self) -> str:
        """The measure minimised, a key of :data:`FLOWN_MEASURES` (``flown.measure``)."""
        return self.flown.measure

    @property
    def value(self) -> float:
        """The measure of the replay flown at :attr:`angle` (``flown.value``)."""
        return self.flown.value

    @property
    def choices(self) -> dict:
        """The measure flown at the fixed choices, ``"away"`` and ``"ideal"``."""
        return self.flown.choices

    @property
    def stationarity(self) -> float:
        """``|f'(angle)|`` relative to the measure's range over the grid [1/rad]."""
        return self.flown.stationarity

    @property
    def curvature(self) -> float:
        """``f''(angle)`` by central differences [unit/rad^2]."""
        return self.flown.curvature

    @property
    def status(self) -> str:
        """Ipopt's return status of the flown search, with the notes on where it ended."""
        return self.flown.status

    def __repr__(self) -> str:
        return (
            f"FlownDirection(angle={math.degrees(self.angle):.4g} deg, "
            f"{self.measure}={self.value:.6g}, ideal angle="
            f"{math.degrees(self.ideal.angle):.4g} deg, status={self.status!r})"
        )

    def to_series(self) -> pd.Series:
        """The result as a labeled pandas Series (angles in rad, one entry per choice).

        Returns
        -------
        pandas.Series
            ``angle, angle_deg, direction_north, direction_east, direction_down, measure,
            value, choice_up, ..., choice_ideal, stationarity, curvature, status,
            ideal_angle, ideal_value, ideal_status, flown_status, clearance, step, replays``.
        """
        data = {"angle": self.angle, "angle_deg": math.degrees(self.angle)}
        for axis, x in zip(("north", "east", "down"), self.direction, strict=True):
            data[f"direction_{axis}"] = float(x)
        data.update(measure=self.measure, value=self.value)
        data.update({f"choice_{name}": v for name, v in self.choices.items()})
        data.update(
            stationarity=self.stationarity,
            curvature=self.curvature,
            status=self.status,
            ideal_angle=self.ideal.angle,
            ideal_measure=self.ideal.measure,
            ideal_value=self.ideal.value,
            ideal_status=self.ideal.status,
            flown_status=self.flown_status,
            clearance=self.clearance,
            step=self.step,
            replays=self.replays,
        )
        return pd.Series(data, name="flown_direction")


class _Replays:
    """The measure of the replay at a plane angle, each angle flown once (cached)."""

    def __init__(self, scenario: Scenario, metric: str, simulate_kw: dict, failed) -> None:
        self.scenario, self.metric, self.kw, self.failed = scenario, metric, simulate_kw, failed
        self.flown: dict[object, tuple[float, object]] = {}

    def fly(self, avoidance):
        """``(value, trajectory)``; value NaN for a failed replay (:data:`FAILED`)."""
        key = avoidance if isinstance(avoidance, str) else float(avoidance)
        if key not in self.flown:
            traj = simulate(self.scenario.replace(avoidance=key, turn=None), **self.kw)
            m = traj.metrics()
            value = float(getattr(m, self.metric))
            if traj.status in self.failed or not m.maneuver_complete or not math.isfinite(value):
                value = math.nan
            self.flown[key] = (value, traj)
        return self.flown[key]

    def __call__(self, avoidance) -> float:
        return self.fly(avoidance)[0]


class _Objective(ca.Callback):
    """``(f(theta) - offset) / scale`` of the replays, with a central-difference Jacobian."""

    def __init__(self, name: str, replays: _Replays, offset: float, scale: float, step: float):
        ca.Callback.__init__(self)
        self.replays, self.offset, self.scale, self.step = replays, offset, scale, step
        self._slope = None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def eval(self, arg) -> list:
        return [(self.replays(float(arg[0])) - self.offset) / self.scale]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._slope = _Slope(name, self.replays, self.scale, self.step, opts)
        return self._slope


class _Slope(ca.Callback):
    """The Jacobian of :class:`_Objective`: ``(theta, f) -> f'(theta) / scale``."""

    def __init__(self, name: str, replays: _Replays, scale: float, step: float, opts) -> None:
        ca.Callback.__init__(self)
        self.replays, self.scale, self.step = replays, scale, step
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def eval(self, arg) -> list:
        slope = _derivatives(self.replays, float(arg[0]), self.step)[0]
        return [slope / self.scale]


def _derivatives(f, theta: float, step: float) -> tuple[float, float, bool]:
    """``f'`` and ``f''`` at ``theta`` by central differences, and whether a neighbour failed
    (then ``f'`` one-sided and ``f''`` NaN)."""
    lo, mid, hi = f(theta - step), f(theta), f(theta + step)
    if math.isfinite(lo) and math.isfinite(hi):
        return (hi - lo) / (2 * step), (hi - 2 * mid + lo) / step**2, False
    if math.isfinite(hi):
        return (hi - mid) / step, math.nan, True
    if math.isfinite(lo):
        return (mid - lo) / step, math.nan, True
    return math.nan, math.nan, True


def _check(scenario, measure, grid, step, simulate_kw) -> tuple[Scenario, int, float]:
    """Every input check of :func:`flown_direction`, before any replay."""
    check_instance("scenario", scenario, Scenario, "a Scenario")
    obstacle = scenario.single_obstacle("flown_direction()")
    if scenario.plane != "3d":
        raise InvalidParameterError(
            "scenario.plane",
            scenario.plane,
            'must be "3d": a planar maneuver has no plane to choose',
        )
    if is_moving(obstacle) or obstacle.pop_up_time is not None:
        raise InvalidParameterError(
            "scenario.obstacle",
            obstacle,
            "must be static and seen at the detection distance "
            "(the ideal geometry set beside the flown one is that encounter's)",
        )
    check_choice("measure", measure, FLOWN_MEASURES)
    grid = whole_number("grid", grid, minimum=4)
    step = real_number("step", step, positive=True, below=0.1)
    for key in _OWN_KEYWORDS:
        if key in simulate_kw:
            raise InvalidParameterError(
                key,
                simulate_kw[key],
                "flown_direction flies the geometric law of each plane "
                "on the scenario's vehicle.dynamics; set the vehicle in the scenario",
            )
    return resolve_radius(scenario), grid, step


def _encounter(scenario: Scenario) -> tuple[float, float, np.ndarray]:
    """Distance at detection, the obstacle's distance along the velocity there and its offset
    from the commanded line (what :func:`optimal_direction` takes)."""
    t = np.asarray(scenario.velocity) / scenario.speed
    rel = np.subtract(scenario.obstacle.center, scenario.start)
    q = rel - (rel @ t) * t
    miss = float(np.linalg.norm(q))
    if not (miss < scenario.r_sphere and rel @ t > 0):
        raise InvalidParameterError(
            "scenario",
            scenario.name or scenario.obstacle.center,
            "the commanded path clears "
            f"the avoidance sphere (miss distance {miss:g} m, r_sphere {scenario.r_sphere:g} "
            "m): no maneuver, no direction to choose",
        )
    dd = min(scenario.detection_distance, float(np.linalg.norm(rel)))
    return dd, scalar_call(effective_detection_distance, dd, miss)["distance"], q


def _unit(scenario: Scenario, measure: str) -> float:
    """The measure's natural unit: ``V**3 / R`` (Eq. 6.8 over an arc), ``V**2`` (energies per
    unit mass) or ``R / V`` (time)."""
    v, r = scenario.speed, scenario.r_sphere
    return {"lateral_energy": v**3 / r, "duration": r / v}.get(measure, v**2)


def _solve(f, start, f_start, spread, step, lower, upper) -> tuple[float, str]:
    """Ipopt over ``[lower, upper]`` from ``start``; the answer and Ipopt's status."""
    theta = ca.MX.sym("theta")
    objective = _Objective("flown_measure", f, f_start, spread, step)
    solver = ca.nlpsol(
        "flown_direction",
        "ipopt",
        {"x": theta, "f": objective(theta)},
        default_options("ipopt", IPOPT_DEFAULTS),
    )
    sol = solver(x0=start, lbx=lower, ubx=upper)
    status = solver.stats()["return_status"]
    answer = float(sol["x"])
    if not f(answer) <= f_start:  # NaN or worse: the grid's best stands, and the status says
        return start, status + "; grid point kept"
    return answer, status


def flown_direction(
    scenario: Scenario,
    measure: str = "lateral_energy",
    grid: int = 24,
    *,
    step: float = 1e-3,
    **simulate_kw,
) -> FlownDirection:
    """The avoidance plane angle that minimises a measure of the flown 3D maneuver (Ipopt).

    Parameters
    ----------
    scenario : Scenario
        A 3D single-obstacle encounter (``plane="3d"``, a static obstacle on the commanded
        path or off it, within the avoidance sphere's reach), whose ``vehicle.dynamics`` is
        flown: the ideal point mass, :class:`~ccm_opt.sim.dynamic_models.GravityPointMass` with or
        without drag, a lag, ... Its ``avoidance`` is replaced by each angle tried.
    measure : str, default "lateral_energy"
        A key of :data:`FLOWN_MEASURES`.
    grid : int, default 24
        Starting angles (at least 4), one per plane: for an obstacle off the path evenly over
        the half circle of directions that turn away from it (every plane that cuts the
        sphere, flown to the obstacle's far side), on the path over the whole circle (the
        angle then names the side). Ipopt starts from the best of them and searches within
        one grid spacing of it.
    step : float, default 1e-3
        Central-difference step [rad] of the derivatives (below 0.1).
    **simulate_kw
        Passed to :func:`~ccm_opt.sim.replay.simulate` (``dt``, ``t_final``, ``sensor``,
        ``abstol``, ...); ``abstol`` and ``reltol`` default to 1e-12 here. Not ``guidance``
        or ``form``.

    Returns
    -------
    FlownDirection

    Raises
    ------
    InvalidParameterError
        For something that is not a scenario, a field (naming ``scenario``), a planar
        scenario (naming ``scenario.plane``), a moving or pop-up obstacle (naming
        ``scenario.obstacle``), a commanded path that clears the sphere, a measure not in
        :data:`FLOWN_MEASURES`, a ``grid`` below 4, a ``step`` not in (0, 0.1), a
        ``guidance`` or ``form`` keyword, every check of ``simulate``, and a grid on which
        no replay completes a maneuver.
    TypeError
        For a keyword that neither ``simulate`` nor its integrator takes.

    Notes
    -----
    The cost is ``f(theta)``, the measure of ``simulate(scenario with avoidance=theta)``;
    a replay that fails (:data:`FAILED`, or no complete maneuver) counts as NaN, so the
    grid skips it and Ipopt's line search steps back from it. Off the path the replay turns
    to the obstacle's far side: ``theta`` and ``theta + pi`` fly the same maneuver, and the
    side flips where the obstacle's offset in the plane, ``h = -q . n(theta)``, changes
    sign. Under gravity that flip turns a climb into a dive, and ``f`` jumps there. So the
    search runs over the directions actually flown, ``|theta - theta_away| < pi / 2``
    (``theta_away`` the angle of ``-q``, turning straight away from the offset ``q``), on
    which ``f`` is continuous; its ends, ``h -> 0``, are the plane edges (kept ``2 h``
    inside, so that the differences never cross them). The status says when the answer
    is there: the measure still falls towards the plane in which the obstacle has no
    offset. A measure whose range over the grid is below 1e-9 of its natural unit
    (``V**3 / R``, ``V**2`` or ``R / V``) is flat: the status is ``"Flat"``, the answer the
    grid's first best (``potential_energy`` is 0 on every plane that stays below the line).

    Ipopt minimises ``(f(theta) - f(theta_0)) / S`` (``S`` the range of ``f`` over the grid,
    ``theta_0`` its best point) over ``theta_0 +- 2 pi / grid`` with limited-memory Hessians,
    the replay a ``casadi.Callback`` whose Jacobian is the central difference

    .. math:: f'(\\theta) \\approx \\frac{f(\\theta + h) - f(\\theta - h)}{2h}, \\qquad
              f''(\\theta) \\approx \\frac{f(\\theta + h) - 2 f(\\theta) + f(\\theta - h)}{h^2},

    the second giving the certificate at the answer. A replay is smooth in ``theta`` to its
    tolerances: the integrator's (1e-12 here) and the switches' (``event_tol``, 1e-10 s),
    a relative error ``eps`` of about 1e-10 in ``f``. The differences' error is
    ``eps |f| / h + h**2 |f'''| / 6`` for ``f'`` and ``eps |f| / h**2 + h**2 |f''''| / 12``
    for ``f''``: with ``h = 1e-3`` rad about 1e-7 and 1e-4 of ``|f|``, well above the
    noise and well below the scale on which ``f`` bends. The measures that are a peak over
    the output samples (``potential_energy``, ``kinetic_energy_lost``) carry the sampling
    error ``|d2 E/dt2| dt**2 / 8`` besides, which jumps as the peak moves from one sample to
    the next: a finer ``dt`` makes their derivatives cleaner.

    Physically: with the ideal point mass the replay flies the ideal geometry (to the
    integrator's tolerance), and the answer is :func:`optimal_direction`'s. Under gravity
    the vehicle trades speed for height, the same turn-rate command flies a tighter arc
    climbing and a wider one diving, and the two answers part; the fixed choices and the
    ideal one, flown on the same vehicle, measure by how much.

    Examples
    --------
    >>> import math
    >>> from ccm_opt import Obstacle, Scenario
    >>> from ccm_opt.studies.flown_plane import flown_direction
    >>> s = Scenario([0, 0, 0], [30, 0, 0], Obstacle([300, 12, -6]), 50.0, 150.0, plane="3d")
    >>> sol = flown_direction(s)   # the ideal point mass: the ideal answer, flown
    >>> round(math.degrees(sol.angle), 2), round(math.degrees(sol.ideal.angle), 2)
    (-116.57, -116.57)
    >>> sol.value <= min(sol.choices["up"], sol.choices["right"])
    True
    """
    scenario, grid, step = _check(scenario, measure, grid, step, simulate_kw)
    dd, along, q = _encounter(scenario)
    ideal = optimal_direction(
        scenario.speed,
        dd,
        scenario.r_sphere,
        along,
        q,
        measure=_IDEAL_MEASURE[measure],
        velocity=scenario.velocity,
    )
    f = _Replays(scenario, FLOWN_MEASURES[measure], {**_TOL, **simulate_kw}, FAILED)
    _, right, up = flight_frame(scenario.velocity)
    if float(np.linalg.norm(q)) > _ON_PATH_TOL * dd:  # the far side's half circle
        away = away_angle(q, right, up)
        spacing = math.pi / grid
        angles = away - math.pi / 2 + spacing * (np.arange(grid) + 0.5)
        lower, upper = away - math.pi / 2 + 2 * step, away + math.pi / 2 - 2 * step
    else:  # on the path: the angle names the side, every one of the circle
        spacing = 2 * math.pi / grid
        angles = np.linspace(-math.pi, math.pi, grid, endpoint=False)
        lower, upper = -math.inf, math.inf
    values = np.array([f(a) for a in angles])
    if not np.any(np.isfinite(values)):
        statuses = sorted({f.fly(float(a))[1].status for a in angles})
        raise InvalidParameterError(
            "scenario",
            scenario.name or scenario.obstacle.center,
            f"no plane of the grid flies a complete maneuver (statuses {statuses})",
        )
    best = int(np.nanargmin(values))
    start, f_start = float(angles[best]), float(values[best])
    spread = float(np.nanmax(values) - f_start)
    if spread <= _FLAT * _unit(scenario, measure):
        answer, status, scale = start, "Flat", 1.0
    elif f(start - step) >= f_start <= f(start + step):  # a minimum already, at the step
        answer, status, scale = start, "Minimal_At_Start", spread
    else:
        bracket = max(start - spacing, lower), min(start + spacing, upper)
        answer, status = _solve(f, start, f_start, spread, step, *bracket)
        scale = spread
    slope, curvature, edge = _derivatives(f, answer, step)
    if edge or min(answer - lower, upper - answer) < step:
        status += "; at a plane edge"
    elif abs(answer - start) > spacing - step:
        status += "; at the grid bracket"

    value, traj = f.fly(answer)
    n = np.asarray(traj.plan.avoid_direction, dtype=float)
    angle = plane_angle(n, right, up)
    choices = {name: f(a) for name, a in _FIXED}
    choices["away"] = f("away")
    choices["ideal"] = f(ideal.angle)
    flown = DirectionSolution(
        angle=angle,
        direction=n + 0.0,
        measure=measure,
        value=value,
        choices=choices,
        stationarity=abs(slope) / scale,
        curvature=curvature,
        status=status,
    )
    return FlownDirection(
        flown=flown,
        ideal=ideal,
        flown_status=traj.status,
        clearance=float(traj.metrics().clearance),
        step=step,
        replays=len(f.flown),
    )


_FIXED_CHOICES = (
    ("up", 0.0),
    ("right", math.pi / 2),
    ("down", math.pi),
    ("left", -math.pi / 2),
    ("away", "away"),
)
_ON_PATH = 1e-9  # relative offset below which the obstacle is on the path


@dataclass(frozen=True)
class FlownDirectionCurves:
    """The flown measure and clearance over the plane angle, for the vehicle and the ideal.

    Every angle ``x`` is the plane angle flown [deg] (0 up, 90 right), taken within 180 deg
    of ``middle``; a measure is NaN where its replay failed (:data:`FAILED`).

    Attributes
    ----------
    scenario : Scenario
        The encounter flown, its radius resolved.
    result : FlownDirection
        :func:`flown_direction` of the scenario and measure.
    middle : float
        The angle [rad] the curves are centred on: turning straight away from the obstacle's
        offset (0 for an obstacle on the path).
    vehicle, ideal : tuple of three ndarray
        ``(x, measure, clearance)`` over the planes flown, sorted by ``x``, on the scenario's
        vehicle and on the ideal point mass.
    ideal_optimum : tuple of (float, float)
        ``(x, clearance)`` of the ideal answer (``result.ideal.angle``) flown on the vehicle.
    point_mass_optimum : tuple of (float, float)
        ``(x, measure)`` of the ideal answer flown on the point mass.
    choices : tuple of (str, float, float)
        ``(name, x, result.choices[name])`` of the fixed choices up, right, down, left and
        away, flown on the vehicle.
    """

    scenario: Scenario
    result: FlownDirection
    middle: float
    vehicle: tuple
    ideal: tuple
    ideal_optimum: tuple
    point_mass_optimum: tuple
    choices: tuple


def _flown_angle(traj, right, up, commanded) -> float:
    """The plane angle the replay flew, from its plan's avoidance direction."""
    plan = traj.plan
    n = None if plan is None else getattr(plan, "avoid_direction", None)
    if n is None:
        return math.nan if isinstance(commanded, str) else float(commanded)
    return plane_angle(n, right, up)


def flown_direction_curves(
    scenario: Scenario,
    measure: str | None = None,
    *,
    result: FlownDirection | None = None,
    angles: int = 36,
    **simulate_kw,
) -> FlownDirectionCurves:
    """Fly the measure over the avoidance plane's angle, for the vehicle and the ideal.

    Parameters
    ----------
    scenario : Scenario
        A 3D single-obstacle encounter (``plane="3d"``, a static obstacle), whose
        ``vehicle.dynamics`` is flown, as in :func:`flown_direction`.
    measure : str, optional
        A key of :data:`FLOWN_MEASURES`; default the ``result``'s, else
        ``"lateral_energy"``.
    result : FlownDirection, optional
        :func:`flown_direction` of this scenario and measure, if computed already (it is
        computed otherwise).
    angles : int, default 36
        Planes flown for the curves (at least 4): over the half circle of directions that
        turn away from an obstacle off the path, over the whole circle for one on it.
    **simulate_kw
        Passed to :func:`~ccm_opt.sim.replay.simulate` for every replay (and to
        flown_direction); ``abstol`` and ``reltol`` default to 1e-12, as there.

    Returns
    -------
    FlownDirectionCurves

    Raises
    ------
    InvalidParameterError
        Naming ``scenario`` (not a scenario, or not a 3D one with one static obstacle),
        ``measure``, ``result`` (not a FlownDirection, or of another measure), ``angles``
        (below 4), ``guidance`` or ``form``, before any replay; and every check of
        flown_direction.

    Notes
    -----
    Off the path the replay turns to the obstacle's far side: ``theta`` and ``theta + pi``
    fly the same maneuver, and the planes flown are those within 90 deg of turning straight
    away from the obstacle's offset ``q`` (``theta_away = atan2(-q . right, -q . up)``).
    Each point is at the angle the replay flew (its plan's avoidance direction).

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario
    >>> from ccm_opt.studies.flown_plane import flown_direction_curves
    >>> s = Scenario([0, 0, 0], [30, 0, 0], Obstacle([300, 12, -6]), 50.0, 150.0, plane="3d")
    >>> curves = flown_direction_curves(s, angles=4)
    >>> len(curves.vehicle[0]), [name for name, _, _ in curves.choices]
    (4, ['up', 'right', 'down', 'left', 'away'])
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    if scenario.plane != "3d" or scenario.obstacle is None or is_moving(scenario.obstacle):
        raise InvalidParameterError(
            "scenario",
            scenario.name or scenario.plane,
            "must be a 3D encounter with one static obstacle",
        )
    if result is not None and not isinstance(result, FlownDirection):
        raise InvalidParameterError(
            "result", type(result).__name__, "must be a FlownDirection (flown_direction)"
        )
    if measure is None:
        measure = "lateral_energy" if result is None else result.measure
    check_choice("measure", measure, FLOWN_MEASURES)
    if result is not None and result.measure != measure:
        raise InvalidParameterError("result", result.measure, f"is not of the measure {measure}")
    angles = whole_number("angles", angles, minimum=4)
    for key in ("guidance", "form"):
        if key in simulate_kw:
            raise InvalidParameterError(
                key,
                simulate_kw[key],
                "the law is the geometric one of each plane, on the scenario's vehicle",
            )
    s = resolve_radius(scenario)
    if result is None:
        result = flown_direction(s, measure, **simulate_kw)
    kw = {**_TOL, **simulate_kw}
    metric = FLOWN_MEASURES[measure]
    ideal_s = s.replace(vehicle=dataclasses.replace(s.vehicle, dynamics=PointMass()))

    t = np.asarray(s.velocity, dtype=float) / s.speed
    rel = np.subtract(s.obstacle.center, s.start)
    q = rel - (rel @ t) * t
    _, right, up = flight_frame(s.velocity)
    if float(np.linalg.norm(q)) > _ON_PATH * float(np.linalg.norm(rel)):
        middle = away_angle(q, right, up)
        thetas = middle - math.pi / 2 + math.pi * (np.arange(angles) + 0.5) / angles
    else:
        middle = 0.0
        thetas = np.linspace(-math.pi, math.pi, angles + 1)

    def fly(case, avoidance):
        """(angle flown [deg], measure or NaN, clearance) of one replay."""
        traj = simulate(case.replace(avoidance=avoidance, turn=None), **kw)
        m = traj.metrics()
        value = float(getattr(m, metric))
        if traj.status in FAILED or not m.maneuver_complete or not math.isfinite(value):
            value = math.nan
        flown = _flown_angle(traj, right, up, avoidance)
        x = middle + math.remainder(flown - middle, 2 * math.pi)
        if not isinstance(avoidance, str) and abs(x - middle) > math.pi - 1e-9:
            x = float(avoidance)  # on the path: +-180 deg, kept at the end it was asked for
        return math.degrees(x), value, float(m.clearance)

    def curve(case):
        x, f, c = (np.array(v) for v in zip(*(fly(case, float(a)) for a in thetas), strict=True))
        order = np.argsort(x, kind="stable")
        return x[order], f[order], c[order]

    vehicle, ideal = curve(s), curve(ideal_s)
    x_ideal, _, c_ideal = fly(s, float(result.ideal.angle))
    x_pm, f_pm, _ = fly(ideal_s, float(result.ideal.angle))
    choices = tuple((name, fly(s, a)[0], result.choices[name]) for name, a in _FIXED_CHOICES)
    return FlownDirectionCurves(
        s, result, middle, vehicle, ideal, (x_ideal, c_ideal), (x_pm, f_pm), choices
    )
