"""The classical collision-cone guidance law against a moving obstacle (Chakravarthy and Ghose).

The comparison for the thesis's CCM against an intruder. Seen from the vehicle, the avoidance
sphere (radius ``r_sphere``) around the obstacle's *current* position subtends a cone; a
collision is coming when the relative velocity ``w = v - u`` (vehicle minus obstacle) lies
inside it (:data:`~ccm_opt.models.cone.collision_cone`). At detection the law decides, from the
reachable headings (:func:`reachable_track`), the track to turn to: the first one on its side
that the turn at ``a_lat`` followed by straight flight keeps clear of the sphere, where ``w``
lies on the cone's edge. It turns to it, holds the edge until the closest approach, and returns
to the commanded line:

======  ========================================  ========================================
region  command (``|a_lat| <= a_max``, ``a ⊥ v``)  ends when (an event on the state)
======  ========================================  ========================================
0       none (cruise)                             distance to the obstacle falls to ``dd``
                                                  (then: on a collision course?)
1       a turn at ``a_lat`` about the axis of     the planned track reached: the turn
        the side chosen at detection              remaining falls through 0
2       hold the edge (feedback on the miss       closest approach: the range rate rises
        distance, zero on the edge)               through 0
3       pursuit of the commanded line, the cone   the line regained: offset and heading
        kept as a barrier                         error below ``1e-7`` (settled there)
4       none (rejoined)                           --
======  ========================================  ========================================

When no track on its side keeps the sphere (a detection too late for ``a_lat``), the law flies
the reachable track that passes farthest from the obstacle, straight through region 2, and
says so: ``Cannot_Keep_Sphere``, with the shortfall.

Every quantity is one CasADi expression of the state ``[position, velocity, time]`` and the
region's parameters (:data:`cone_command`, :data:`cone_signals`); the replay locates each
switch as an event. In a plane (``plane="horizontal"`` or ``"vertical"``) the line of sight is
projected on the plane and the sphere is cut by it (radius ``sqrt(r_sphere**2 - p**2)``, ``p``
the obstacle's constant offset from the plane); for ``plane="3d"`` the geometry is spatial.

Usage: ``simulate(scenario, guidance=ConeGuidance(scenario))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..._casadi import doctests, scalar_call, symbolic
from ..._validation import real_number, vector3
from ...errors import InvalidParameterError
from ...models.cone import collision_cone
from ...models.kinematics import turn_rate_vector
from ..obstacles import next_prediction_change
from ..scenario import resolve_radius
from ..vehicles import PointMass
from .base import (
    TANGENT_TOL,
    Event,
    GuidanceBase,
    ManeuverPlan,
    ParameterLayout,
    Region,
    RegionLaw,
    closest_approach_time,
    detection_time,
    settle_velocity,
    within_detection,
)
from .intruder import _same_velocity
from .planar import plane_frame

__all__ = [
    "CAPTURE_TOL",
    "CLOSING_TOL",
    "ConeGuidance",
    "ReachableTrack",
    "cone_command",
    "cone_signals",
    "reachable_track",
]

CAPTURE_TOL = 1e-7
"""Region 3 ends (the line regained) when ``(|y| / dd)**2 + |v/V - t|**2`` falls below
``CAPTURE_TOL**2``: ``y`` the offset from the commanded line, ``t`` its direction. A tenth of
:data:`~ccm_opt.sim.trajectory.SETTLE_TOL`, so that the flight is settled after it."""

CLOSING_TOL = 1e-9
"""Where a region that ends with the track reached hands over to the hold: while closing,
``r . w > CLOSING_TOL |r| |w|`` (the line of sight and the relative velocity less than
``90 deg - 1e-9 rad`` apart, a test relative to the encounter's own time scale ``|r| / |w|``
that rounding, some ``1e-16`` of it, cannot decide); else the closest approach is passed, and
the return starts."""

CONE_COMMAND_PARAMETERS = ParameterLayout(
    ("center_at_zero", 3),
    ("velocity", 3),
    ("radius", 1),
    ("plane_normal", 3),
    ("turn_axis", 3),
    ("a_lat", 1),
    ("a_max", 1),
    ("gain", 1),
    ("path_origin", 3),
    ("tangent", 3),
    ("lookahead", 1),
    ("turn_weight", 1),
    ("hold_weight", 1),
    ("return_weight", 1),
    ("return_axis", 3),
)
"""The cone law's command parameters, by name (:data:`cone_command`): the obstacle's motion
relative to the segment's start, the sphere, the plane, the turn's axis and acceleration, the
gain, the commanded line, and one weight per region (1 in force, 0 otherwise)."""
_N_COMMAND = CONE_COMMAND_PARAMETERS.size
CONE_SIGNAL_PARAMETERS = ParameterLayout(
    ("center_at_zero", 3),
    ("velocity", 3),
    ("radius", 1),
    ("plane_normal", 3),
    ("detection_distance", 1),
    ("path_origin", 3),
    ("tangent", 3),
    ("target", 3),
    ("return_axis", 3),
)
"""The cone law's signal parameters, by name (:data:`cone_signals`)."""
_N_SIGNAL = CONE_SIGNAL_PARAMETERS.size
_SIGNALS = ["detection", "turn_remaining", "range_rate", "capture"]
_TINY = 1e-12
_HOLD_FLOOR = 0.05  # the hold's authority floor: |P_v n_w|**2 + _HOLD_FLOOR**2
_SAMPLES = 1024  # reachable tracks sampled over half a turn (0.18 deg apart)


def _geometry(x, c0, u, radius, b):
    """Line of sight (projected on the plane of normal ``b``; ``b = 0`` in 3D) and its cone."""
    pos, vel, t = x[0:3], x[3:6], x[6]
    r = c0 + u * t - pos
    r = r - ca.dot(r, b) * b
    w = vel - u
    ww = ca.fmax(ca.dot(w, w), _TINY)
    cross = ca.cross(r, w)
    miss2 = ca.dot(cross, cross) / ww
    t_cpa = ca.dot(r, w) / ww
    return pos, vel, r, w, ww, miss2, t_cpa


