"""The three-arc avoidance geometry of the collision cone method (thesis Ch. 4 and 6).

The maneuver starts at the detection point, at distance ``detection_distance`` (dd) from the
obstacle center, and is made of three circular arcs in the plane of motion:

* region 1: radius ``r2`` (Eq. 4.8), turning away from the obstacle through ``chi1``
  (Eqs. 4.17-4.18), up to the tangent point with the avoidance circle;
* region 2: radius ``r_sphere`` around the obstacle center, turning the other way through
  ``2 chi1``, until the distance to the commanded path falls below ``ell`` (Eq. 4.19);
* region 3: the mirror of region 1, back onto the commanded path with the commanded heading.

``offset`` is the obstacle's lateral distance from the commanded path at detection, on the
side opposite to the turn (``0 <= offset < r_sphere``; the thesis has ``offset = 0``). With
the along-path distance ``d`` and ``d**2 + offset**2 = dd**2``, tangency of the region-1
circle with the avoidance circle gives the off-path form of Eq. 4.8.

Every function is a :class:`~ccm_opt._casadi.SymbolicFunction`: call it with floats or
arrays (broadcasting), or use its ``.casadi`` function inside CasADi expressions. SI units
throughout (m, s, rad, m/s^2); :data:`G0` converts accelerations to g at the edges.
"""

from __future__ import annotations

import casadi as ca

from .._casadi import doctests, symbolic

__all__ = [
    "G0",
    "arc_centers",
    "cone_angles",
    "effective_detection_distance",
    "energy_integral",
    "intersection_distance",
    "lateral_acceleration",
    "maneuver",
    "pointwise_cost",
    "r2",
    "radius_bounds",
    "sharp_maneuver",
    "sharp_turn_angle",
    "sharp_turn_point",
    "tangent_angles",
    "three_arc_point",
    "turn_rate",
]

G0 = 9.80665
"""Standard gravity [m/s^2], used only to express accelerations in g."""

_OFFSET = {"offset": 0.0}


@symbolic(["detection_distance", "r_sphere", "offset"], ["r2"], defaults=_OFFSET)
def r2(dd, rs, h):
    """Radius of the auxiliary arcs of regions 1 and 3 (Eq. 4.8 and its off-path form).

    Parameters
    ----------
    detection_distance : float or array_like
        Distance dd from the vehicle to the obstacle center at detection [m].
    r_sphere : float or array_like
        Avoidance-zone radius R_sphere [m].
    offset : float or array_like, default 0
        Lateral offset h of the obstacle from the commanded path, on the side away from the
        turn [m].

    Returns
    -------
    float or ndarray
        ``R2 = (dd**2 - R_sphere**2) / (2 (R_sphere - h))`` [m]. With ``h = 0`` this solves
        Eq. 4.8, ``dd**2 + R2**2 = (R_sphere + R2)**2``.

    Examples
    --------
    >>> from ccm_opt.models.geometry import r2
    >>> r2(75.0, 50.0)
    31.25
    """
    return (dd**2 - rs**2) / (2 * (rs - h))


@symbolic(["r2", "r_sphere", "offset"], ["chi1", "delta"], defaults=_OFFSET)
def tangent_angles(r2_, rs, h):
    """Turn angle of region 1 and its complement (Eqs. 4.17-4.18).

    Parameters
    ----------
    r2 : float or array_like
        Auxiliary-arc radius R2 [m].
    r_sphere : float or array_like
        Avoidance-zone radius [m].
    offset : float or array_like, default 0
        Lateral offset of the obstacle from the path [m].

    Returns
    -------
    chi1 : float or ndarray
        Heading change of region 1, ``acos((R2 + h) / (R2 + R_sphere))`` [rad].
    delta : float or ndarray
        ``asin((R2 + h) / (R2 + R_sphere)) = 90 deg - chi1`` [rad] (Eqs. 4.17-4.18).

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.geometry import tangent_angles
    >>> chi1, delta = tangent_angles(31.25, 50.0)
    >>> round(float(np.degrees(chi1 + delta)), 9)
    90.0
    """
    # cos(chi1) = (R2 + h) / (R2 + R_sphere); the atan2 form keeps full precision when chi1 is
    # small, where acos loses digits: sin(chi1) * (R2 + R_sphere) = sqrt((Rs - h)(2 R2 + Rs + h))
    adjacent = r2_ + h
    opposite = ca.sqrt((rs - h) * (2 * r2_ + rs + h))
    return ca.atan2(opposite, adjacent), ca.atan2(adjacent, opposite)


