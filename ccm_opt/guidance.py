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
3       radius R2, away again                  commanded heading regained
4       none (rejoined)                        --
======  =====================================  ==========================================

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
(:func:`ccm_opt.avoidance.avoidance_direction`). Because the velocity turns about a fixed
axis, no direction of flight is singular. The thesis's own 3D form (Eqs. 5.1-5.5, coupled
heading and elevation rates) is :class:`ccm_opt.guidance3d.ThesisGuidance`.

An obstacle off the plane is met where the plane cuts its avoidance sphere: a circle of radius
``sqrt(r_sphere**2 - p**2)`` (``p`` the out-of-plane offset) around the obstacle's projection,
so the three-arc geometry (with its off-path R2, NOTES) keeps the distance to the centre equal
to ``r_sphere`` at the closest point.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import numpy as np

from . import signals
from ._symbolic import doctests
from .avoidance import avoidance_direction
from .errors import InvalidParameterError
from .geometry import (
    arc_centers,
    collision_cone,
    lateral_acceleration,
    sharp_maneuver,
    sharp_turn_point,
    three_arc_point,
    turn_rate,
)
from .geometry import maneuver as three_arc_maneuver
from .kinematics import heading_elevation, range_rate, velocity_ned
from .signals import (
    SIGNALS,
    _scalar_call,
    guidance_signals,
    planar_rhs,
    rotate_about_axis,
    turn_acceleration,
)

__all__ = [
    "MANEUVERS",
    "SIGNALS",
    "Event",
    "ManeuverPlan",
    "ReactiveGuidance",
    "Region",
    "RegionLaw",
    "closest_approach_time",
    "guidance_signals",
    "plan_maneuver",
    "planar_rhs",
    "plane_frame",
    "reference_path",
    "rotate_about_axis",
    "turn_acceleration",
]

MANEUVERS = ("curvature", "sharp")
"""Maneuver variants: the three arcs of Ch. 4, or the sharp turn of Eq. 4.1."""


_ON_PATH_TOL = 1e-9  # relative lateral offset below which the obstacle counts as on the path


class Region(enum.IntEnum):
    """Regions of the maneuver (Fig. 10): 0 cruise, 1-3 the three parts, 4 rejoined."""

    CRUISE = 0
    REGION1 = 1
    REGION2 = 2
    REGION3 = 3
    REJOINED = 4


@dataclass(frozen=True)
class Event:
    """A region switch of the guidance law.

    Attributes
    ----------
    time : float
        Time of the switch [s].
    name : str
        What happened (``"detection"``, ``"tangent point"``, ...).
    region_from, region_to : int
        Region before and after.
    heading_jump : float
        Instantaneous turn of the velocity at the switch, positive towards the avoidance
        direction [rad] (only the sharp turn has jumps).
    """

    time: float
    name: str
    region_from: int
    region_to: int
    heading_jump: float = 0.0


@dataclass(frozen=True)
class RegionLaw:
    """What the guidance law commands in one region, and what ends the region.

    Attributes
    ----------
    region : int
        The region (see :class:`Region`).
    turn_rate : tuple of 3 float
        Turn-rate vector ``omega`` [rad/s]; the commanded acceleration is ``omega x v``.
    radius : float
        Radius of the arc [m] (inf when straight).
    signal : str or None
        Name in :data:`SIGNALS` of the state function that ends the region, or None.
    direction : int
        +1 when the region ends as the signal rises through 0, -1 when it falls through 0.
    ell : float
        Threshold passed to the ``path_offset`` signal [m].
    predicted_duration : float
        Closed-form duration [s]; used only to size the integration horizon.
    end_event : str
        Name of the event that ends the region.
    """

    region: int
    turn_rate: tuple[float, float, float]
    radius: float
    signal: str | None
    direction: int
    ell: float
    predicted_duration: float
    end_event: str


