"""The reactive guidance law of the collision cone method, as a state machine (Ch. 4).

The vehicle cruises on its commanded straight trajectory until it detects the obstacle
(distance ``<= dd`` while closing, Eq. 4.16). At detection the collision-cone test decides
whether the commanded path enters the avoidance zone; if it does, the law flies three regions
and returns to cruise:

======  =====================================  ==========================================
region  turn                                   ends when (tested on the vehicle's state)
======  =====================================  ==========================================
0       none (cruise)                          distance to the obstacle falls to ``dd``
1       radius R2, away from the obstacle      range rate rises through 0 (tangent point)
2       radius r_sphere, the other way         distance to the path falls below ``ell``
3       radius R2, away again                  commanded heading regained (or, with
                                               ``transition="distance"``, the distance to
                                               the obstacle back at ``dd``, Sec. 5.1)
4       none (rejoined)                        --
======  =====================================  ==========================================

The two transition rules (:data:`~ccm_opt.sim.guidance.base.TRANSITIONS`) end region 3 at the
same point of the three-arc maneuver (:func:`~ccm_opt.sim.guidance.base.distance_transition`
derives it): on the commanded line, with the commanded heading, a detection distance past the
obstacle.

The ``"sharp"`` variant (Eq. 4.1) jumps the heading by ``alpha`` onto the tangent of the
avoidance circle (region 1 straight), follows the circle (region 2) and comes back along the
mirrored tangent (region 3 straight) with a jump back onto the commanded heading.

Plane of motion
---------------
The maneuver is planar. The plane is spanned by the commanded direction ``t`` and a unit
*avoidance direction* ``n`` perpendicular to it (towards the side away from the obstacle);
the velocity turns about the plane normal ``b = t x n`` at the rate V / radius (Eq. 4.7), so
the commanded acceleration is ``omega x v`` with a turn-rate vector ``omega = +-(V/rho) b``.
The horizontal plane (heading changes, Table 1) and the vertical plane (elevation changes,
Table 2) differ only in ``n``; a general avoidance plane is the same code with another ``n``:
the geometric 3D form of a ``plane="3d"`` scenario, whose ``n`` comes from its ``avoidance``
(:func:`ccm_opt.models.frames.avoidance_direction`). Because the velocity turns about a fixed
axis, no direction of flight is singular. The thesis's own 3D form (Eqs. 5.1-5.5, coupled
heading and elevation rates) is :class:`ccm_opt.sim.guidance.thesis_form.ThesisGuidance`.

An obstacle off the plane is met where the plane cuts its avoidance sphere: a circle of radius
``sqrt(r_sphere**2 - p**2)`` (``p`` the out-of-plane offset) around the obstacle's projection,
so the three-arc geometry (with its off-path R2, NOTES) keeps the distance to the center equal
to ``r_sphere`` at the closest point.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from ..._casadi import columns_call, doctests, scalar_call, symbolic
from ..._validation import implements, real_number
from ...errors import InvalidParameterError
from ...models.frames import avoidance_direction
from ...models.geometry import (
    cone_angles,
    lateral_acceleration,
    sharp_maneuver,
    sharp_turn_point,
    three_arc_point,
    turn_rate,
)
from ...models.geometry import maneuver as three_arc_maneuver
from ...models.kinematics import (
    heading_elevation,
    range_rate,
    rotate_about_axis,
    turn_acceleration,
    velocity_ned,
)
from ...optimize.direction import optimal_direction
from ..vehicles import VehicleDynamics
from .base import (
    TRANSITIONS,
    Event,
    GuidanceBase,
    ManeuverPlan,
    ParameterLayout,
    Region,
    RegionLaw,
    _on_collision,
    arc_centers_rows,
    detection_time,
    distance_transition,
    region_laws,
    settle_velocity,
    straight_law,
    within_detection,
)
from .signals import SIGNALS, guidance_signals
from .vector3 import _dot3, _rows_cross3, _rows_dot3

__all__ = [
    "MANEUVERS",
    "ON_PATH_TOL",
    "ReactiveGuidance",
    "plan_about",
    "plan_maneuver",
    "planar_signals",
    "plane_frame",
    "planned_path",
    "plans_about",
    "reference_path",
    "turn_command",
]

MANEUVERS = ("curvature", "sharp")
"""Maneuver variants: the three arcs of Ch. 4, or the sharp turn of Eq. 4.1."""

ON_PATH_TOL = 1e-9
"""Relative lateral offset (over the distance to the centre) below which the obstacle counts as
on the commanded path at detection, and the scenario's ``turn`` side is taken."""


def plane_frame(scenario) -> tuple[np.ndarray, np.ndarray]:
    """Commanded direction and reference side of the scenario's plane of motion (Eq. 3.8).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    tangent : ndarray (3,)
        Unit commanded direction.
    side : ndarray (3,)
        Unit vector perpendicular to it in the plane of the maneuver: the right of the
        heading (horizontal plane) or the up side of the elevation (vertical plane), as
        :data:`~ccm_opt.models.kinematics.velocity_ned` of heading + 90 deg or elevation + 90 deg;
        for ``plane="3d"`` the avoidance direction of the scenario's ``avoidance``
        (:func:`~ccm_opt.models.frames.avoidance_direction` from the start).

    Examples
    --------
    >>> from ccm_opt.sim.guidance import plane_frame
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> t, side = plane_frame(thesis_scenario(2))
    >>> [round(float(x), 6) + 0.0 for x in side]
    [0.707107, 0.0, -0.707107]
    """
    if scenario.plane == "3d" and scenario.avoidance == "optimal":
        key = (
            scenario.velocity,
            scenario.start,
            scenario.obstacle.center,
            float(scenario.r_sphere),
            scenario.detection_distance,
        )
        tangent, side = _optimal_frame(*key)
    elif scenario.plane == "3d":
        key = (scenario.velocity, scenario.avoidance, scenario.start, scenario.obstacle.center)
        tangent, side = _avoidance_frame(*key)
    else:
        tangent, side = _plane_frame(tuple(scenario.velocity), scenario.plane)
    return tangent.copy(), side.copy()