@symbolic(["r_sphere", "delta", "offset"], ["ell"], defaults=_OFFSET)
def intersection_distance(rs, delta, h):
    """Distance ``ell`` of the region-1/region-2 tangent point from the path (Eq. 4.19).

    Parameters
    ----------
    r_sphere : float or array_like
        Avoidance-zone radius [m].
    delta : float or array_like
        Angle delta of Eq. 4.18 [rad].
    offset : float or array_like, default 0
        Lateral offset of the obstacle from the path [m].

    Returns
    -------
    float or ndarray
        ``ell = R_sphere sin(delta) - h`` [m]; region 2 ends when the distance to the commanded
        path falls below it again.

    Examples
    --------
    >>> from ccm_opt.models.geometry import intersection_distance
    >>> round(intersection_distance(50.0, 0.5), 6)
    23.971277
    """
    return rs * ca.sin(delta) - h


@symbolic(["r_sphere", "detection_distance"], ["alpha"])
def sharp_turn_angle(rs, dd):
    """Heading change of the sharp-turn variant onto the collision-cone tangent (Eq. 4.1).

    Parameters
    ----------
    r_sphere : float or array_like
        Avoidance-zone radius [m].
    detection_distance : float or array_like
        Distance to the obstacle center when the turn is made [m].

    Returns
    -------
    float or ndarray
        ``alpha = asin(R_sphere / dd)`` [rad].

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.geometry import sharp_turn_angle
    >>> round(float(np.degrees(sharp_turn_angle(50.0, 100.0))), 9)
    30.0
    """
    return ca.asin(rs / dd)


@symbolic(["speed", "radius"], ["a_lat"])
def lateral_acceleration(v, rho):
    """Lateral acceleration on an arc of radius ``radius`` at constant speed (Eq. 3.6).

    Parameters
    ----------
    speed : float or array_like
        Speed V [m/s].
    radius : float or array_like
        Radius of curvature [m].

    Returns
    -------
    float or ndarray
        ``a_lat = V**2 / radius`` [m/s^2].

    Examples
    --------
    >>> from ccm_opt.models.geometry import lateral_acceleration
    >>> lateral_acceleration(30.0, 50.0)
    18.0
    """
    return v**2 / rho


@symbolic(["speed", "radius"], ["turn_rate"])
def turn_rate(v, rho):
    """Rate of change of the flight direction on an arc (Eq. 4.7, ``rho = V / theta_dot``).

    Parameters
    ----------
    speed : float or array_like
        Speed V [m/s].
    radius : float or array_like
        Radius of curvature rho [m].

    Returns
    -------
    float or ndarray
        ``theta_dot = V / rho`` [rad/s].

    Examples
    --------
    >>> from ccm_opt.models.geometry import turn_rate
    >>> turn_rate(30.0, 50.0)
    0.6
    """
    return v / rho


_MANEUVER_OUT = [
    ("radius", (3, 1)),
    ("angle", (3, 1)),
    ("length", (3, 1)),
    ("duration", (3, 1)),
    ("a_lat", (3, 1)),
    "r2",
    "chi1",
    "delta",
    "ell",
    "total_length",
    "total_duration",
]