@dataclass(frozen=True)
class ManeuverPlan:
    """The maneuver the law decides on at detection, from the vehicle's state (Sec. 4.2).

    Attributes
    ----------
    maneuver : str
        ``"curvature"`` or ``"sharp"``.
    needed : bool
        Result of the collision-cone test: does the commanded path enter the avoidance zone?
    detection_time : float
        Time of detection [s].
    detection_point : ndarray (3,)
        Position at detection [m].
    detection_distance : float
        Distance to the obstacle centre at detection [m] (dd, or less when the start is
        already inside it).
    tangent, avoid_direction, normal : ndarray (3,)
        Commanded direction ``t``, avoidance direction ``n`` and plane normal ``b = t x n``.
    along, offset, out_of_plane : float
        Obstacle position relative to the detection point: along ``t``, against ``n`` (the
        off-path offset h of NOTES), along ``b`` [m].
    miss_distance : float
        Distance of the commanded path from the centre [m].
    r_effective, dd_effective : float
        Avoidance-circle radius and detection distance in the plane of the maneuver [m].
    r2, chi1, delta, ell, alpha : float
        Geometry (Eqs. 4.8, 4.17-4.19; alpha of Eq. 4.1, NaN for the curvature maneuver, and
        ``r2, chi1, delta`` NaN for the sharp turn). ``ell`` is the threshold of region 2.
    radius, duration, a_lat : ndarray (3,)
        Radius [m], closed-form duration [s] and lateral acceleration [m/s^2] of each region.
    centers : ndarray (3, 3)
        Centres of the three arcs (rows; the middle one is the obstacle's projection) [m].
    laws : tuple of RegionLaw
        Laws of regions 1, 2, 3 (empty when no maneuver is needed).
    """

    maneuver: str
    needed: bool
    detection_time: float
    detection_point: np.ndarray
    detection_distance: float
    tangent: np.ndarray
    avoid_direction: np.ndarray
    normal: np.ndarray
    along: float
    offset: float
    out_of_plane: float
    miss_distance: float
    r_effective: float
    dd_effective: float
    r2: float
    chi1: float
    delta: float
    ell: float
    alpha: float
    radius: np.ndarray
    duration: np.ndarray
    a_lat: np.ndarray
    centers: np.ndarray
    laws: tuple[RegionLaw, ...]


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
        :data:`~ccm_opt.kinematics.velocity_ned` of heading + 90 deg or elevation + 90 deg;
        for ``plane="3d"`` the avoidance direction of the scenario's ``avoidance``
        (:func:`~ccm_opt.avoidance.avoidance_direction` from the start).

    Examples
    --------
    >>> from ccm_opt.guidance import plane_frame
    >>> from ccm_opt.scenario import thesis_scenario
    >>> t, side = plane_frame(thesis_scenario(2))
    >>> [round(float(x), 6) + 0.0 for x in side]
    [0.707107, 0.0, -0.707107]
    """
    if scenario.plane == "3d":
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
    :data:`~ccm_opt.geometry.maneuver` for ``(V, sqrt(d**2 + h**2), r, h)``: Eq. 4.8 and its
    off-path form. The turn is away from the obstacle's side; an obstacle on the path is
    avoided on the scenario's ``turn`` side.

    Examples
    --------
    >>> from ccm_opt.guidance import plan_maneuver
    >>> from ccm_opt.scenario import thesis_scenario
    >>> s = thesis_scenario(1)
    >>> plan = plan_maneuver(s, [150 - 75 / 2**0.5, 150 - 75 / 2**0.5, 10], s.velocity)
    >>> round(plan.r2, 6), [round(float(a), 4) for a in plan.a_lat]
    (31.25, [57.6, 36.0, 57.6])
    """
    if maneuver not in MANEUVERS:
        raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
    pos = np.asarray(position, dtype=float)
    vel = np.asarray(velocity, dtype=float)
    center = np.asarray(scenario.obstacle.center, dtype=float)
    rs = scenario.r_sphere
    speed = float(np.linalg.norm(vel))
    tangent = vel / speed
    _, side = plane_frame(scenario)
    side = side - tangent * float(side @ tangent)  # the velocity at detection is commanded
    side /= np.linalg.norm(side)
    rel = center - pos
    dist = float(np.linalg.norm(rel))
    _, _, miss, t_close = _scalar_call(collision_cone, pos, vel, center, rs)
    lateral = float(rel @ side)
    if abs(lateral) > _ON_PATH_TOL * dist:
        n = -math.copysign(1.0, lateral) * side
    else:
        n = -side if scenario.turn in ("left", "down") else side
    b = np.cross(tangent, n)
    along, h, p = float(rel @ tangent), -float(rel @ n), float(rel @ b)
    needed = bool(t_close > 0 and miss < rs)
    nan3 = np.full(3, np.nan)
    common = dict(
        maneuver=maneuver,
        needed=needed,
        detection_time=float(time),
        detection_point=pos,
        detection_distance=dist,
        tangent=tangent,
        avoid_direction=n,
        normal=b,
        along=along,
        offset=h,
        out_of_plane=p,
        miss_distance=float(miss),
    )
    if not needed:
        nan = math.nan
        return ManeuverPlan(
            **common, r_effective=nan, dd_effective=nan, r2=nan, chi1=nan, delta=nan,
            ell=nan, alpha=nan, radius=nan3, duration=nan3, a_lat=nan3,
            centers=np.full((3, 3), np.nan), laws=(),
        )  # fmt: skip
    r_eff = math.sqrt(rs**2 - p**2)
    dd_eff = math.sqrt(max(dist**2 - p**2, 0.0))
    w = np.reshape(_scalar_call(arc_centers, dd_eff, r_eff, h), (3, 2))  # maneuver frame
    centers = pos + np.outer(w[:, 0], tangent) + np.outer(w[:, 1], n)
    straight = math.inf
    if maneuver == "curvature":
        _, _, _, duration, a_lat, r2_, chi1, delta, ell, _, _ = _maneuver_values(
            speed, dd_eff, r_eff, h
        )
        radius = np.array([r2_, r_eff, r2_])
        alpha = math.nan
        signals = [("range_rate", +1, 0.0), ("path_offset", -1, ell), ("heading_offset", +1, 0.0)]
        names = ["tangent point", "leave avoidance circle", "commanded heading regained"]
        signs = [1.0, -1.0, 1.0]
    else:
        alpha, _, ell, _, duration, _, _ = _scalar_call(sharp_maneuver, speed, dd_eff, r_eff, h)
        a_lat = np.array([0.0, _scalar_call(lateral_acceleration, speed, r_eff)[0], 0.0])
        r2_ = chi1 = delta = math.nan
        radius = np.array([straight, r_eff, straight])
        signals = [("range_rate", +1, 0.0), ("path_offset", -1, ell), ("path_offset", -1, 0.0)]
        names = ["tangent point", "leave avoidance circle", "commanded path reached"]
        signs = [0.0, -1.0, 0.0]
    rates = [0.0 if math.isinf(r) else _scalar_call(turn_rate, speed, r)[0] for r in radius]
    laws = tuple(
        RegionLaw(
            region=k + 1,
            turn_rate=tuple(float(x) + 0.0 for x in signs[k] * rates[k] * b),
            radius=float(radius[k]),
            signal=signals[k][0],
            direction=signals[k][1],
            ell=float(signals[k][2]),
            predicted_duration=float(duration[k]),
            end_event=names[k],
        )
        for k in range(3)
    )
    return ManeuverPlan(
        **common, r_effective=r_eff, dd_effective=dd_eff, r2=float(r2_), chi1=float(chi1),
        delta=float(delta), ell=float(ell), alpha=float(alpha), radius=radius,
        duration=np.asarray(duration, dtype=float), a_lat=a_lat, centers=centers, laws=laws,
    )  # fmt: skip