@symbolic([("state", 7), ("parameters", _N_COMMAND)], [("acceleration", (3, 1))])
def cone_command(x, q):
    """The cone law's acceleration in each region (a reading of Chakravarthy and Ghose 1998).

    Parameters
    ----------
    state : array_like, shape (..., 7)
        ``[position, velocity, time]`` [m, m/s, s] (the point mass with its clock).
    parameters : array_like, shape (..., 29)
        ``[c0 (3), u (3), r_sphere (1), b (3), n0 (3), a_lat (1), a_max (1), gain (1),
        line origin (3), line direction t (3), lookahead (1), weights of regions 1-3 (3),
        turn axis e (3)]``, laid out by :meth:`ConeGuidance.command_parameters`: the
        obstacle at ``c0 + u t``, the plane normal ``b`` (zero in 3D), the side ``n0`` taken
        on an exactly head-on course, the turn, the limit, the gain ``k`` of the hold [1/s],
        the commanded line, the lookahead ``lambda`` of the return [m] and the unit axis
        ``e`` of the turn of region 1 (its sign the side, chosen at detection).

    Returns
    -------
    ndarray, shape (..., 3)
        The acceleration [m/s^2], perpendicular to the velocity (the speed is constant).

    Notes
    -----
    With ``r = c0 + u t - p`` (projected on the plane) and ``w = v - u``, the straight
    relative motion ``r(s) = r - w s`` misses the centre by ``m = |r x w| / |w|`` at
    ``t_cpa = (r . w) / |w|**2`` (:data:`~ccm_opt.models.cone.collision_cone`). Since
    ``dr/dt = -w`` and ``dw/dt = a`` (a constant ``u``),
    ``d(r x w)/dt = -w x w + r x a = r x a``, so

    ``dm/dt = t_cpa (n_w . a)``, ``n_w = -(r - (r . w) w / |w|**2) / m``,

    the unit vector perpendicular to ``w`` pointing away from the centre. Flying straight
    keeps ``m``: on the edge (``m = r_sphere``) the relative motion is a straight line
    tangent to the sphere, and the tangent from every later point of it is the same line,
    so **the feedforward that keeps w on the edge against a constant-velocity intruder is
    zero**, and the closest approach is at ``r_sphere`` exactly. For an obstacle at rest
    ``w = v`` and ``m = |r| sin(beta)``: the angle between ``v`` and the line of sight held
    at the cone's half-angle ``asin(r_sphere / |r|)`` (Eq. 4.1's ``alpha`` at detection).

    The turn of region 1 is the one the plan chose (:func:`reachable_track`): a constant
    rate ``a_lat / V`` about the axis ``e`` (``e ⊥ v``), ``a = a_lat (e x v) / |v|``, a smooth
    function of the state, flown until the planned track is reached. The gradient of ``m``
    is no guide there: turning along ``P_v n_w`` stops where ``P_v n_w = 0`` (``v ⊥ w``, a
    local extremum of ``m`` over the heading, which exists when ``|u| > V``), at a miss short
    of ``r_sphere``, and the command flips its sign across it (a chattering the integrator
    cannot step over); the conflict-free tracks may lie past it.

    The regions command:

    - region 1: ``a = a_lat (e x v) / |v|``;
    - region 2: ``a = sat(-k (m - R) t_cpa P_v n_w / ((t_cpa**2 + k**-2) (g**2 +
      eps**2)))``, with ``g = |P_v n_w|``, ``P_v = I - v v^T / V**2``, ``eps = 0.05`` and
      ``sat`` the scaling to ``|a| <= a_max``: then ``n_w . a = alpha g**2`` for
      ``a = alpha P_v n_w``, so ``d(m - R)/dt = -k (m - R) q``, ``q = t_cpa**2 / (t_cpa**2
      + k**-2) * g**2 / (g**2 + eps**2)`` in ``[0, 1)``: ``-k (m - R)`` wherever
      ``|t_cpa| >> 1/k`` and ``g >> eps``, and never a growth of ``|m - R|``, on either
      side of the closest approach (the authority ``t_cpa`` changes sign there; a divisor
      ``max(t_cpa, 1/k)`` would turn the feedback around past it, where the integrator
      flies to the end of its step before the event is placed, and drive ``m`` to the
      head-on switch of ``n_w``, a discontinuity it cannot step over). Zero on the edge.
      The command is continuous in the state where ``g`` passes through 0 (no unit vector
      ``P_v n_w / g`` that flips there); exactly head-on (``m = 0``) ``n_w`` is taken as
      ``n0`` made perpendicular to ``w``;
    - region 3: the line pursuit ``a_nom = k_p V (e_l - (e_l . v) v / V**2)`` towards the
      point ``lambda`` ahead on the line (``e_l`` the unit vector to it, ``k_p = 4 V /
      lambda``: the linearised offset ``y'' + k_p y' + (k_p V / lambda) y = 0`` is
      critically damped and ``|a_nom| <= k_p V = 4 V**2 / lambda``), made safe by a
      second-order barrier on ``h = |r|**2 - R**2``: ``h' = -2 r . w`` and
      ``h'' = 2 |w|**2 - 2 r . a``, and ``h'' + 2 k h' + k**2 h >= 0`` (``psi = h' + k h``
      then obeys ``psi' >= -k psi``; ``psi = h = 0`` at the closest approach, so ``h >= 0``
      after it) is the half-space ``r . a <= |w|**2 - 2 k (r . w) + k**2 h / 2``. ``a_nom``
      is projected on it along ``P_v r`` (the least change perpendicular to ``v``), which is
      continuous in the state; at the closest approach it lets the relative path curve
      towards the centre by at most ``|w|**2 / R``: it slides along the sphere, as the CCM's
      region 2 follows its circle. The result is scaled to ``|a| <= a_max``.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.cone_law import cone_command
    >>> q = [300, 40, 0, 0, 0, 0, 50, 0, 0, 0, 0, 1, 0, 20, 40, 1, 0, 0, 0, 1, 0, 0, 180,
    ...      1, 0, 0, 0, 0, -1]
    >>> cone_command([0, 0, 0, 30, 0, 0, 0], q).round(9).tolist()  # turn away, -east
    [0.0, -20.0, 0.0]
    """
    p = CONE_COMMAND_PARAMETERS.unpack(q)
    c0, u, radius, b, n0 = (
        p[k] for k in ("center_at_zero", "velocity", "radius", "plane_normal", "turn_axis")
    )
    a_lat, a_max, gain = p["a_lat"], p["a_max"], p["gain"]
    origin, tangent, lookahead = p["path_origin"], p["tangent"], p["lookahead"]
    w1, w2, w3 = p["turn_weight"], p["hold_weight"], p["return_weight"]
    axis = p["return_axis"]
    pos, vel, r, w, ww, miss2, t_cpa = _geometry(x, c0, u, radius, b)
    miss = ca.sqrt(miss2)
    away = -(r - t_cpa * w)  # -P_w r, of norm m
    n_side = n0 - ca.dot(n0, w) / ww * w
    head_on = miss <= 1e-9 * ca.norm_2(r)
    n_w = ca.if_else(
        head_on, n_side / ca.fmax(ca.norm_2(n_side), _TINY), away / ca.fmax(miss, _TINY)
    )
    vv = ca.dot(vel, vel)
    a1 = a_lat * ca.cross(axis, vel) / ca.sqrt(vv)
    pn = n_w - ca.dot(n_w, vel) / vv * vel
    # d(m - R)/dt = t_cpa (n_w . a): the authority changes sign at the closest approach
    authority = (t_cpa**2 + gain**-2) * (ca.dot(pn, pn) + _HOLD_FLOOR**2)
    hold = -gain * (miss - radius) * t_cpa / authority * pn
    a2 = hold * ca.fmin(1.0, a_max / ca.fmax(ca.norm_2(hold), _TINY))
    rel = pos - origin
    y = rel - ca.dot(rel, tangent) * tangent
    aim = lookahead * tangent - y
    e = aim / ca.norm_2(aim)
    a_nom = 4.0 * vv / lookahead * (e - ca.dot(e, vel) / vv * vel)
    # the distance barrier: r . a <= |w|^2 - 2 k (r . w) + k^2 (|r|^2 - R^2) / 2
    bound = ww - 2.0 * gain * ca.dot(r, w) + 0.5 * gain**2 * (ca.dot(r, r) - radius**2)
    r_v = r - ca.dot(r, vel) / vv * vel
    push = ca.fmax(ca.dot(r, a_nom) - bound, 0.0) / ca.fmax(ca.dot(r_v, r_v), _TINY)
    a3 = a_nom - push * r_v
    a3 = a3 * ca.fmin(1.0, a_max / ca.fmax(ca.norm_2(a3), _TINY))
    return w1 * a1 + w2 * a2 + w3 * a3