@symbolic(["speed", "detection_distance", "r_sphere", "offset"], _MANEUVER_OUT, defaults=_OFFSET)
def maneuver(v, dd, rs, h):
    """Radius, turn angle, arc length, duration and acceleration of each region (Ch. 4).

    Parameters
    ----------
    speed : float or array_like
        Speed V [m/s].
    detection_distance : float or array_like
        Distance to the obstacle center at detection [m].
    r_sphere : float or array_like
        Avoidance-zone radius [m].
    offset : float or array_like, default 0
        Lateral offset of the obstacle from the path [m].

    Returns
    -------
    radius : ndarray (..., 3)
        ``[R2, R_sphere, R2]`` for regions 1, 2, 3 [m] (Eq. 4.8).
    angle : ndarray (..., 3)
        Turn angles ``[chi1, 2 chi1, chi1]`` [rad] (Eqs. 4.17-4.18).
    length : ndarray (..., 3)
        Arc lengths ``radius * angle`` [m].
    duration : ndarray (..., 3)
        Times in each region ``length / V`` [s].
    a_lat : ndarray (..., 3)
        Lateral accelerations ``V**2 / radius`` [m/s^2] (Eq. 3.6).
    r2, chi1, delta, ell : float or ndarray
        As in :data:`r2`, :data:`tangent_angles` and :data:`intersection_distance`.
    total_length, total_duration : float or ndarray
        Path length [m] and duration [s] of the whole maneuver.

    Examples
    --------
    >>> from ccm_opt.models.geometry import maneuver
    >>> m = maneuver.named(30.0, 75.0, 50.0)
    >>> [round(float(a), 6) for a in m["a_lat"]]
    [28.8, 18.0, 28.8]
    """
    rr = r2.casadi(dd, rs, h)
    chi1, delta = tangent_angles.casadi(rr, rs, h)
    radius = ca.vertcat(rr, rs, rr)
    angle = ca.vertcat(chi1, 2 * chi1, chi1)
    length = radius * angle
    duration = length / v
    a_lat = lateral_acceleration.casadi(v, radius)
    ell = intersection_distance.casadi(rs, delta, h)
    return (
        radius,
        angle,
        length,
        duration,
        a_lat,
        rr,
        chi1,
        delta,
        ell,
        ca.sum1(length),
        ca.sum1(duration),
    )


@symbolic(["speed", "detection_distance", "r_sphere", "offset"], ["cost"], defaults=_OFFSET)
def pointwise_cost(v, dd, rs, h):
    """Pointwise cost the thesis's tables minimize (the objective part of Eq. 6.14).

    Parameters
    ----------
    speed, detection_distance, r_sphere, offset
        As in :data:`maneuver`.

    Returns
    -------
    float or ndarray
        ``L = (V**2 / R_sphere)**2 + (V**2 / R2)**2`` [m^2/s^4]; divide by ``G0**2`` for the
        g^2 of Tables 5 and 7.

    Examples
    --------
    >>> from ccm_opt.models.geometry import G0, pointwise_cost
    >>> round(pointwise_cost(75.0, 300.0, 157.0) / G0**2, 2)
    20.94
    """
    rr = r2.casadi(dd, rs, h)
    return lateral_acceleration.casadi(v, rs) ** 2 + lateral_acceleration.casadi(v, rr) ** 2


@symbolic(["speed", "detection_distance", "r_sphere", "offset"], ["energy"], defaults=_OFFSET)
def energy_integral(v, dd, rs, h):
    """Energy integral of the lateral acceleration over the maneuver (Eq. 6.8).

    Parameters
    ----------
    speed, detection_distance, r_sphere, offset
        As in :data:`maneuver`.

    Returns
    -------
    float or ndarray
        ``J = integral of a_lat**2 dt`` over the three regions [m^2/s^3]. On the path
        (``offset = 0``) it equals ``2 V**3 chi1 (1/R2 + 1/R_sphere)``.

    Examples
    --------
    >>> from ccm_opt.models.geometry import energy_integral
    >>> round(energy_integral(30.0, 75.0, 50.0), 3)
    3302.223
    """
    m = maneuver.named(v, dd, rs, h)
    return ca.dot(m["a_lat"] ** 2, m["duration"])