@functools.lru_cache(maxsize=256)
def _avoidance_frame(velocity, avoidance, start, center) -> tuple[np.ndarray, np.ndarray]:
    vel = np.asarray(velocity, dtype=float)
    return vel / np.linalg.norm(vel), avoidance_direction(vel, avoidance, start, center)


@functools.lru_cache(maxsize=256)
def _optimal_frame(velocity, start, center, r_sphere, dd) -> tuple[np.ndarray, np.ndarray]:
    """The plane of least lateral energy for this encounter (:func:`optimal_direction`); the
    ``"away"`` plane when the straight path clears the sphere (no maneuver to choose)."""
    vel = np.asarray(velocity, dtype=float)
    tangent = vel / np.linalg.norm(vel)
    rel = np.subtract(center, start)
    q = rel - (rel @ tangent) * tangent
    if float(np.linalg.norm(q)) >= r_sphere or dd <= float(np.linalg.norm(q)):
        return tangent, avoidance_direction(vel, "away", start, center)
    along = math.sqrt(dd**2 - float(q @ q))
    sol = optimal_direction(float(np.linalg.norm(vel)), dd, r_sphere, along, q, velocity=vel)
    return tangent, np.asarray(sol.direction, dtype=float)


@functools.lru_cache(maxsize=256)
def _plane_frame(velocity: tuple, plane: str) -> tuple[np.ndarray, np.ndarray]:
    vel = np.asarray(velocity, dtype=float)
    chi, gamma = heading_elevation(vel)
    tangent = vel / np.linalg.norm(vel)
    if plane == "horizontal":
        side = velocity_ned(1.0, chi + math.pi / 2, 0.0)
    else:
        side = velocity_ned(1.0, chi, gamma + math.pi / 2)
    return tangent, side


def plan_maneuver(scenario, position, velocity, maneuver: str = "curvature", time: float = 0.0):
    """Decide the maneuver at detection, from the vehicle's position and velocity.

    Parameters
    ----------
    scenario : Scenario
        The scenario (obstacle, r_sphere, plane, turn preference).
    position, velocity : array_like (3,)
        The vehicle's state at detection.
    maneuver : {"curvature", "sharp"}
        The variant.
    time : float, default 0
        Time of detection [s], recorded in the plan.

    Returns
    -------
    ManeuverPlan
        With ``needed=False`` when the collision-cone test finds the path clear.

    Notes
    -----
    The obstacle seen in the plane of motion has along-path distance ``d``, offset ``h``
    against the turn and out-of-plane offset ``p``; the plane cuts the avoidance sphere in a
    circle of radius ``r = sqrt(R_sphere**2 - p**2)``, and the curvature maneuver is that of
    :data:`~ccm_opt.models.geometry.maneuver` for ``(V, sqrt(d**2 + h**2), r, h)``: Eq. 4.8 and its
    off-path form. The turn is away from the obstacle's side; an obstacle on the path is
    avoided on the scenario's ``turn`` side.

    Examples
    --------
    >>> from ccm_opt.sim.guidance import plan_maneuver
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> s = thesis_scenario(1)
    >>> plan = plan_maneuver(s, [150 - 75 / 2**0.5, 150 - 75 / 2**0.5, 10], s.velocity)
    >>> round(plan.r2, 6), [round(float(a), 4) for a in plan.a_lat]
    (31.25, [57.6, 36.0, 57.6])
    """
    if maneuver not in MANEUVERS:
        raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
    center = scenario.obstacle.position(time)
    return plan_about(scenario, position, velocity, maneuver, time, center, scenario.r_sphere)


def plan_about(
    scenario, position, velocity, maneuver, time, center, r_sphere, turn=None, needed=None
):
    """The three arcs (or the sharp turn) around a static sphere, from a state at detection.

    The geometry of :func:`plan_maneuver` around a given centre and radius: the obstacle
    itself for :func:`plan_maneuver`, a virtual obstacle for a moving one
    (:func:`~ccm_opt.sim.guidance.intruder.plan_intruder`).

    Parameters
    ----------
    scenario : Scenario
        The scenario (plane of motion and turn preference).
    position, velocity : array_like (3,)
        The vehicle's state at detection.
    maneuver : {"curvature", "sharp"}
        The variant.
    time : float
        Time of detection [s].
    center : array_like (3,)
        Centre of the sphere to fly around [m].
    r_sphere : float
        Its radius [m].
    turn : {-1, +1}, optional
        The avoidance direction ``n`` as a multiple of the plane's ``side``
        (:func:`plane_frame`): forced, even towards the sphere's side (an offset ``h < 0``,
        the off-path geometry holds for ``-r < h < r``). Default: away from the centre's
        side, on the path the scenario's ``turn`` side.
    needed : bool, optional
        Overrides the collision-cone test of the straight path against the sphere (a law
        that decides on another test, e.g. in relative velocity). Default: that test. A
        sphere whose centre is ``r_sphere`` or more from the maneuver's plane does not
        cut it, and the plan is then not needed whatever is asked (the straight path, in
        that plane, already clears it; the cone test says so by itself).

    Returns
    -------
    ManeuverPlan
        With ``needed=False`` when the straight path clears the sphere.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.planar import plan_about
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> s = thesis_scenario(3)
    >>> plan = plan_about(s, [0, 0, 0], [30, 0, 0], "curvature", 0.0, [100, 0, 0], 50.0)
    >>> round(plan.r2, 6), plan.needed  # Eq. 4.8: (100**2 - 50**2) / (2 * 50)
    (75.0, True)
    """
    return plans_about(
        [scenario],
        np.asarray(position, dtype=float)[None],
        np.asarray(velocity, dtype=float)[None],
        [maneuver],
        [time],
        np.asarray(center, dtype=float)[None],
        [r_sphere],
        turns=None if turn is None else [turn],
        needed=None if needed is None else [needed],
    )[0]