def _maneuver_values(speed, dd, rs, h):
    """:data:`~ccm_opt.geometry.maneuver` with its vector outputs as numpy arrays."""
    return tuple(_scalar_call(three_arc_maneuver, speed, dd, rs, h))


def _straight_law(region, plan, cruise_guess) -> RegionLaw:
    """The law of straight flight: cruise waiting for detection, or flying on after it."""
    waiting = region == Region.CRUISE and plan is None
    return RegionLaw(
        region=int(region),
        turn_rate=(0.0, 0.0, 0.0),
        radius=math.inf,
        signal="detection" if waiting else None,
        direction=-1,
        ell=0.0,
        predicted_duration=cruise_guess if waiting else math.inf,
        end_event="detection" if waiting else "",
    )


class ReactiveGuidance:
    """The CCM guidance law as a state machine driven by the vehicle's state (Sec. 4.2).

    Parameters
    ----------
    scenario : Scenario
        The encounter.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The variant.

    Notes
    -----
    The simulator asks :meth:`law` what to command and which signal ends the current region,
    integrates until that signal crosses zero (or samples it, for a discrete guidance loop),
    and calls :meth:`switch` with the time and the state there. Nothing in the law depends on
    a precomputed schedule: the plan is computed from the state at detection, and every
    switch is a condition on the state.

    Examples
    --------
    >>> from ccm_opt.guidance import ReactiveGuidance
    >>> from ccm_opt.scenario import thesis_scenario
    >>> g = ReactiveGuidance(thesis_scenario(1))
    >>> g.law().signal, int(g.region)
    ('detection', 0)
    """

    dynamics = "planar"
    signals = SIGNALS

    def __init__(self, scenario, maneuver: str = "curvature") -> None:
        if maneuver not in MANEUVERS:
            raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
        self.scenario = scenario
        self.maneuver = maneuver
        self.region = Region.CRUISE
        self.plan: ManeuverPlan | None = None
        self.origin = np.asarray(scenario.start, dtype=float)
        self.tangent = plane_frame(scenario)[0]
        self._cruise_guess = _detection_time(scenario)

    def initial_state(self) -> np.ndarray:
        """``[start, velocity]`` of the commanded flight."""
        return np.concatenate([self.scenario.start, self.scenario.velocity])

    def rhs_parameters(self) -> np.ndarray:
        """Turn-rate vector of the current region, the parameter of :data:`planar_rhs`."""
        return np.asarray(self.law().turn_rate, dtype=float)

    def law(self) -> RegionLaw:
        """The law of the current region."""
        if self.region in (Region.REGION1, Region.REGION2, Region.REGION3):
            return self.plan.laws[self.region - 1]
        return _straight_law(self.region, self.plan, self._cruise_guess)

    def signal_parameters(self) -> np.ndarray:
        """Inputs of :data:`guidance_signals` after the state: centre, dd, origin, n, ell."""
        n = np.zeros(3) if self.plan is None else self.plan.avoid_direction
        return np.concatenate(
            [
                self.scenario.obstacle.center,
                [self.scenario.detection_distance],
                self.origin,
                n,
                [self.law().ell],
            ]
        )

    def detects(self, state) -> bool:
        """Detection test on a state: within dd and closing on the obstacle (Eq. 4.16)."""
        pos, vel = np.asarray(state[:3]), np.asarray(state[3:6])
        center = self.scenario.obstacle.center
        near = np.linalg.norm(pos - center) <= self.scenario.detection_distance
        return bool(near and range_rate(pos, vel, center) < 0)

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """Apply the end of the current region at ``(time, state)``.

        Returns
        -------
        event : Event
            The switch.
        state : ndarray (6,)
            The state after it (the velocity turned by the sharp turn's jumps).
        """
        state = np.array(state, dtype=float)
        old = self.region
        if old == Region.CRUISE:
            self.plan = plan_maneuver(self.scenario, state[:3], state[3:6], self.maneuver, time)
            if not self.plan.needed:
                return Event(float(time), "detection (path clear)", 0, 0), state
            self.region = Region.REGION1
            jump = self.plan.alpha if self.maneuver == "sharp" else 0.0
            if jump:
                state[3:6] = rotate_about_axis(state[3:6], self.plan.normal, jump)
            return Event(float(time), "detection", 0, 1, float(jump)), state
        if old in (Region.REGION1, Region.REGION2):
            self.region = Region(old + 1)
            return Event(float(time), self.plan.laws[old - 1].end_event, old, old + 1), state
        if old == Region.REGION3:
            self.region = Region.REJOINED
            jump = 0.0
            if self.maneuver == "sharp":
                vel = state[3:6]
                jump = -math.atan2(vel @ self.plan.avoid_direction, vel @ self.plan.tangent)
                state[3:6] = rotate_about_axis(vel, self.plan.normal, jump)
            return Event(float(time), self.plan.laws[2].end_event, 3, 4, float(jump)), state
        raise InvalidParameterError("region", int(old), "has no end condition")