_BOUNDS_OUT = ["r_min", "r_max", "r_min_region2", "r_max_region13"]


@symbolic(["speed", "detection_distance", "obstacle_radius", "a_max"], _BOUNDS_OUT)
def radius_bounds(v, dd, ro, amax):
    """Admissible avoidance radii for a given speed and limits (Eqs. 6.9-6.13).

    Parameters
    ----------
    speed : float or array_like
        Speed V [m/s].
    detection_distance : float or array_like
        Detection distance dd [m].
    obstacle_radius : float or array_like
        Physical obstacle radius r_obstacle [m].
    a_max : float or array_like
        Lateral-acceleration limit [m/s^2].

    Returns
    -------
    r_min : float or ndarray
        ``max(r_obstacle, V**2 / a_max)`` [m] (Eqs. 6.9, 6.11).
    r_max : float or ndarray
        ``min(dd, -V**2/a_max + sqrt((V**2/a_max)**2 + dd**2))`` [m] (Eqs. 6.10-6.11):
        ``V**2 / R2 <= a_max`` rewritten with Eq. 4.8 (evaluated as
        ``dd**2 / (V**2/a_max + sqrt((V**2/a_max)**2 + dd**2))``, which keeps its digits
        when ``V**2/a_max >> dd``).
    r_min_region2 : float or ndarray
        Smallest radius the region-2 limit (6.9) allows, ``V**2 / a_max`` [m].
    r_max_region13 : float or ndarray
        Largest radius the region-1/3 limit (6.10) allows [m].

    Notes
    -----
    There is no admissible radius when ``r_min > r_max``.

    Examples
    --------
    >>> from ccm_opt.models.geometry import G0, radius_bounds
    >>> [round(r, 2) for r in radius_bounds(75.0, 300.0, 50.0, 5 * G0)]
    [114.72, 206.47, 114.72, 206.47]
    """
    k = v**2 / amax
    # -k + sqrt(k**2 + dd**2), written without its cancellation: for k >> dd (a tiny a_max)
    # the difference of the two would lose every digit and give 0 instead of ~dd**2 / (2 k)
    r_max13 = dd**2 / (k + ca.sqrt(k**2 + dd**2))
    return ca.fmax(ro, k), ca.fmin(dd, r_max13), k, r_max13


@symbolic(
    [("position", 3), ("velocity", 3), ("obstacle_center", 3), "r_sphere"],
    ["half_angle", "bearing", "miss_distance", "time_to_closest"],
)
def cone_angles(pos, vel, obstacle, rs):
    """The collision cone's angles: does the straight path enter the avoidance zone? (Fig. 7).

    Parameters
    ----------
    position, velocity : array_like, shape (..., 3)
        Vehicle NED position [m] and velocity [m/s].
    obstacle_center : array_like, shape (..., 3)
        Obstacle center [m].
    r_sphere : float or array_like
        Avoidance-zone radius R_sphere [m].

    Returns
    -------
    half_angle : float or ndarray
        Half-angle of the cone of directions that touch the avoidance sphere,
        ``asin(R_sphere / D)`` with ``D`` the distance to the center [rad] (the angle of Eq. 4.1
        at the current distance).
    bearing : float or ndarray
        Angle between the velocity and the line of sight to the center [rad].
    miss_distance : float or ndarray
        Distance from the center to the straight line of flight [m].
    time_to_closest : float or ndarray
        Time to the closest point of approach on that line [s]; negative when the obstacle is
        behind.

    Notes
    -----
    The path is on a collision course when ``bearing < half_angle``, equivalently when the
    vehicle closes on the obstacle (``time_to_closest > 0``) and ``miss_distance < R_sphere``.
    The thesis puts the obstacle on the path (``miss_distance = 0``); this test is what decides,
    for an obstacle off the path, whether a maneuver is flown at all.
    The test itself, in relative motion and in 2D or 3D, is the one
    :data:`~ccm_opt.models.cone.collision_cone` (``ccm_opt.collision_cone``); these are its
    angles, which the guidance reads at detection.

    Examples
    --------
    >>> from ccm_opt.models.geometry import cone_angles
    >>> cone = cone_angles([0, 0, 0], [30, 0, 0], [100, 40, 0], 50.0)
    >>> [round(float(c), 4) for c in cone]
    [0.4828, 0.3805, 40.0, 3.3333]
    """
    rel = obstacle - pos
    dist = ca.norm_2(rel)
    speed = ca.norm_2(vel)
    along = ca.dot(rel, vel) / speed
    bearing = ca.acos(ca.fmin(1, ca.fmax(-1, along / dist)))
    miss = ca.norm_2(ca.cross(rel, vel)) / speed
    return ca.asin(ca.fmin(1, rs / dist)), bearing, miss, along / speed