@symbolic([("state", 7), ("parameters", _N_SIGNAL)], _SIGNALS)
def cone_signals(x, q):
    """The cone law's switching signals of a state (see the module's table).

    Parameters
    ----------
    state : array_like, shape (..., 7)
        ``[position, velocity, time]`` [m, m/s, s].
    parameters : array_like, shape (..., 23)
        ``[c0 (3), u (3), r_sphere (1), b (3), dd (1), line origin (3), line direction t
        (3), planned velocity v_p (3), turn axis e (3)]``, laid out by
        :meth:`ConeGuidance.signal_parameters`.

    Returns
    -------
    detection : float or ndarray
        ``|c0 + u t - p| - dd`` [m] (the spatial distance): falls through 0 at detection.
    turn_remaining : float or ndarray
        ``atan2((v x v_p) . e, v . v_p)`` [rad], the turn about ``e`` still to fly to the
        planned track ``v_p``: falls through 0 when it is reached (region 1 turns about
        ``e``, so that it decreases there; it starts at most at ``pi``).
    range_rate : float or ndarray
        ``-(r . w) / |r|`` [m/s]: rises through 0 at the closest approach.
    capture : float or ndarray
        ``(|y| / dd)**2 + |v / V - t|**2 - CAPTURE_TOL**2``, ``y`` the offset from the
        commanded line: falls through 0 when the line is regained.

    Notes
    -----
    Turning ``v`` about the unit axis ``e ⊥ v`` by an angle ``theta`` gives
    ``cos(theta) v + sin(theta) e x v``, whose cross product with ``v`` is
    ``|v|**2 sin(theta) e``: so ``(v x v_p) . e = |v| |v_p| sin(theta)`` and
    ``v . v_p = |v| |v_p| cos(theta)``, and the two-argument arctangent is the angle
    ``theta`` itself, smooth in the state through 0 (it wraps only at ``pi``, where a
    region that starts there has its first sample, not a crossing).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.cone_law import cone_signals
    >>> q = [300, 40, 0, 0, 0, 0, 50, 0, 0, 0, 100, 0, 0, 0, 1, 0, 0, 0, 30, 0, 0, 0, 1]
    >>> [round(float(s), 4) + 0.0 for s in cone_signals([0, 0, 0, 30, 0, 0, 0], q)]
    [202.6549, 1.5708, -29.7368, 0.0]
    """
    p = CONE_SIGNAL_PARAMETERS.unpack(q)
    c0, u, radius, b, dd = (
        p[k]
        for k in ("center_at_zero", "velocity", "radius", "plane_normal", "detection_distance")
    )
    origin, tangent, target, axis = (
        p[k] for k in ("path_origin", "tangent", "target", "return_axis")
    )
    pos, vel, r, w, _, _, _ = _geometry(x, c0, u, radius, b)
    dist = ca.norm_2(c0 + u * x[6] - pos)
    rel = pos - origin
    y = rel - ca.dot(rel, tangent) * tangent
    heading = vel / ca.norm_2(vel) - tangent
    capture = ca.dot(y, y) / dd**2 + ca.dot(heading, heading) - CAPTURE_TOL**2
    return (
        dist - dd,
        ca.atan2(ca.dot(ca.cross(vel, target), axis), ca.dot(vel, target)),
        -ca.dot(r, w) / ca.fmax(ca.norm_2(r), _TINY),
        capture,
    )


@dataclass(frozen=True)
class ReachableTrack:
    """The track a turn at a finite rate reaches, decided by :func:`reachable_track`.

    Attributes
    ----------
    turn : float
        Angle to turn about the axis, in ``[0, pi]`` [rad].
    duration : float
        Time of the turn, ``turn / omega`` [s].
    velocity : ndarray (3,)
        The velocity after the turn (the track) [m/s].
    least_distance : float
        Least distance from the obstacle's centre of the turn followed by straight flight
        [m] (in the plane, for a planar encounter): ``radius`` when the track keeps the
        sphere (it is tangent to it), less when none on the side does.
    feasible : bool
        Whether a track on the side keeps the sphere (``least_distance >= radius``).
    shortfall : float
        ``radius - least_distance`` when not feasible, else 0 [m].
    """

    turn: float
    duration: float
    velocity: np.ndarray
    least_distance: float
    feasible: bool
    shortfall: float