def plans_about(
    scenarios, positions, velocities, maneuvers, times, centers, r_spheres, turns=None, needed=None
) -> list[ManeuverPlan]:
    """:func:`plan_about` of many states at detection at once, one plan per row.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Each row's scenario (plane of motion and turn preference).
    positions, velocities, centers : array_like (N, 3)
        Each row's state at detection and the centre of its sphere [m, m/s, m].
    maneuvers : sequence of {"curvature", "sharp"}
        Each row's variant.
    times, r_spheres : sequence of float
        Each row's time of detection [s] and sphere radius [m].
    turns : sequence of {-1, +1, None}, optional
        Each row's forced avoidance direction (:func:`plan_about`'s ``turn``).
    needed : sequence of {bool, None}, optional
        Each row's override of the collision-cone test (:func:`plan_about`'s ``needed``).

    Returns
    -------
    list of ManeuverPlan
        Row ``k``'s is :func:`plan_about` of row ``k``'s arguments, bit for bit.

    Notes
    -----
    Every row is computed with the single plan's operations: vector arithmetic by columns in
    the exported C's order (:mod:`~ccm_opt.sim.guidance.vector3`; a square is a product, as
    the C writes it), and the geometry's formulas by a serial map of their CasADi functions
    (:func:`~ccm_opt._casadi.columns_call`), which evaluates each column as one call does. A
    row's plan therefore does not depend on the others: :func:`plan_about` is this function
    of one row, and the lockstep engine plans all the cases that detect together in one call.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.planar import plans_about
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> s = thesis_scenario(3)
    >>> plans = plans_about([s, s], [[0, 0, 0]] * 2, [[30, 0, 0]] * 2, ["curvature"] * 2,
    ...                     [0.0, 0.0], [[100, 0, 0], [100, 0, 0]], [50.0, 60.0])
    >>> [round(p.r2, 6) for p in plans]  # Eq. 4.8: (100**2 - r**2) / (2 r)
    [75.0, 53.333333]
    """
    pos = np.array(positions, dtype=float).reshape(-1, 3)
    vel = np.array(velocities, dtype=float).reshape(-1, 3)
    center = np.array(centers, dtype=float).reshape(-1, 3)
    rs = np.array(r_spheres, dtype=float).reshape(-1)
    k = len(pos)
    speed = np.sqrt(_rows_dot3(vel, vel))
    tangent = vel / speed[:, None]
    side = np.array([plane_frame(s)[1] for s in scenarios]).reshape(-1, 3)
    side = side - tangent * _rows_dot3(side, tangent)[:, None]  # the velocity is commanded
    side /= np.sqrt(_rows_dot3(side, side))[:, None]
    rel = center - pos
    dist = np.sqrt(_rows_dot3(rel, rel))
    cone = columns_call(cone_angles, k, ("miss_distance", "time_to_closest"), pos, vel, center, rs)
    miss = cone["miss_distance"]
    cone_says = _on_collision(miss, cone["time_to_closest"], rs)
    lateral = _rows_dot3(rel, side)
    towards = np.array([-1.0 if s.turn in ("left", "down") else 1.0 for s in scenarios])
    sign = np.where(np.abs(lateral) > ON_PATH_TOL * dist, -np.copysign(1.0, lateral), towards)
    if turns is not None:
        sign = np.array([g if t is None else float(t) for g, t in zip(sign, turns, strict=True)])
    n = sign[:, None] * side
    b = _rows_cross3(tangent, n)
    along, h, p = _rows_dot3(rel, tangent), -_rows_dot3(rel, n), _rows_dot3(rel, b)
    need = (
        cone_says
        if needed is None
        else np.array(
            [c if w is None else bool(w) for c, w in zip(cone_says, needed, strict=True)]
        )
    )
    # a sphere that does not reach the maneuver's plane: nothing to fly around
    need = need & (np.abs(p) < rs)
    r_eff = np.sqrt(np.where(need, rs * rs - p * p, np.nan))
    dd_eff = np.sqrt(np.maximum(dist * dist - p * p, 0.0))
    maneuvers = np.asarray(maneuvers)
    arcs = {}
    for kind, fn, names in (
        ("curvature", three_arc_maneuver, ("duration", "a_lat", "r2", "chi1", "delta", "ell")),
        ("sharp", sharp_maneuver, ("alpha", "ell", "duration")),
    ):
        rows = np.flatnonzero(need & (maneuvers == kind))
        if rows.size:
            out = columns_call(
                fn, rows.size, names, speed[rows], dd_eff[rows], r_eff[rows], h[rows]
            )
            arcs.update(
                {int(r): (kind, {m: out[m][j] for m in names}) for j, r in enumerate(rows)}
            )
    # every needed row's radii, turn rates and arc centres, by the same serial maps
    rows = np.array(sorted(arcs), dtype=np.int64)
    radius = np.full((rows.size, 3), math.inf)
    radius[:, 1] = r_eff[rows]
    curved = np.array([arcs[int(r)][0] == "curvature" for r in rows], dtype=bool)
    if curved.any():
        r2_ = np.array([arcs[int(r)][1]["r2"] for r in rows[curved]], dtype=float)
        radius[curved, 0] = radius[curved, 2] = r2_
    finite = np.isfinite(radius)
    rates = np.zeros(radius.shape)
    if rows.size:
        rates[finite] = columns_call(
            turn_rate,
            int(finite.sum()),
            ("turn_rate",),
            np.repeat(speed[rows], 3)[finite.ravel()],
            radius[finite],
        )["turn_rate"]
    a_mid = np.full(rows.size, math.nan)
    if (~curved).any():
        a_mid[~curved] = columns_call(
            lateral_acceleration,
            int((~curved).sum()),
            ("a_lat",),
            speed[rows[~curved]],
            r_eff[rows[~curved]],
        )["a_lat"]
    centers = arc_centers_rows(
        pos[rows], tangent[rows], n[rows], dd_eff[rows], r_eff[rows], h[rows]
    )
    at = {int(r): q for q, r in enumerate(rows)}
    plans = []
    for j in range(k):
        common = dict(
            maneuver=str(maneuvers[j]),
            needed=bool(need[j]),
            detection_time=float(times[j]),
            detection_point=pos[j].copy(),
            detection_distance=float(dist[j]),
            tangent=tangent[j].copy(),
            avoid_direction=n[j].copy(),
            normal=b[j].copy(),
            along=float(along[j]),
            offset=float(h[j]),
            out_of_plane=float(p[j]),
            miss_distance=float(miss[j]),
        )
        if j not in at:
            plans.append(_unneeded(common))
            continue
        q = at[j]
        kind, m = arcs[j]
        row = dict(r_effective=float(r_eff[j]), dd_effective=float(dd_eff[j]), centers=centers[q])
        plans.append(_arcs(common, row, kind, m, radius[q], rates[q], float(a_mid[q])))
    return plans