@symbolic(["detection_distance", "miss_distance"], ["distance"])
def effective_detection_distance(dd, h):
    """Distance along the path from the detection point to the obstacle's closest approach.

    Parameters
    ----------
    detection_distance : float or array_like
        Distance dd from the vehicle to the obstacle center [m].
    miss_distance : float or array_like
        Distance from the center to the straight line of flight (the ``offset`` of the
        three arcs) [m].

    Returns
    -------
    float or ndarray
        ``d = sqrt(dd**2 - miss**2)`` [m] (Fig. 10: ``d**2 + offset**2 = dd**2``, the
        off-path form of Eq. 4.8); ``d = dd`` on the path (the thesis). NaN for
        ``miss > dd`` (no such point: the center is not that far), as CasADi's ``sqrt``
        gives; callers test ``miss < dd`` first. Divided by the speed, it is the time from
        detection to the closest approach.

    Examples
    --------
    >>> from ccm_opt.models.geometry import effective_detection_distance
    >>> effective_detection_distance(150.0, 90.0)
    120.0
    """
    return ca.sqrt(dd**2 - h**2)


@symbolic(
    ["detection_distance", "r_sphere", "offset"],
    [("center1", (2, 1)), ("center2", (2, 1)), ("center3", (2, 1))],
    defaults=_OFFSET,
)
def arc_centers(dd, rs, h):
    """Centers of the three arcs in the maneuver frame (Fig. 10, Eq. 4.8).

    The maneuver frame has its origin at the detection point, its first axis along the
    commanded path and its second axis towards the side of the turn; the obstacle center is at
    ``(d, -offset)`` with ``d = sqrt(dd**2 - offset**2)``.

    Parameters
    ----------
    detection_distance, r_sphere, offset
        As in :data:`maneuver`.

    Returns
    -------
    center1 : ndarray (..., 2)
        Center of the region-1 arc, ``(0, R2)``.
    center2 : ndarray (..., 2)
        Center of the region-2 arc (the avoidance circle), the obstacle ``(d, -offset)``.
    center3 : ndarray (..., 2)
        Center of the region-3 arc, the mirror of region 1, ``(2 d, R2)``.

    Examples
    --------
    >>> from ccm_opt.models.geometry import arc_centers
    >>> c1, c2, c3 = arc_centers(75.0, 50.0)
    >>> c1.tolist(), c2.tolist(), c3.tolist()
    ([0.0, 31.25], [75.0, 0.0], [150.0, 31.25])
    """
    rr = r2.casadi(dd, rs, h)
    d = effective_detection_distance.casadi(dd, h)
    return ca.vertcat(0, rr), ca.vertcat(d, -h), ca.vertcat(2 * d, rr)


def _left(theta):
    """Unit normal to the left of the direction ``theta`` in the maneuver frame."""
    return ca.vertcat(-ca.sin(theta), ca.cos(theta))