def reachable_track(
    relative_position, velocity, obstacle_velocity, radius, turn_rate, axis, normal=(0, 0, 0)
) -> ReachableTrack:
    """The first track on one side that a turn at a finite rate, then straight, keeps clear.

    Parameters
    ----------
    relative_position : array_like (3,)
        ``r0 = c - p``, the obstacle's centre seen from the vehicle [m].
    velocity : array_like (3,)
        The vehicle's velocity ``v0`` [m/s] (speed ``V``, held).
    obstacle_velocity : array_like (3,)
        The obstacle's constant velocity ``u`` [m/s].
    radius : float
        Radius ``R`` of the sphere to keep [m] (its cut by the plane, for a planar one).
    turn_rate : float
        ``omega = a_lat / V`` [rad/s].
    axis : array_like (3,)
        Unit axis ``e`` of the turn, perpendicular to ``velocity``; its sign is the side
        (a positive turn about it takes ``v0`` towards ``e x v0``).
    normal : array_like (3,), default (0, 0, 0)
        Unit normal ``b`` of the plane of a planar encounter, on which the line of sight is
        projected (zero: spatial).

    Returns
    -------
    ReachableTrack
        The first conflict-free track on the side (the smallest turn), or, when there is
        none up to half a turn, the one of greatest least distance.

    Raises
    ------
    InvalidParameterError
        Naming ``radius`` or ``turn_rate`` (not positive and finite), ``velocity`` (zero),
        ``axis`` (not a unit vector perpendicular to ``velocity``) or ``normal`` (neither a
        unit vector nor zero), or a vector that is not three finite numbers.

    Notes
    -----
    The reachable tracks of a turn rate (the reasoning of DAIDALUS's kinematic track bands,
    Munoz et al. 2015): the vehicle turns at ``omega`` about ``e`` for a time ``s``, to the
    track ``theta = omega s`` in ``[0, pi]``, then flies straight. On the turn

    ``v(s) = cos(omega s) v0 + sin(omega s) k``, ``p(s) = p0 + (sin(omega s) v0 +
    (1 - cos(omega s)) k) / omega``, ``k = e x v0``,

    and the line of sight is ``r(s) = r0 + u s - (p(s) - p0)`` (projected on the plane),
    ``w(s) = v(s) - u``. Let ``S(theta)`` be the least distance of the straight flight from
    the end of the turn, ``|r - w t_cpa|`` while closing (``t_cpa = r . w / |w|**2 > 0``,
    :data:`~ccm_opt.models.cone.collision_cone`) and ``|r|`` after; it is continuous (at
    ``t_cpa = 0`` the two agree). Let ``A(theta)`` be the least ``|r(s)|`` on the turn
    itself, non-increasing in ``theta``. The track ``theta`` keeps the sphere iff
    ``D(theta) = min(A, S) >= R``.

    Let ``theta*`` be the first root of ``S = R``. Before it every straight continuation
    enters the sphere. The turn enters the sphere only while closing (``d|r|**2/ds =
    -2 r . w``), where the straight continuation then misses by ``m <= |r| <= R``; and it
    leaves it only while receding, where ``S = |r| = R``: so if the turn dips into the sphere
    before ``theta*``, ``theta*`` is where it leaves it, ``A(theta*) < R``, and, ``A`` being
    non-increasing, every later track enters the sphere too: no track on the side keeps it.
    Otherwise ``A(theta*) >= R``, and ``theta*`` is the least turn that keeps it, with
    ``S(theta*) = R``: ``w`` on the cone's edge, closing. This is the law's decision: a
    finite turn rate reaches a conflict-free track whenever one exists on its side (within
    half a turn), which a law that follows the gradient of the miss distance (zero where
    ``v ⊥ w``) does not.

    ``S`` is sampled at 1024 tracks over ``[0, pi]`` (0.18 deg apart; a window of free
    tracks narrower than that, between two samples that enter the sphere, can be missed)
    and its first rise through ``R`` is placed by Brent's method. ``A`` is the least of
    ``|r|`` at ``s = 0``, at the end, and at the minima of ``|r(s)|`` on the turn (where
    ``r . w`` falls through 0, placed by Brent's method). When no track keeps the sphere,
    the greatest of ``D`` on the samples is refined by a bounded scalar search between its
    neighbours.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.cone_law import reachable_track
    >>> t = reachable_track([3000, 0, 0], [60, 0, 0], [-60, 0, 0], 1000.0, 0.1, [0, 0, 1])
    >>> round(t.turn, 6), t.feasible, round(t.least_distance, 6)
    (0.820316, True, 1000.0)
    """
    r0 = np.asarray(vector3("relative_position", relative_position), dtype=float)
    v0 = np.asarray(vector3("velocity", velocity), dtype=float)
    u = np.asarray(vector3("obstacle_velocity", obstacle_velocity), dtype=float)
    b = np.asarray(vector3("normal", normal), dtype=float)
    e = np.asarray(vector3("axis", axis), dtype=float)
    radius = real_number("radius", radius, positive=True)
    omega = real_number("turn_rate", turn_rate, positive=True)
    speed = float(np.linalg.norm(v0))
    if speed == 0.0:
        raise InvalidParameterError("velocity", tuple(v0), "must not be zero")
    if abs(np.linalg.norm(e) - 1.0) > 1e-9 or abs(float(e @ v0)) > 1e-9 * speed:
        raise InvalidParameterError(
            "axis", tuple(e), "must be a unit vector perpendicular to the velocity"
        )
    if np.any(b) and abs(np.linalg.norm(b) - 1.0) > 1e-9:
        raise InvalidParameterError("normal", tuple(b), "must be a unit vector, or zero")
    k = np.cross(e, v0)

    def state(s):
        s = np.atleast_1d(np.asarray(s, dtype=float))[:, None]
        c, sn = np.cos(omega * s), np.sin(omega * s)
        r = r0 + s * u - (sn * v0 + (1.0 - c) * k) / omega
        r = r - (r @ b)[:, None] * b
        return r, c * v0 + sn * k - u

    def straight(s):  # S: the least distance of the straight flight from the end of the turn
        r, w = state(s)
        miss, t_cpa = collision_cone(r, w, radius)[:2]
        miss, t_cpa = np.ravel(miss), np.ravel(t_cpa)
        return np.where(t_cpa > 0.0, miss, np.linalg.norm(r, axis=1))

    def closing(s):  # r . w: falls through 0 at a minimum of |r| on the turn
        r, w = state(s)
        return float(np.sum(r * w))

    s_end = math.pi / omega
    grid = np.linspace(0.0, s_end, _SAMPLES + 1)
    r_grid, w_grid = state(grid)
    rw = np.einsum("ij,ij->i", r_grid, w_grid)
    minima = [
        brentq(closing, grid[j], grid[j + 1], xtol=1e-12 * s_end)
        for j in np.flatnonzero((rw[:-1] > 0.0) & (rw[1:] <= 0.0))
    ]
    dist_minima = np.linalg.norm(state(np.array(minima))[0], axis=1) if minima else np.zeros(0)
    start = float(np.linalg.norm(r_grid[0]))

    def arc_least(s):  # A: the least distance on the turn up to s
        on = [d for m, d in zip(minima, dist_minima, strict=True) if m < s]
        return min([start, float(np.linalg.norm(state(s)[0][0])), *on])

    def result(s, least):
        theta = omega * s
        feasible = bool(least >= radius * (1.0 - TANGENT_TOL))
        vel = math.cos(theta) * v0 + math.sin(theta) * k
        return ReachableTrack(
            turn=float(theta),
            duration=float(s),
            velocity=vel,
            least_distance=float(least),
            feasible=feasible,
            shortfall=0.0 if feasible else float(radius - least),
        )

    S = straight(grid)
    up = np.flatnonzero((S[:-1] < radius) & (S[1:] >= radius))
    if S[0] >= radius:
        return result(0.0, min(start, float(S[0])))
    if len(up):
        j = int(up[0])
        s_star = brentq(
            lambda s: float(straight(s)[0]) - radius,
            grid[j],
            grid[j + 1],
            xtol=1e-15 * s_end,
            rtol=4 * np.finfo(float).eps,
        )
        least = min(arc_least(s_star), float(straight(s_star)[0]))
        if least >= radius * (1.0 - TANGENT_TOL):
            return result(s_star, least)

    def least_of(s):
        return min(arc_least(s), float(straight(s)[0]))

    # A on the samples: the end itself, or a minimum before it (a prefix minimum)
    before = np.searchsorted(np.asarray(minima), grid, side="left")
    prefix = np.minimum.accumulate(np.concatenate([[start], dist_minima]))
    D = np.minimum(np.minimum(prefix[before], np.linalg.norm(r_grid, axis=1)), S)
    j = int(np.argmax(D))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, _SAMPLES)]
    found = minimize_scalar(
        lambda s: -least_of(s), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10 * s_end}
    )
    best = (float(found.x), -float(found.fun)) if -found.fun > D[j] else (grid[j], D[j])
    return result(*best)