def _unneeded(common: dict) -> ManeuverPlan:
    """The plan of a straight path that clears the sphere: no arcs."""
    nan, nan3 = math.nan, np.full(3, np.nan)
    return ManeuverPlan(
        **common,
        r_effective=nan,
        dd_effective=nan,
        r2=nan,
        chi1=nan,
        delta=nan,
        ell=nan,
        alpha=nan,
        radius=nan3,
        duration=nan3.copy(),
        a_lat=nan3.copy(),
        centers=np.full((3, 3), np.nan),
        laws=(),
    )


def _arcs(common: dict, row: dict, kind: str, m: dict, radius, rates, a_mid) -> ManeuverPlan:
    """The plan of the three arcs (or the sharp turn) of one row: its geometry ``m``, the
    regions' ``radius`` and turn ``rates`` (0 straight), the sharp turn's lateral
    acceleration ``a_mid`` in region 2."""
    if kind == "curvature":
        duration, a_lat = m["duration"], m["a_lat"]
        r2_, chi1, delta, ell = (float(m[k]) for k in ("r2", "chi1", "delta", "ell"))
        alpha = math.nan
        signals = [("range_rate", +1, 0.0), ("path_offset", -1, ell), ("heading_offset", +1, 0.0)]
        names = ["tangent point", "leave avoidance circle", "commanded heading regained"]
        signs = [1.0, -1.0, 1.0]
    else:
        alpha, ell, duration = float(m["alpha"]), float(m["ell"]), m["duration"]
        a_lat = np.array([0.0, a_mid, 0.0])
        r2_ = chi1 = delta = math.nan
        signals = [("range_rate", +1, 0.0), ("path_offset", -1, ell), ("path_offset", -1, 0.0)]
        names = ["tangent point", "leave avoidance circle", "commanded path reached"]
        signs = [0.0, -1.0, 0.0]
    signed = [s * r for s, r in zip(signs, rates.tolist(), strict=True)]
    laws = region_laws(common["normal"], signed, radius, duration, signals, names)
    return ManeuverPlan(
        **common,
        **row,
        r2=float(r2_),
        chi1=float(chi1),
        delta=float(delta),
        ell=float(ell),
        alpha=float(alpha),
        radius=radius.copy(),
        duration=np.array(duration, dtype=float),
        a_lat=np.array(a_lat, dtype=float),
        laws=laws,
    )


PLANAR_PARAMETERS = ParameterLayout(
    ("obstacle_center", 3),
    ("detection_distance", 1),
    ("path_origin", 3),
    ("avoid_direction", 3),
    ("ell", 1),
)
"""The planar law's signal parameters, by name (:meth:`ReactiveGuidance.signal_parameters`):
the obstacle's centre and the path's origin relative to the segment's start, ``dd`` (or the
distance of detection under the distance rule), the avoidance direction and ``ell``."""