@symbolic(
    ["arc_length", "detection_distance", "r_sphere", "offset"],
    [("position", (2, 1)), "turn_angle", "region"],
    defaults=_OFFSET,
)
def three_arc_point(s, dd, rs, h):
    """Exact point of the curvature maneuver at a given arc length (Ch. 4, Figs. 8 and 10).

    Parameters
    ----------
    arc_length : float or array_like
        Distance flown since the detection point [m]; negative values lie on the commanded
        path before it, values past the maneuver on the commanded path after the rejoin.
    detection_distance, r_sphere, offset
        As in :data:`maneuver`.

    Returns
    -------
    position : ndarray (..., 2)
        Point in the maneuver frame of :data:`arc_centers` [m].
    turn_angle : float or ndarray
        Flight direction relative to the commanded path, positive towards the turn [rad]:
        ``0 -> chi1`` on region 1, ``chi1 -> -chi1`` on region 2, ``-chi1 -> 0`` on region 3.
    region : float or ndarray
        0 before the detection point, 1, 2, 3 on the arcs, 4 after the rejoin.

    Notes
    -----
    Region 1 is the circle of radius R2 (Eq. 4.8) tangent to the path at the detection point,
    region 2 the avoidance circle around the obstacle, region 3 the mirror of region 1; the
    arcs meet at the tangent points, where the flight direction is ``+-chi1`` (Eq. 4.17).

    Examples
    --------
    >>> from ccm_opt.models.geometry import maneuver, three_arc_point
    >>> total = maneuver.named(30.0, 75.0, 50.0)["total_length"]
    >>> pos, angle, region = three_arc_point(total + 1.0, 75.0, 50.0)
    >>> [round(float(p), 9) for p in pos], round(angle, 9) + 0.0, region
    ([151.0, 0.0], 0.0, 4.0)
    """
    rr = r2.casadi(dd, rs, h)
    chi1, _ = tangent_angles.casadi(rr, rs, h)
    d = effective_detection_distance.casadi(dd, h)
    l1, l2 = rr * chi1, 2 * rs * chi1
    c1, c2, c3 = ca.vertcat(0, rr), ca.vertcat(d, -h), ca.vertcat(2 * d, rr)
    th1 = s / rr
    th2 = chi1 - (s - l1) / rs
    th3 = -chi1 + (s - l1 - l2) / rr
    end = 2 * l1 + l2
    p0 = ca.vertcat(s, 0)
    p1 = c1 - rr * _left(th1)
    p2 = c2 + rs * _left(th2)
    p3 = c3 - rr * _left(th3)
    p4 = ca.vertcat(2 * d + s - end, 0)
    cases = [(s < 0, p0, 0, 0), (s < l1, p1, th1, 1), (s < l1 + l2, p2, th2, 2)]
    cases.append((s < end, p3, th3, 3))
    pos, angle, region = p4, ca.SX(0), ca.SX(4)
    for cond, p, th, k in reversed(cases):
        pos = ca.if_else(cond, p, pos)
        angle = ca.if_else(cond, th, angle)
        region = ca.if_else(cond, k, region)
    return pos, angle, region


_SHARP_OUT = [
    "alpha",
    "tangent_length",
    "ell",
    ("length", (3, 1)),
    ("duration", (3, 1)),
    "total_length",
    "total_duration",
]