class ConeGuidance(GuidanceBase):
    """The collision-cone guidance law against a constant-velocity (or static) obstacle.

    Parameters
    ----------
    scenario : Scenario
        The encounter (its ``r_sphere`` is resolved if ``"optimal"``). The obstacle is
        :class:`~ccm_opt.sim.obstacles.Static` or
        :class:`~ccm_opt.sim.obstacles.ConstantVelocity` (in the plane of the maneuver for a
        planar scenario); the vehicle a :class:`~ccm_opt.sim.vehicles.PointMass`.
    a_lat : float, optional
        Lateral acceleration of the turn out of the cone (region 1) and the largest of the
        return [m/s^2]; default the vehicle's ``a_max``, which must then be finite.
    gain : float, default 1
        Rate ``k`` [1/s] at which the hold (region 2) and the barrier (region 3) bring the
        miss distance back to ``r_sphere``.

    Raises
    ------
    InvalidParameterError
        Naming ``obstacle.velocity`` (off the plane of a planar scenario), ``dynamics``
        (not a point mass), ``a_lat`` (not positive, above ``a_max``, or missing with an
        infinite ``a_max``) or ``gain``.

    Notes
    -----
    The law and its geometry are in :data:`cone_command`; the switches in
    :data:`cone_signals`. At detection (distance ``dd`` to the obstacle where it is then,
    while closing) the collision-cone test of the relative velocity decides
    (:data:`~ccm_opt.models.cone.collision_cone`, with
    :data:`~ccm_opt.sim.guidance.base.TANGENT_TOL` as for the CCM): an intruder on a
    non-colliding course is not avoided.

    On a collision course the law chooses its side where the miss distance grows (the
    direction ``P_v n_w`` of :data:`cone_command` at detection; ``n0`` head-on, or where
    that direction vanishes), the turn axis ``e = v x P_v n_w / |v x P_v n_w|`` (``+-b``
    in a plane), and decides with :func:`reachable_track` the first track on that side that
    the turn at ``a_lat`` followed by straight flight keeps clear. Region 1 turns to it;
    there ``w`` is on the cone's edge and closing, and region 2 holds it to the closest
    approach (a track reached with the closest approach already behind, to within
    :data:`CLOSING_TOL`, goes to the return). When no track on the side keeps the sphere,
    the law turns to the one passing farthest from the centre and flies it straight: the
    status is ``Cannot_Keep_Sphere``, its detail the shortfall and the detection distance
    that would have sufficed (``plan.predicted_distance``,
    ``plan.sufficient_detection_distance``).

    After the closest approach the return is a pursuit of the commanded line (lookahead
    ``lambda = 4 V**2 / a_lat``, so ``|a| <= a_lat``), critically damped, ended when the
    offset and the heading error are below :data:`CAPTURE_TOL` (in units of ``dd`` and rad),
    where the vehicle takes the commanded direction
    (:func:`~ccm_opt.sim.guidance.base.settle_velocity`; the jump, below ``1e-7`` rad, is the
    event's ``heading_jump``). Its convergence is exponential, so the return takes some
    ``10 lambda / V``: give ``simulate`` a ``t_final`` that covers it, :meth:`horizon`.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Vehicle, simulate, thesis
    >>> from ccm_opt.sim.guidance.cone_law import ConeGuidance
    >>> s = thesis.scenario(1, vehicle=Vehicle(a_max=60.0))
    >>> traj = simulate(s, t_final=40.0, guidance=ConeGuidance(s))
    >>> [e.name for e in traj.events]
    ['detection', 'cone edge reached', 'closest approach', 'commanded line regained']
    >>> traj.status, round(traj.metrics().min_distance, 6)
    ('ok', 50.0)
    """

    def __init__(self, scenario, a_lat=None, gain=1.0) -> None:
        scenario = resolve_radius(scenario)
        obstacle = scenario.single_obstacle("ConeGuidance")
        u = np.asarray(obstacle.velocity(0.0), dtype=float) + 0.0
        if not isinstance(scenario.vehicle.dynamics, PointMass):
            raise InvalidParameterError(
                "dynamics", scenario.vehicle.dynamics, "the cone law commands a PointMass"
            )
        a_max = scenario.vehicle.a_max
        a_lat = real_number(
            "a_lat", a_max if a_lat is None else a_lat, positive=True, allow_inf=True
        )
        if not math.isfinite(a_lat):
            raise InvalidParameterError(
                "a_lat", a_lat, "must be finite: give it, or the vehicle a finite a_max"
            )
        if a_lat > a_max:
            raise InvalidParameterError("a_lat", a_lat, f"exceeds the vehicle's a_max={a_max:g}")
        self.gain = real_number("gain", gain, positive=True)
        tangent, side = plane_frame(scenario)
        c0 = np.asarray(obstacle.position(0.0), dtype=float)
        start = np.asarray(scenario.start, dtype=float)
        if scenario.plane == "3d":
            b, radius, n0 = np.zeros(3), scenario.r_sphere, side
        else:
            b = np.cross(tangent, side)
            b /= np.linalg.norm(b)
            if abs(float(u @ b)) > 1e-12 * max(1.0, float(np.linalg.norm(u))):
                raise InvalidParameterError(
                    "obstacle.velocity",
                    tuple(u),
                    f"must lie in the {scenario.plane} plane "
                    "of the maneuver (the planar cone law stays in it)",
                )
            p = float((c0 - start) @ b)
            radius = math.sqrt(max(scenario.r_sphere**2 - p**2, 0.0))
            n0 = -side if scenario.turn in ("left", "down") else side
        self.scenario = scenario
        self.dynamics = PointMass()
        self.a_lat, self.a_max = a_lat, min(a_max, 1e300)
        self.u, self.c0, self.b, self.radius, self.n0 = u, c0, b, radius, n0
        self.tangent, self.origin = tangent, start
        self.lookahead = 4.0 * scenario.speed**2 / a_lat
        self.region = Region.CRUISE
        self.plan: ManeuverPlan | None = None
        self.track: ReachableTrack | None = None
        # the turn of region 1, set at detection: its axis and the track it ends on
        self.axis, self.target = np.cross(tangent, n0), scenario.speed * tangent
        self._base = np.zeros(3)
        self._durations = [detection_time(scenario), math.inf, math.inf, math.inf]

    clock = True  # the obstacle is where it is now: the replay appends the time to the state
    command = cone_command
    signals = cone_signals

    # ------------------------------------------------------------------ the Guidance protocol
    def initial_state(self) -> np.ndarray:
        """``[start, velocity]``."""
        return self.dynamics.initial_state(self.scenario.start, self.scenario.velocity)

    def law(self) -> RegionLaw:
        """The current region: its signal, crossing direction and predicted duration."""
        k = int(self.region)
        signal, direction, name = {
            0: ("detection" if self.plan is None else None, -1, "detection"),
            1: ("turn_remaining", -1, "cone edge reached"),
            2: ("range_rate", 1, "closest approach"),
            3: ("capture", -1, "commanded line regained"),
            4: (None, -1, ""),
        }[k]
        pred = self._durations[k] if k < 4 else math.inf
        return RegionLaw(
            region=k,
            turn_rate=(0.0, 0.0, 0.0),
            radius=math.inf,
            signal=signal,
            direction=direction,
            ell=0.0,
            predicted_duration=pred,
            end_event=name,
        )

    def _parameters(self, region: int, base) -> np.ndarray:
        weights = np.zeros(3)
        if 1 <= region <= 3:
            weights[region - 1] = 1.0
        if region == 2 and self.track is not None and not self.track.feasible:
            weights[1] = 0.0  # the best reachable track, flown straight
        return CONE_COMMAND_PARAMETERS.pack(
            center_at_zero=self.c0 - base,
            velocity=self.u,
            radius=self.radius,
            plane_normal=self.b,
            turn_axis=self.n0,
            a_lat=self.a_lat,
            a_max=self.a_max,
            gain=self.gain,
            path_origin=self.origin - base,
            tangent=self.tangent,
            lookahead=self.lookahead,
            turn_weight=weights[0],
            hold_weight=weights[1],
            return_weight=weights[2],
            return_axis=self.axis,
        )

    def command_parameters(self) -> np.ndarray:
        """The parameters of :data:`cone_command` in the current region.

        Positions are relative to the ``origin`` of the last :meth:`signal_parameters` call
        (the replay asks for both at the start of each region, signals first).
        """
        return self._parameters(int(self.region), self._base)

    def signal_parameters(self, origin=None) -> np.ndarray:
        """The parameters of :data:`cone_signals`, positions relative to ``origin``."""
        self._base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        base = self._base
        return CONE_SIGNAL_PARAMETERS.pack(
            center_at_zero=self.c0 - base,
            velocity=self.u,
            radius=self.radius,
            plane_normal=self.b,
            detection_distance=self.scenario.detection_distance,
            path_origin=self.origin - base,
            tangent=self.tangent,
            target=self.target,
            return_axis=self.axis,
        )

    def _obstacle(self, t: float) -> np.ndarray:
        return self.c0 + self.u * t

    def detects(self, state) -> bool:
        """At the start (t = 0): within dd of the obstacle, and closing (relative velocity)."""
        state = np.asarray(state, dtype=float)
        r = self._obstacle(0.0) - state[:3]
        near = within_detection(np.linalg.norm(r), self.scenario.detection_distance)
        return bool(near and r @ (state[3:6] - self.u) > 0)

    def _sight(self, time: float, state) -> tuple[np.ndarray, np.ndarray]:
        """The line of sight (projected on the plane) and the relative velocity."""
        r = self._obstacle(time) - state[:3]
        return r - (r @ self.b) * self.b, state[3:6] - self.u

    def _cone(self, time: float, state) -> dict:
        r, w = self._sight(time, state)
        return scalar_call(collision_cone, r, w, self.radius)

    def _hand_over(self, time: float, state, old: int) -> Event:
        """The planned track reached: hold it to the closest approach, or return.

        Closing is ``r . w > CLOSING_TOL |r| |w|`` (:data:`CLOSING_TOL`), not the sign of
        ``t_cpa``: at a closest approach ``t_cpa`` is rounding (``1e-15`` s either side),
        and a hold begun there would wait for a range rate that has already risen.
        """
        r, w = self._sight(time, state)
        if not r @ w > CLOSING_TOL * np.linalg.norm(r) * np.linalg.norm(w):
            self.region = Region.REGION3
            self._durations[3] = 10.0 * self.lookahead / self.scenario.speed
            return Event(float(time), "closest approach (edge not reached)", old, 3)
        self._durations[2] = float(r @ w) / float(w @ w)
        self.region = Region.REGION2
        name = "cone edge reached" if self.track.feasible else "best reachable track"
        return Event(float(time), name, old, 2)

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """End the current region at ``(time, state)``: the event and the state after it."""
        state = np.array(state, dtype=float)
        old = int(self.region)
        if old == Region.CRUISE:
            self.plan = self._plan(time, state)
            if not self.plan.needed:
                return Event(float(time), "detection (path clear)", 0, 0), state
            return self._turn(time, state, 0, "detection"), state
        if old == Region.REGION1:
            return self._hand_over(time, state, 1), state
        if old == Region.REGION2:
            self.region = Region.REGION3
            self._durations[3] = 10.0 * self.lookahead / self.scenario.speed
            return Event(float(time), "closest approach", 2, 3), state
        if old == Region.REGION3:
            self.region = Region.REJOINED
            state[3:6], jump = settle_velocity(state[3:6], self.tangent, self.plan.avoid_direction)
            return Event(float(time), "commanded line regained", 3, 4, float(jump)), state
        raise InvalidParameterError("region", old, "has no end condition")

    def _turn(self, time: float, state, old: int, name: str) -> Event:
        """Start the turn to the track of :attr:`plan` (needed): region 1, or the hold at once
        when no turn helps (the straight track is the best)."""
        if self.track.turn <= 0.0:
            return self._hand_over(time, state, old)
        self.region = Region.REGION1
        self._durations[1] = self.track.duration
        return Event(float(time), name, old, 1)

    def next_revision(self, time: float, t_end: float) -> float:
        """The next time after ``time``, at most ``t_end``, the law looks at the obstacle
        again (:meth:`revise`): after detection, a :class:`~ccm_opt.sim.obstacles.Track`'s
        next waypoint time, every :data:`~ccm_opt.sim.obstacles.REVISION_PERIOD` under a
        user's motion model; never before detection or for a constant velocity
        (:func:`~ccm_opt.sim.obstacles.next_prediction_change`)."""
        if self.plan is None:
            return t_end
        return next_prediction_change(self.scenario.obstacle.motion, time, t_end)

    def revise(self, time: float, state) -> tuple[Event, np.ndarray] | None:
        """Look at the obstacle again at ``(time, state)``: a new straight prediction.

        Returns
        -------
        (Event, ndarray) or None
            None when the obstacle's velocity is the one the law predicts with (to ``1e-9``
            of it), or beyond ``dd``, or when the new prediction only moves the edge the
            law already follows (the hold and the return read the prediction, which is
            updated); otherwise the re-plan and the state.

        Notes
        -----
        The law predicts ``c(t) = c0 + u t``; at a velocity change it predicts from there,
        ``u = u(t_r)``, ``c0 = c(t_r) - u t_r``. Out of a turn (in cruise after a clear
        detection, holding, returning or rejoined) a collision course on the new
        prediction (the collision-cone test from the state) starts a turn to the first
        conflict-free reachable track from there (:func:`reachable_track`); during a turn
        the track is decided again from the state, and the turn ends for the return if the
        new prediction is clear.
        """
        state = np.array(state, dtype=float)
        obstacle = self.scenario.obstacle
        u = np.asarray(obstacle.velocity(float(time)), dtype=float)
        center = np.asarray(obstacle.position(float(time)), dtype=float)
        if np.linalg.norm(center - state[:3]) > self.scenario.detection_distance:
            return None
        if _same_velocity(u, self.u):
            return None
        self.u, self.c0 = u, center - u * float(time)
        old = int(self.region)
        plan = self._plan(time, state)
        if plan.needed:
            self.plan = plan
            return self._turn(time, state, old, "prediction changed: re-planned"), state
        if old == Region.REGION1:  # the turn's track is no longer needed: return
            self.region = Region.REGION3
            self._durations[3] = 10.0 * self.lookahead / self.scenario.speed
            return Event(float(time), "prediction changed: path clear, return", 1, 3), state
        return None

    def flown(self, states, regions) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and turn-rate vector ``omega = v x a / V**2`` of each sample (N, 3)."""
        states = np.asarray(states, dtype=float)
        params = np.stack([self._parameters(int(k), np.zeros(3)) for k in range(5)])
        acc = np.reshape(cone_command(states, params[np.asarray(regions)]), (-1, 3))
        vel = states[:, 3:6]
        omega = turn_rate_vector(vel, acc, np.einsum("ij,ij->i", vel, vel))
        return vel.copy(), omega

    def status(self, t_final: float, failed: bool) -> list[tuple[str, str]]:
        """``Cannot_Keep_Sphere`` when no reachable track on the side keeps the sphere (the
        shortfall in the detail), ``Simulation_Incomplete`` when ``t_final`` came before the
        rejoin."""
        found = []
        plan = self.plan
        if plan is not None and plan.needed and not plan.feasible:
            track, ro = self.track, self.scenario.obstacle.radius
            found.append(
                (
                    "Cannot_Keep_Sphere",
                    f"no track reachable at a_lat={self.a_lat:g} m/s^2 on "
                    f"the side turned to keeps r_sphere {self.radius:g} m clear: the best turns "
                    f"{math.degrees(track.turn):.6g} deg and passes {track.least_distance:.6g} m "
                    f"from the centre (separation {track.least_distance - ro:.6g} m from its "
                    f"surface), a shortfall of {track.shortfall:.6g} m; a detection distance of "
                    f"{plan.sufficient_detection_distance:.6g} m would have sufficed",
                )
            )
        if self.region != Region.REJOINED and not failed:
            found.append(
                (
                    "Simulation_Incomplete",
                    f"t_final={t_final:g} s came before the rejoin "
                    f"(still in region {int(self.region)}; the law's horizon() is "
                    f"{self.horizon():.6g} s)",
                )
            )
        return found

    def review(self, trajectory) -> list[tuple[str, str]]:
        """Nothing: the replay judges the clearance, the acceleration and the rejoin."""
        return []

    def horizon(self) -> float:
        """The ``t_final`` a flight of this law needs to rejoin its line [s].

        Returns
        -------
        float
            ``t_det + T_turn + t_cpa + psi0 V / a_lat + sqrt(2) |y0| / V + 12 lambda / V``:
            the detection on the straight flight
            (:func:`~ccm_opt.sim.guidance.base.detection_time`), the turn to the track
            decided there (:func:`reachable_track`), the time from its end to the closest
            approach, and the return from there (``psi0`` the track's angle to the commanded
            direction, ``y0`` the offset of the closest approach from the line,
            ``lambda = 4 V**2 / a_lat``); the straight flight's ``2 t_cpa + 2 dd / V`` when
            there is nothing to avoid.

        Notes
        -----
        The return first turns the velocity towards the line at most at ``a_lat``
        (``psi0 V / a_lat``), then, while ``|y| > lambda``, flies towards the point
        ``lambda`` ahead on it, closing at ``V |y| / sqrt(y**2 + lambda**2) >= V / sqrt(2)``
        (at most ``sqrt(2) |y0| / V``), and from ``|y| <= lambda`` on is the critically
        damped pursuit whose linearised offset obeys ``y'' + 2 omega_n y' + omega_n**2 y =
        0``, ``omega_n = 2 V / lambda``: ``y = (y0 + (y0' + omega_n y0) t) exp(-omega_n
        t)``. It ends when the offset (in units of ``dd``) and the heading error fall below
        ``CAPTURE_TOL = 1e-7``: with both of order one, ``(1 + omega_n t) exp(-omega_n t) =
        1e-7`` at ``omega_n t = 19.3``, ``t = 9.7 lambda / V``; ``12 lambda / V = 48 V /
        a_lat`` covers it with a margin for larger ones (some 920 s at a turn rate of
        3 deg/s). The replay's default ``t_final`` does not know the law and may end before
        (``Simulation_Incomplete``): fly ``simulate(s, t_final=law.horizon(), guidance=law)``.

        Examples
        --------
        >>> from ccm_opt import Vehicle, thesis
        >>> from ccm_opt.sim.guidance.cone_law import ConeGuidance
        >>> s = thesis.scenario(1, vehicle=Vehicle(a_max=60.0))
        >>> round(ConeGuidance(s).horizon(), 3)
        39.751
        """
        s = self.scenario
        t_det = detection_time(s)
        straight = 2 * max(closest_approach_time(s), 0.0) + 2 * s.detection_distance / s.speed
        if not math.isfinite(t_det):
            return straight
        v = np.asarray(s.velocity, dtype=float)
        state = np.concatenate([self.origin + v * t_det, v])
        cone = self._cone(t_det, state)
        if not (
            cone["time_to_closest"] > 0
            and cone["miss_distance"] < self.radius * (1.0 - TANGENT_TOL)
        ):
            return straight
        track, axis = self._reach(t_det, state)
        omega = self.a_lat / s.speed
        turn = math.sin(track.turn) * v + (1.0 - math.cos(track.turn)) * np.cross(axis, v)
        end = np.concatenate([state[:3] + turn / omega, track.velocity])
        r, w = self._sight(t_det + track.duration, end)
        t_cpa = max(float(r @ w) / float(w @ w), 0.0)
        rel = end[:3] + track.velocity * t_cpa - self.origin  # the closest approach
        offset = float(np.linalg.norm(rel - (rel @ self.tangent) * self.tangent))
        error = math.acos(min(max(float(track.velocity @ self.tangent) / s.speed, -1.0), 1.0))
        back = error * s.speed / self.a_lat + math.sqrt(2.0) * offset / s.speed
        return t_det + track.duration + t_cpa + back + 12.0 * self.lookahead / s.speed

    # ------------------------------------------------------------------ helpers
    def _side_axis(self, time: float, state) -> np.ndarray:
        """The turn axis of the side where the miss distance grows (``n0`` head-on)."""
        vel = state[3:6]
        r, w = self._sight(time, state)
        ww = max(float(w @ w), _TINY)
        away = -(r - (r @ w) / ww * w)
        miss = float(np.linalg.norm(away))
        n_w = (
            away / miss
            if miss > 1e-9 * float(np.linalg.norm(r))
            else (self.n0 - (self.n0 @ w) / ww * w)
        )
        vv = float(vel @ vel)
        pn = n_w - (n_w @ vel) / vv * vel
        if np.linalg.norm(pn) <= 1e-9 * np.linalg.norm(n_w):  # no gradient: the side n0
            pn = self.n0 - (self.n0 @ vel) / vv * vel
        axis = np.cross(vel, pn)
        axis = axis / np.linalg.norm(axis)
        if np.any(self.b):  # a plane's normal, exactly (the turn stays in it)
            axis = math.copysign(1.0, float(axis @ self.b)) * self.b
        return axis

    def _reach(self, time: float, state) -> tuple[ReachableTrack, np.ndarray]:
        """The track :func:`reachable_track` decides from ``state``, and the side's axis."""
        axis = self._side_axis(time, state)
        vel = state[3:6]
        track = reachable_track(
            self._obstacle(time) - state[:3],
            vel,
            self.u,
            self.radius,
            self.a_lat / float(np.linalg.norm(vel)),
            axis,
            self.b,
        )
        return track, axis

    def _sufficient_detection(self, time: float, state) -> float:
        """The least ``dd`` whose detection on the straight flight finds a feasible track.

        The detection is moved back along the straight relative motion to ``|r| = dd'``:
        ``dd'`` grown by factors of 1.25 to the first feasible plan (inf beyond 100 ``dd``),
        then bisected to a part in ``1e-4``.
        """
        vel = state[3:6]
        r0 = self._obstacle(time) - state[:3]
        w = vel - self.u
        rw, ww, rr = float(r0 @ w), float(w @ w), float(r0 @ r0)

        def feasible(distance) -> bool:
            back = (-rw + math.sqrt(max(rw**2 + ww * (distance**2 - rr), 0.0))) / ww
            earlier = np.concatenate([state[:3] - vel * back, vel])
            return self._reach(time - back, earlier)[0].feasible

        dd = self.scenario.detection_distance
        lo, hi = dd, 1.25 * dd
        while not feasible(hi):
            lo, hi = hi, 1.25 * hi
            if hi > 100.0 * dd:
                return math.inf
        while hi - lo > 1e-4 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
        return hi

    def _plan(self, time: float, state) -> ManeuverPlan:
        pos, vel = state[:3], state[3:6]
        cone = self._cone(time, state)
        miss, t_cpa = cone["miss_distance"], cone["time_to_closest"]
        needed = bool(t_cpa > 0 and miss < self.radius * (1.0 - TANGENT_TOL))
        rel = self._obstacle(time) - pos
        away = -(rel - (rel @ self.b) * self.b - t_cpa * (vel - self.u))
        norm = float(np.linalg.norm(away))
        n = away / norm if norm > 1e-9 * np.linalg.norm(rel) else self.n0
        n = n - (n @ self.tangent) * self.tangent
        n = n / np.linalg.norm(n) if np.linalg.norm(n) > 0 else self.n0
        normal = np.cross(self.tangent, n)
        nan, nan3 = math.nan, np.full(3, math.nan)
        feasible, predicted, sufficient, duration = True, nan, nan, nan3
        if needed:
            self.track, self.axis = self._reach(time, state)
            self.target = self.track.velocity
            feasible, predicted = self.track.feasible, self.track.least_distance
            duration = np.array([self.track.duration, nan, nan])
            if not feasible:
                sufficient = self._sufficient_detection(time, state)
        return ManeuverPlan(
            maneuver="cone",
            needed=needed,
            detection_time=float(time),
            detection_point=pos,
            detection_distance=float(np.linalg.norm(rel)),
            tangent=self.tangent,
            avoid_direction=n,
            normal=normal,
            along=float(rel @ self.tangent),
            offset=-float(rel @ n),
            out_of_plane=float(rel @ normal),
            miss_distance=float(miss),
            r_effective=self.radius,
            dd_effective=nan,
            r2=nan,
            chi1=nan,
            delta=nan,
            ell=nan,
            alpha=nan,
            radius=np.full(3, math.inf),
            duration=duration,
            a_lat=np.array([self.a_lat, nan, nan]),
            centers=np.full((3, 3), nan),
            laws=(),
            obstacle_velocity=self.u.copy(),
            predicted_distance=predicted,
            feasible=feasible,
            sufficient_detection_distance=sufficient,
        )


__test__ = doctests(globals())