_PLANAR_SIGNAL_IN = [("state", 6), ("parameters", PLANAR_PARAMETERS.size)]


@symbolic([("state", 6), ("parameters", 3)], [("acceleration", (3, 1))])
def turn_command(x, omega):
    """The planar law's command: the acceleration ``omega x v`` of its turn (Eqs. 3.6, 4.7).

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[position, velocity]`` of the point mass [m, m/s].
    parameters : array_like, shape (..., 3)
        Turn-rate vector ``omega`` of the region [rad/s] (zero in straight flight).

    Returns
    -------
    ndarray, shape (..., 3)
        :data:`~ccm_opt.models.kinematics.turn_acceleration` of the velocity.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.planar import turn_command
    >>> turn_command([0, 0, 0, 30, 0, 0], [0, 0, 0.6])
    array([ 0., 18.,  0.])
    """
    return turn_acceleration.casadi(x[3:6], omega)


@symbolic(_PLANAR_SIGNAL_IN, list(SIGNALS))
def planar_signals(x, q):
    """The planar law's switching signals of a state, with its parameter vector (Sec. 4.2).

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[position, velocity]`` [m, m/s].
    parameters : array_like, shape (..., 11)
        ``[obstacle centre (3), dd, path origin (3), avoidance direction n (3), ell]``, the
        vector :meth:`ReactiveGuidance.signal_parameters` lays out.

    Returns
    -------
    detection, range_rate, path_offset, heading_offset : float or ndarray
        As in :data:`~ccm_opt.sim.guidance.signals.guidance_signals`.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.planar import planar_signals
    >>> q = [100, 0, 0, 75.0, 0, 0, 0, 0, 1, 0, 4.0]
    >>> [round(float(s), 4) for s in planar_signals([0, 10, 0, 30, 0, 0], q)]
    [25.4988, -29.8511, 6.0, 0.0]
    """
    p = PLANAR_PARAMETERS.unpack(q)
    return guidance_signals.casadi(
        x[0:3],
        x[3:6],
        p["obstacle_center"],
        p["detection_distance"],
        p["path_origin"],
        p["avoid_direction"],
        p["ell"],
    )