@symbolic(["speed", "detection_distance", "r_sphere", "offset"], _SHARP_OUT, defaults=_OFFSET)
def sharp_maneuver(v, dd, rs, h):
    """Geometry of the sharp-turn variant: tangent, avoidance circle, mirrored tangent (Eq. 4.1).

    Parameters
    ----------
    speed, detection_distance, r_sphere, offset
        As in :data:`maneuver`.

    Returns
    -------
    alpha : float or ndarray
        Instantaneous heading change at detection onto the tangent of the avoidance circle,
        ``asin(R_sphere / dd) - atan2(offset, d)`` [rad]; Eq. 4.1 for ``offset = 0``.
    tangent_length : float or ndarray
        Length of the tangent from the detection point, ``sqrt(dd**2 - R_sphere**2)`` [m].
    ell : float or ndarray
        Distance of the tangent points from the commanded path, ``tangent_length sin(alpha)``
        [m]; the avoidance circle is left when the distance falls below it again.
    length : ndarray (..., 3)
        Lengths of the tangent, of the arc (``2 alpha R_sphere``) and of the mirrored tangent [m].
    duration : ndarray (..., 3)
        Times on each part, ``length / V`` [s].
    total_length, total_duration : float or ndarray
        Path length [m] and duration [s] of the whole maneuver.

    Notes
    -----
    The heading jumps by ``+alpha`` at detection and by ``-alpha`` back on the commanded path:
    the lateral acceleration is impulsive there, which is why the thesis replaces this turn by
    the curvature maneuver.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.geometry import sharp_maneuver
    >>> m = sharp_maneuver(30.0, 100.0, 50.0)
    >>> round(float(np.degrees(m[0])), 6), round(m[2], 6)
    (30.0, 43.30127)
    """
    d = effective_detection_distance.casadi(dd, h)
    alpha = sharp_turn_angle.casadi(rs, dd) - ca.atan2(h, d)
    lt = ca.sqrt(dd**2 - rs**2)
    length = ca.vertcat(lt, 2 * alpha * rs, lt)
    duration = length / v
    return alpha, lt, lt * ca.sin(alpha), length, duration, ca.sum1(length), ca.sum1(duration)


@symbolic(
    ["arc_length", "detection_distance", "r_sphere", "offset"],
    [("position", (2, 1)), "turn_angle", "region"],
    defaults=_OFFSET,
)
def sharp_turn_point(s, dd, rs, h):
    """Exact point of the sharp-turn variant at a given arc length (Eq. 4.1, Fig. 7).

    Parameters
    ----------
    arc_length : float or array_like
        Distance flown since the detection point [m] (negative: before it).
    detection_distance, r_sphere, offset
        As in :data:`maneuver`.

    Returns
    -------
    position : ndarray (..., 2)
        Point in the maneuver frame of :data:`arc_centers` [m].
    turn_angle : float or ndarray
        Flight direction relative to the commanded path [rad]: ``alpha`` on the tangent,
        ``alpha -> -alpha`` on the avoidance circle, ``-alpha`` on the mirrored tangent, 0 after.
    region : float or ndarray
        0 before detection, 1 tangent, 2 avoidance circle, 3 mirrored tangent, 4 rejoined.

    Examples
    --------
    >>> from ccm_opt.models.geometry import sharp_maneuver, sharp_turn_point
    >>> total = sharp_maneuver(30.0, 100.0, 50.0)[5]
    >>> pos, angle, region = sharp_turn_point(total + 1.0, 100.0, 50.0)
    >>> [round(float(p), 9) + 0.0 for p in pos], region
    ([201.0, 0.0], 4.0)
    """
    d = effective_detection_distance.casadi(dd, h)
    alpha = sharp_turn_angle.casadi(rs, dd) - ca.atan2(h, d)
    lt = ca.sqrt(dd**2 - rs**2)
    l2 = 2 * alpha * rs
    c2 = ca.vertcat(d, -h)
    out1 = ca.vertcat(ca.cos(alpha), ca.sin(alpha))
    back = ca.vertcat(ca.cos(alpha), -ca.sin(alpha))
    th2 = alpha - (s - lt) / rs
    end = 2 * lt + l2
    p0 = ca.vertcat(s, 0)
    p1 = s * out1
    p2 = c2 + rs * _left(th2)
    p3 = c2 + rs * _left(-alpha) + (s - lt - l2) * back
    p4 = ca.vertcat(2 * d + s - end, 0)
    cases = [(s < 0, p0, 0, 0), (s < lt, p1, alpha, 1), (s < lt + l2, p2, th2, 2)]
    cases.append((s < end, p3, -alpha, 3))
    pos, angle, region = p4, ca.SX(0), ca.SX(4)
    for cond, p, th, k in reversed(cases):
        pos = ca.if_else(cond, p, pos)
        angle = ca.if_else(cond, th, angle)
        region = ca.if_else(cond, k, region)
    return pos, angle, region


__test__ = doctests(globals())