def _detection_time(scenario) -> float:
    """Closed-form time at which the commanded straight flight comes within dd (inf: never)."""
    key = (scenario.start, scenario.velocity, scenario.obstacle.center, scenario.r_sphere)
    return _encounter(*key, scenario.detection_distance)[0]


def closest_approach_time(scenario) -> float:
    """Time to the closest point of approach of the commanded straight flight [s].

    Parameters
    ----------
    scenario : Scenario
        The encounter.

    Returns
    -------
    float
        Time from the start [s]; negative when the obstacle is already behind
        (:data:`~ccm_opt.geometry.collision_cone`).

    Examples
    --------
    >>> from ccm_opt.guidance import closest_approach_time
    >>> from ccm_opt.scenario import thesis_scenario
    >>> round(closest_approach_time(thesis_scenario(3)), 6)  # 200 m at 30 m/s
    6.666667
    """
    key = (scenario.start, scenario.velocity, scenario.obstacle.center, scenario.r_sphere)
    return _encounter(*key, scenario.detection_distance)[1]


@functools.lru_cache(maxsize=1024)
def _encounter(start, velocity, center, r_sphere, dd) -> tuple[float, float]:
    _, _, miss, t_close = _scalar_call(collision_cone, start, velocity, center, r_sphere)
    speed = float(np.linalg.norm(velocity))
    if np.linalg.norm(np.subtract(center, start)) <= dd and t_close > 0:
        return 0.0, t_close
    if t_close > 0 and miss < dd:
        return t_close - math.sqrt(dd**2 - miss**2) / speed, t_close
    return math.inf, t_close