class ReactiveGuidance(GuidanceBase):
    """The CCM guidance law as a state machine driven by the vehicle's state (Sec. 4.2).

    Parameters
    ----------
    scenario : Scenario
        The encounter, with a numeric ``r_sphere`` (:func:`~ccm_opt.sim.scenario.resolve_radius`).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The variant.
    dynamics : VehicleDynamics, optional
        The vehicle model commanded; default the scenario's ``vehicle.dynamics``. The law
        commands an acceleration (``command_size`` 3).
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends (Sec. 5.1, :data:`~ccm_opt.sim.guidance.base.TRANSITIONS`): the
        commanded heading regained (for the sharp turn, the commanded path reached, then its
        jump back onto the commanded heading), or the distance to the obstacle back at the
        distance of detection, where the vehicle takes the commanded direction
        (:func:`~ccm_opt.sim.guidance.base.settle_velocity`). For this law both end on the
        commanded line (:func:`~ccm_opt.sim.guidance.base.distance_transition`).
    anticipate : bool, default False
        Anticipate the vehicle's response (Sec. 7.1): with a model that has an effective
        delay ``lead`` (:mod:`~ccm_opt.sim.dynamic_models`), plan the maneuver from the point the
        vehicle reaches a lead after detection, ``p + lead v``, and end every region a lead
        early (``RegionLaw.lead``). The ideal point mass has no lead: the same replay.
    margin : float, default 0
        Plan the arcs on a sphere ``margin`` metres wider than ``r_sphere`` [m], >= 0 and
        finite, while the replay still judges the flight against ``r_sphere``: the planning
        margin that makes a vehicle which cannot fly the arcs exactly keep the sphere
        (:func:`~ccm_opt.sim.keeping.keep_sphere` finds the least one by shooting).

    Notes
    -----
    The simulator asks :meth:`law` what to command and which signal ends the current region,
    integrates until that signal crosses zero (or samples it, for a discrete guidance loop),
    and calls :meth:`switch` with the time and the state there. Nothing in the law depends on
    a precomputed schedule: the plan is computed from the state at detection, and every
    switch is a condition on the state. It implements :class:`~ccm_opt.sim.guidance.base.
    Guidance`.

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.sim.guidance.planar import ReactiveGuidance
    >>> g = ReactiveGuidance(thesis.scenario(1))
    >>> g.law().signal, int(g.region)
    ('detection', 0)
    """

    command = turn_command
    signals = planar_signals

    def __init__(
        self,
        scenario,
        maneuver: str = "curvature",
        dynamics=None,
        transition: str = "heading",
        anticipate: bool = False,
        margin: float = 0.0,
    ) -> None:
        if maneuver not in MANEUVERS:
            raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
        if transition not in TRANSITIONS:
            raise InvalidParameterError(
                "transition", transition, f"must be one of {list(TRANSITIONS)}"
            )
        scenario.single_obstacle(type(self).__name__)
        dynamics = scenario.vehicle.dynamics if dynamics is None else dynamics
        if not implements(dynamics, VehicleDynamics) or dynamics.command_size != 3:
            raise InvalidParameterError(
                "dynamics", dynamics, "must be a VehicleDynamics taking an acceleration (3)"
            )
        if not isinstance(anticipate, bool):
            raise InvalidParameterError("anticipate", anticipate, "must be True or False")
        self.margin = real_number("margin", margin, nonneg=True)
        self.dynamics = dynamics
        self.scenario = scenario
        self.maneuver = maneuver
        # the vehicle's effective delay, anticipated (0 for the ideal point mass)
        self.lead = float(dynamics.lead) if anticipate else 0.0
        self.transition = transition
        self.region = Region.CRUISE
        self.plan: ManeuverPlan | None = None
        self.origin = np.asarray(scenario.start, dtype=float)
        self.tangent = plane_frame(scenario)[0]
        self._time = 0.0
        # a sensor (not the law's own test) detects (:meth:`use_sensor`): a detection at or
        # inside r_sphere is then refused a plan (Cannot_Avoid); the law's own late
        # detections (a slow guidance loop) fly today's plan
        self.sensed = False

    @functools.cached_property
    def _cruise_guess(self) -> float:
        """The straight flight's time to detection (:func:`~ccm_opt.sim.guidance.base.
        detection_time`), which sizes the cruise's horizon: asked only by a cruise."""
        return detection_time(self.scenario)

    def use_sensor(self, sensor) -> None:
        """Told the sensor before the flight: a rated sensor, or a pop-up obstacle (which
        only the sensor's test sees appear), detects for the law instead of its own signal.

        Parameters
        ----------
        sensor : SensorModel
            The replay's sensor.
        """
        self.sensed = not sensor.ideal or bool(self.scenario.obstacle.pop_up_time)

    def initial_state(self) -> np.ndarray:
        """The vehicle's state in the commanded flight at the start."""
        return self.dynamics.initial_state(self.scenario.start, self.scenario.velocity)

    def command_parameters(self) -> np.ndarray:
        """Turn-rate vector of the current region, the parameter of :data:`turn_command`."""
        return np.asarray(self.law().turn_rate, dtype=float)

    def law(self) -> RegionLaw:
        """The law of the current region."""
        if self.region in (Region.REGION1, Region.REGION2, Region.REGION3):
            return self.plan.laws[self.region - 1]
        waiting = self.region == Region.CRUISE and self.plan is None
        return straight_law(self.region, self.plan, self._cruise_guess if waiting else math.inf)

    def signal_parameters(self, origin=None) -> np.ndarray:
        """The parameters of :data:`planar_signals`, positions relative to ``origin``.

        ``[obstacle centre, dd, path origin, avoidance direction n, ell]``; the obstacle's
        position is read through its motion model at the time of the last switch. In region
        3 under the distance rule the ``dd`` slot holds the distance of detection, the
        threshold of :func:`~ccm_opt.sim.guidance.base.distance_transition`.
        """
        base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        n = np.zeros(3) if self.plan is None else self.plan.avoid_direction
        center = self.scenario.obstacle.position(self._time)
        dd = self.scenario.detection_distance
        if self.region == Region.REGION3 and self.transition == "distance":
            dd = self.plan.detection_distance
        return PLANAR_PARAMETERS.pack(
            obstacle_center=center - base,
            detection_distance=dd,
            path_origin=self.origin - base,
            avoid_direction=n,
            ell=self.law().ell,
        )

    def detects(self, state) -> bool:
        """Detection test on a state: within dd and closing on the obstacle (Eq. 4.16)."""
        pos, vel = np.asarray(state[:3]), self.dynamics.velocity(state)
        center = self.scenario.obstacle.position(self._time)
        near = within_detection(np.linalg.norm(pos - center), self.scenario.detection_distance)
        return bool(near and scalar_call(range_rate, pos, vel, center)["range_rate"] < 0)

    def _decide(self, position, velocity, time: float) -> ManeuverPlan:
        """The plan at detection (:func:`plan_maneuver`; a law for moving obstacles
        overrides it), on the sphere widened by the planning ``margin``."""
        return type(self)._decide_many([self], [position], [velocity], [time])[0]

    @classmethod
    def _decide_many(cls, laws, positions, velocities, times) -> list[ManeuverPlan]:
        """:meth:`_decide` of several laws of this class at once (:func:`plans_about`, every
        row as one plan is made); a subclass with a plan of its own plans case by case."""
        if cls._decide is not ReactiveGuidance._decide:
            return [
                law._decide(p, v, t)
                for law, p, v, t in zip(laws, positions, velocities, times, strict=True)
            ]
        return plans_about(
            [law.scenario for law in laws],
            positions,
            velocities,
            [law.maneuver for law in laws],
            times,
            [law.scenario.obstacle.position(t) for law, t in zip(laws, times, strict=True)],
            [law.scenario.r_sphere + law.margin for law in laws],
        )

    def _plan_from(self, time: float, state) -> ManeuverPlan:
        """The plan decided at ``(time, state)`` (:meth:`_decide`), a lead ahead if any."""
        return type(self)._plans_from([self], [time], [state])[0]

    @classmethod
    def _plans_from(cls, laws, times, states) -> list[ManeuverPlan]:
        """:meth:`_plan_from` of several laws of this class at once (:meth:`_decide_many`)."""
        vels = [law.dynamics.velocity(x) for law, x in zip(laws, states, strict=True)]
        # the vehicle answers the first turn a lead late, a lead further on: the maneuver is
        # planned from there, and each region ends a lead early
        ahead = [
            x[:3] + law.lead * v if law.lead else x[:3]
            for law, x, v in zip(laws, states, vels, strict=True)
        ]
        when = [float(t) + law.lead for law, t in zip(laws, times, strict=True)]
        plans = cls._decide_many(laws, ahead, vels, when)
        return [
            dataclasses.replace(
                plan, laws=tuple(dataclasses.replace(r, lead=law.lead) for r in plan.laws)
            )
            if law.lead
            else plan
            for law, plan in zip(laws, plans, strict=True)
        ]

    def _begin(self, time: float, state, name: str) -> tuple[Event, np.ndarray]:
        """Start the maneuver of :attr:`plan` (needed) at ``(time, state)``: region 1."""
        if self.transition == "distance":
            laws = self.plan.laws
            laws = (*laws[:2], distance_transition(laws[2]))
            self.plan = dataclasses.replace(self.plan, laws=laws)
        old, self.region = int(self.region), Region.REGION1
        jump = self.plan.alpha if self.maneuver == "sharp" else 0.0
        if jump:
            state[3:6] = rotate_about_axis(state[3:6], self.plan.normal, jump)
        return Event(float(time), name, old, 1, float(jump)), state

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """Apply the end of the current region at ``(time, state)``.

        Returns
        -------
        event : Event
            The switch.
        state : ndarray
            The state after it (the velocity turned by the sharp turn's jumps).
        """
        return type(self).switch_many([self], [time], [state])[0]

    @classmethod
    def switch_many(cls, laws, times, states) -> list[tuple[Event, np.ndarray]]:
        """:meth:`switch` of several laws of this class at once (the arguments and result of
        :meth:`~ccm_opt.sim.guidance.base.GuidanceBase.switch_many`): the detections among
        them planned together (:meth:`_plans_from`), each other switch on its own."""
        states = [np.array(x, dtype=float) for x in states]
        out: list = [None] * len(laws)
        planned = []
        for k, (law, t, x) in enumerate(zip(laws, times, states, strict=True)):
            law._time = float(t)
            if law.region == Region.CRUISE and not law._inside(t, x):
                planned.append(k)
            else:
                out[k] = law._end_region(t, x)
        if planned:
            plans = cls._plans_from(
                [laws[k] for k in planned],
                [times[k] for k in planned],
                [states[k] for k in planned],
            )
            for k, plan in zip(planned, plans, strict=True):
                out[k] = laws[k]._detected(times[k], states[k], plan)
        return out

    def _inside(self, time: float, state) -> bool:
        """Whether a sensor detected the obstacle at or inside ``r_sphere`` (a late sensor:
        Eq. 4.8 has no arcs; the law's own late detections fly today's plan)."""
        center = self.scenario.obstacle.position(float(time))
        return self.sensed and bool(np.linalg.norm(center - state[:3]) <= self.scenario.r_sphere)

    def _detected(self, time: float, state, plan: ManeuverPlan) -> tuple[Event, np.ndarray]:
        """Detection at ``(time, state)`` with the plan decided there: region 1, or on."""
        self.plan = plan
        if not plan.needed:
            return Event(float(time), "detection (path clear)", 0, 0), state
        return self._begin(time, state, "detection")

    def _end_region(self, time: float, state) -> tuple[Event, np.ndarray]:
        """Every switch but a planned detection (:meth:`switch_many`)."""
        old = self.region
        if old == Region.CRUISE:  # detected inside r_sphere: no arcs
            plan = plan_about(
                self.scenario,
                state[:3],
                self.dynamics.velocity(state),
                self.maneuver,
                float(time),
                self.scenario.obstacle.position(float(time)),
                self.scenario.r_sphere,
                needed=False,
            )
            self.plan = dataclasses.replace(plan, needed=True, feasible=False)
            return Event(float(time), "detection (inside the avoidance sphere)", 0, 0), state
        if old in (Region.REGION1, Region.REGION2):
            self.region = Region(old + 1)
            return Event(float(time), self.plan.laws[old - 1].end_event, old, old + 1), state
        if old == Region.REGION3:
            self.region = Region.REJOINED
            jump = 0.0
            if self.transition == "distance":  # Sec. 5.1: settle on the commanded direction
                plan = self.plan
                state[3:6], jump = settle_velocity(state[3:6], plan.tangent, plan.avoid_direction)
            elif self.maneuver == "sharp":
                vel = state[3:6]
                plan = self.plan
                jump = -math.atan2(_dot3(vel, plan.avoid_direction), _dot3(vel, plan.tangent))
                state[3:6] = rotate_about_axis(vel, self.plan.normal, jump)
            return Event(float(time), self.plan.laws[2].end_event, 3, 4, float(jump)), state
        raise InvalidParameterError("region", int(old), "has no end condition")

    def flown(self, states, regions) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and the commanded turn-rate vector of each region, at samples (N, 3)."""
        table = np.zeros((5, 3))
        if self.plan is not None and self.plan.needed:
            for law in self.plan.laws:
                table[law.region] = law.turn_rate
        velocity = self.dynamics.velocity(np.asarray(states).T).T
        return velocity, table[regions]

    def status(self, t_final: float, failed: bool) -> list[tuple[str, str]]:
        """``Simulation_Incomplete`` when ``t_final`` came before the rejoin (and nothing
        else failed)."""
        plan = self.plan
        if plan is not None and plan.needed and not plan.laws:
            return [
                (
                    "Cannot_Avoid",
                    f"detected at {plan.detection_distance:.6g} m from the "
                    f"obstacle's centre, within r_sphere {self.scenario.r_sphere:g} m: no "
                    f"three-arc maneuver (Eq. 4.8 needs a detection distance above r_sphere); "
                    f"flown straight",
                )
            ]
        if self.region != Region.REJOINED and not failed:
            return [
                (
                    "Simulation_Incomplete",
                    f"t_final={t_final:g} s came before the rejoin "
                    f"(still in region {int(self.region)})",
                )
            ]
        return []

    def review(self, trajectory) -> list[tuple[str, str]]:
        """What the vehicle model cannot fly of the plan: ``(code, detail)`` pairs.

        A vehicle that declares its largest lateral acceleration
        (``lateral_acceleration_max``, as the bank-to-turn
        :class:`~ccm_opt.sim.dynamic_models.CoordinatedTurn`: ``g sqrt(n_max**2 - 1)``, 4.90 g
        for ``n_max = 5``) below the plan's peak is ``A_Max_Exceeded`` with both numbers; a
        vehicle that declares it turns only in the horizontal plane
        (``horizontal_turns_only``) given a maneuver in another plane is ``Cannot_Avoid``.
        The replay judges the rest from the samples.
        """
        plan, found = self.plan, []
        if plan is None or not plan.needed or not plan.laws:
            return found
        limit = self.dynamics.lateral_acceleration_max
        peak = float(np.max(plan.a_lat))
        if peak > limit * (1 + 1e-9):
            found.append(
                (
                    "A_Max_Exceeded",
                    f"the plan turns at up to {peak:.6g} m/s^2, beyond the {limit:.6g} m/s^2 "
                    f"the vehicle's model can fly ({type(self.dynamics).__name__})",
                )
            )
        vertical = abs(float(plan.normal[2])) < 1.0 - 1e-9  # the turn's axis is not down
        if self.dynamics.horizontal_turns_only and vertical:
            found.append(
                (
                    "Cannot_Avoid",
                    f"the vehicle's model ({type(self.dynamics).__name__}) turns "
                    f"only in the horizontal plane: a maneuver about the axis "
                    f"{np.round(plan.normal, 6).tolist()} is not flown",
                )
            )
        return found


def reference_path(scenario, t, maneuver: str = "curvature"):
    """Closed-form position of the whole flight at the times ``t`` (circles and lines).

    The vehicle flies its commanded line to the exact detection point, then the exact arcs of
    :data:`~ccm_opt.models.geometry.three_arc_point` (or
    :data:`~ccm_opt.models.geometry.sharp_turn_point`),
    then the commanded line again. This is the reference the simulator is checked against;
    the simulator itself never uses it.

    Parameters
    ----------
    scenario : Scenario
        The encounter.
    t : array_like
        Times [s].
    maneuver : {"curvature", "sharp"}
        The variant.

    Returns
    -------
    position : ndarray (N, 3)
        NED positions [m].
    region : ndarray (N,) of int
        Region at each time.
    plan : ManeuverPlan or None
        The plan at the exact detection, or None when the path never comes within dd.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.sim.guidance import reference_path
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> pos, region, plan = reference_path(thesis_scenario(1), [0.0, 20.0])
    >>> np.round(pos[0], 9).tolist(), region.tolist()
    ([0.0, 0.0, 10.0], [0, 4])
    """
    if maneuver not in MANEUVERS:
        raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    start = np.asarray(scenario.start, dtype=float)
    vel = np.asarray(scenario.velocity, dtype=float)
    straight = start + np.outer(t, vel)
    t_det = detection_time(scenario)
    if not math.isfinite(t_det):
        return straight, np.zeros(t.shape, dtype=int), None
    plan = plan_maneuver(scenario, start + t_det * vel, vel, maneuver, t_det)
    pos, region = planned_path(scenario, plan, t, maneuver)
    return pos, region, plan


def planned_path(scenario, plan, t, maneuver: str = "curvature"):
    """Closed-form position of a flight that follows a plan (the line, its arcs, the line).

    The commanded line, the plan's arcs from its detection point (or the line again if no
    maneuver is needed), then the commanded line.

    Parameters
    ----------
    scenario : Scenario
        The encounter (start and commanded velocity).
    plan : ManeuverPlan or None
        A plan (:func:`plan_maneuver`, or against a moving obstacle
        :func:`~ccm_opt.sim.guidance.intruder.plan_intruder`).
    t : array_like
        Times [s].
    maneuver : {"curvature", "sharp"}
        The variant.

    Returns
    -------
    position : ndarray (N, 3)
        NED positions [m].
    region : ndarray (N,) of int
        Region at each time.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.planar import planned_path
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> pos, region = planned_path(thesis_scenario(1), None, [1.0])
    >>> region.tolist()
    [0]
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    start = np.asarray(scenario.start, dtype=float)
    vel = np.asarray(scenario.velocity, dtype=float)
    if plan is None or not plan.needed:
        return start + np.outer(t, vel), np.zeros(t.shape, dtype=int)
    point = three_arc_point if maneuver == "curvature" else sharp_turn_point
    s = scenario.speed * (t - plan.detection_time)
    xy, _, region = point(s, plan.dd_effective, plan.r_effective, plan.offset)
    xy = np.reshape(xy, (-1, 2))
    pos = (
        plan.detection_point
        + np.outer(xy[:, 0], plan.tangent)
        + np.outer(xy[:, 1], plan.avoid_direction)
    )
    return pos, np.asarray(region, dtype=int).reshape(-1)


__test__ = doctests(globals())