def reference_path(scenario, t, maneuver: str = "curvature"):
    """Closed-form position of the whole flight at the times ``t`` (circles and lines).

    The vehicle flies its commanded line to the exact detection point, then the exact arcs of
    :data:`~ccm_opt.geometry.three_arc_point` (or :data:`~ccm_opt.geometry.sharp_turn_point`),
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
    >>> from ccm_opt.guidance import reference_path
    >>> from ccm_opt.scenario import thesis_scenario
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
    t_det = _detection_time(scenario)
    if not math.isfinite(t_det):
        return straight, np.zeros(t.shape, dtype=int), None
    plan = plan_maneuver(scenario, start + t_det * vel, vel, maneuver, t_det)
    if not plan.needed:
        return straight, np.zeros(t.shape, dtype=int), plan
    point = three_arc_point if maneuver == "curvature" else sharp_turn_point
    s = scenario.speed * (t - t_det)
    xy, _, region = point(s, plan.dd_effective, plan.r_effective, plan.offset)
    xy = np.reshape(xy, (-1, 2))
    pos = (
        plan.detection_point
        + np.outer(xy[:, 0], plan.tangent)
        + np.outer(xy[:, 1], plan.avoid_direction)
    )
    return pos, np.asarray(region, dtype=int).reshape(-1), plan


# the symbolic functions re-exported from .signals run their examples there
__test__ = {k: v for k, v in doctests(globals()).items() if k not in signals.__all__}
