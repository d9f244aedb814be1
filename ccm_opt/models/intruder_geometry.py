"""The three-arc maneuver against an intruder at constant velocity: the encounter geometry.

The thesis's curvature maneuver (Ch. 4) turns away on an arc of radius R2 (Eq. 4.8), flies
the arc of radius ``r_sphere`` around the avoidance centre and turns back on R2, at constant
speed V. Against a moving obstacle the same three arcs are flown around the obstacle's
*predicted* position at passage: where the intruder will be when the vehicle reaches the
middle of region 2 (the point of closest approach to the avoidance centre in the static
geometry).

Frames. The *encounter frame* has its origin at the detection point, its x axis along the
commanded path and its y axis to the left of it; at detection the obstacle centre is at
``(dd, 0)`` and the intruder moves with velocity ``U (cos theta, sin theta)``, ``theta`` the
crossing angle (0: the same direction as the vehicle, an overtaking; pi: head-on; pi/2:
crossing from right to left; a negative angle crosses from left to right). ``side`` is the
side of the turn, +1 to the left and -1 to the right. The maneuver is computed in the
*maneuver frame* of :data:`~ccm_opt.models.geometry.arc_centers` (y towards the turn), where
the intruder's velocity is ``u = U (cos theta, side sin theta)``; positions are returned in
the encounter frame. The motion is planar: an intruder moving out of the plane of the
maneuver is a later extension.

Every function is a :class:`~ccm_opt._casadi.SymbolicFunction` (numpy broadcasting, or its
``.casadi`` inside CasADi expressions). With ``intruder_speed = 0`` every output equals the
static geometry's (:mod:`~ccm_opt.models.geometry`), expression for expression.
"""

from __future__ import annotations

import casadi as ca

from .._casadi import doctests, symbolic
from . import geometry

__all__ = [
    "CLEARANCE_SAMPLES",
    "NEWTON_STEPS",
    "encounter_clearance",
    "encounter_costs",
    "encounter_point",
    "predicted_passage",
]

NEWTON_STEPS = 8
"""Newton steps, unrolled in the expression, on the fixed point of the passage time."""

CLEARANCE_SAMPLES = 16
"""Sample intervals per region of the clearance bound (:data:`encounter_clearance`)."""

_CASE = ["speed", "detection_distance", "intruder_speed", "crossing_angle", "side", "r_sphere"]


def _velocity(u, theta, side):
    """The intruder's velocity in the maneuver frame (y towards the turn)."""
    return u * ca.cos(theta), side * u * ca.sin(theta)


def _passage_parts(v, dd, ux, uy, rs, t):
    """Along-path distance, offset, range, R2, chi1 and the passage time if passage is at t."""
    d = dd + ux * t
    h = -uy * t
    rng = ca.sqrt(d**2 + h**2)
    rr = geometry.r2.casadi(rng, rs, h)
    chi1, _ = geometry.tangent_angles.casadi(rr, rs, h)
    return d, h, rng, rr, chi1, chi1 * (rr + rs) / v


def _passage(v, dd, ux, uy, rs):
    """The fixed point ``t = T(t)`` by unrolled Newton steps from the static passage time."""
    ts = ca.SX.sym("t")
    syms = [ca.SX.sym(n) for n in ("v", "dd", "ux", "uy", "rs")]
    tp = _passage_parts(*syms, ts)[-1]
    step = ca.Function("passage_step", [*syms, ts], [tp, ca.jacobian(tp, ts)])
    t0 = _passage_parts(v, dd, ux, uy, rs, 0.0)[-1]
    # start from the fixed point of T ~ T0 d / dd (linear in t), and never step past the time
    # a head-on intruder reaches the detection point (d = 0), where the geometry ends
    t = t0 / ca.fmax(1 - ux * t0 / dd, 0.05)
    t_max = ca.if_else(ux < 0, 0.999 * dd / ca.fmax(-ux, 1e-300), 1e300)
    for _ in range(NEWTON_STEPS):
        tp, slope = step(v, dd, ux, uy, rs, t)
        # 1 - T' >= 1 - U/V > 0 while the vehicle closes; the floor only guards a trial point
        t = ca.fmin(t - (t - tp) / ca.fmax(1 - slope, 0.05), t_max)
    d, h, rng, rr, chi1, tp = _passage_parts(v, dd, ux, uy, rs, t)
    return t, d, h, rng, rr, chi1, t - tp


_PASSAGE_OUT = ["t_pass", "along", "offset", "range", "r2", "chi1", "residual"]


@symbolic(_CASE, _PASSAGE_OUT)
def predicted_passage(v, dd, u, theta, side, rs):
    """The obstacle's predicted position at passage and the three arcs around it (Eq. 4.8).

    Parameters
    ----------
    speed : float or array_like
        Vehicle speed V [m/s].
    detection_distance : float or array_like
        Distance dd to the obstacle centre at detection, the obstacle on the path [m].
    intruder_speed : float or array_like
        Obstacle speed U [m/s] (0: the static case).
    crossing_angle : float or array_like
        Angle theta of the intruder's velocity from the vehicle's commanded velocity [rad].
    side : float or array_like
        Side of the turn: +1 left, -1 right.
    r_sphere : float or array_like
        Radius R of region 2's arc around the predicted point [m].

    Returns
    -------
    t_pass : float or ndarray
        Time t_p from detection to the middle of region 2 [s].
    along : float or ndarray
        Along-path distance ``d = dd + u_x t_p`` of the predicted point [m].
    offset : float or ndarray
        Its lateral offset ``h = -u_y t_p`` from the path, positive away from the turn [m]
        (the ``offset`` of :mod:`~ccm_opt.models.geometry`).
    range : float or ndarray
        ``sqrt(d**2 + h**2)``, the detection distance of the maneuver flown [m].
    r2 : float or ndarray
        Radius R2 of regions 1 and 3 (Eq. 4.8, off-path form) [m].
    chi1 : float or ndarray
        Turn angle of region 1 (Eq. 4.17) [rad].
    residual : float or ndarray
        ``t_p - T(t_p)`` after the Newton steps [s] (0 at the fixed point).

    Notes
    -----
    The vehicle reaches the middle of region 2 after flying region 1 (``R2 chi1``) and half
    of region 2 (``R chi1``): ``T = chi1 (R2 + R) / V`` (Eqs. 4.8, 4.17), where R2 and chi1
    are those of the off-path geometry with the predicted point ``c_p = c_0 + u t_p``, i.e.
    ``d = dd + u_x t_p`` and ``h = -u_y t_p``. The passage time solves ``t_p = T(t_p)``.
    For a large range ``T ~ d / V``, so ``T'(t) ~ u_x / V``: while the vehicle closes on the
    intruder (``V > u_x``) ``t - T(t)`` is increasing and Newton's method from the static
    passage time converges. The steps start from the fixed point of the linear model
    ``T ~ T0 d / dd`` (``T0`` the static passage time) and are capped below the time
    ``dd / (-u_x)`` at which a head-on intruder would reach the detection point;
    :data:`NEWTON_STEPS` steps are unrolled in the expression (so
    CasADi differentiates the converged map, the implicit function theorem's derivative to
    the residual's order). With ``U = 0``, ``T`` does not depend on ``t``, every Newton step
    is exactly zero and the outputs are the static geometry's.

    Examples
    --------
    >>> from ccm_opt.models.intruder_geometry import predicted_passage
    >>> p = predicted_passage.named(75.0, 300.0, 0.0, 0.0, 1.0, 157.0)
    >>> round(p["range"], 9), round(p["r2"], 4)
    (300.0, 208.1242)
    >>> head_on = predicted_passage.named(75.0, 600.0, 25.0, 3.14159265, 1.0, 157.0)
    >>> round(head_on["along"] + 25.0 * head_on["t_pass"], 6), abs(head_on["residual"]) < 1e-9
    (600.0, True)
    """
    ux, uy = _velocity(u, theta, side)
    return _passage(v, dd, ux, uy, rs)


_COSTS_OUT = ["a_region2", "a_region13", "total_duration", "thesis", "energy", "energy_time"]


@symbolic([*_CASE, "time_weight"], _COSTS_OUT, defaults={"time_weight": 0.0})
def encounter_costs(v, dd, u, theta, side, rs, w):
    """Accelerations and the three objectives of the maneuver flown (Eqs. 3.6, 6.8, 6.14).

    Parameters
    ----------
    speed, detection_distance, intruder_speed, crossing_angle, side, r_sphere
        As in :data:`predicted_passage`.
    time_weight : float or array_like, default 0
        Price on time of ``energy_time`` [m^2/s^4].

    Returns
    -------
    a_region2 : float or ndarray
        ``V**2 / R`` [m/s^2] (Eq. 3.6).
    a_region13 : float or ndarray
        ``V**2 / R2`` [m/s^2] (Eq. 3.6 with Eq. 4.8).
    total_duration : float or ndarray
        Duration of the three arcs [s].
    thesis : float or ndarray
        ``a_region2**2 + a_region13**2`` [m^2/s^4] (Eq. 6.14's L).
    energy : float or ndarray
        Integral of ``a_lat**2`` over the maneuver [m^2/s^3] (Eq. 6.8).
    energy_time : float or ndarray
        ``energy + time_weight * total_duration`` [m^2/s^3].

    Notes
    -----
    The maneuver flown is the static one with the detection distance ``range`` and the offset
    ``offset`` of :data:`predicted_passage`, so each objective is the function of
    :mod:`~ccm_opt.models.objectives` evaluated on it; for ``U = 0`` they are the very same.

    Examples
    --------
    >>> from ccm_opt import G0
    >>> from ccm_opt.models.intruder_geometry import encounter_costs
    >>> c = encounter_costs.named(75.0, 300.0, 0.0, 0.0, 1.0, 157.0)
    >>> round(c["thesis"] / G0**2, 2)
    20.94
    """
    ux, uy = _velocity(u, theta, side)
    _, _, h, rng, rr, _, _ = _passage(v, dd, ux, uy, rs)
    m = geometry.maneuver.named(v, rng, rs, h)
    thesis = geometry.pointwise_cost.casadi(v, rng, rs, h)
    energy = geometry.energy_integral.casadi(v, rng, rs, h)
    a2 = geometry.lateral_acceleration.casadi(v, rs)
    a13 = geometry.lateral_acceleration.casadi(v, rr)
    return a2, a13, m["total_duration"], thesis, energy, energy + w * m["total_duration"]


def _left(theta):
    return ca.vertcat(-ca.sin(theta), ca.cos(theta))


def _arcs(v, d, h, rr, rs, chi1):
    """The three arcs: (center, radius, sign, start angle, end angle, start time) each."""
    l1, l2 = rr * chi1, 2 * rs * chi1
    return [
        (ca.vertcat(0, rr), rr, -1, 0 * chi1, chi1, 0 * chi1),
        (ca.vertcat(d, -h), rs, 1, chi1, -chi1, l1 / v),
        (ca.vertcat(2 * d, rr), rr, -1, -chi1, 0 * chi1, (l1 + l2) / v),
    ]


_N_CLEAR = 3 * CLEARANCE_SAMPLES + 1


@symbolic(
    [*_CASE, "protected_radius"],
    [("clearance", (_N_CLEAR, 1)), "distance_bound", "sample_distance"],
)
def encounter_clearance(v, dd, u, theta, side, rs, rp):
    """Certified clearance of the planned path from the moving obstacle (Eq. 6.11 extended).

    Parameters
    ----------
    speed, detection_distance, intruder_speed, crossing_angle, side, r_sphere
        As in :data:`predicted_passage`.
    protected_radius : float or array_like
        The distance r_p to the obstacle's centre the path must keep [m] (the obstacle
        radius, as Eq. 6.11 asks of R in the static case).

    Returns
    -------
    clearance : ndarray (..., 3 N + 1)
        Constraint values ``(r_p**2 - L_j) / (r_p + R) <= 0`` (N =
        :data:`CLEARANCE_SAMPLES`): one per sample interval of each region (``L_j`` a lower
        bound of the squared distance over the interval), then one for the straight flight
        after the rejoin [m]. For ``U = 0`` the region-2 entries are
        exactly ``r_p - R``, today's obstacle constraint of Eq. 6.11.
    distance_bound : float or ndarray
        ``sqrt(max(min_j L_j, 0))``: a lower bound of the distance to the moving centre over
        the whole maneuver and after it [m].
    sample_distance : float or ndarray
        The least distance at the sample points and after the rejoin [m] (an upper bound of
        the true minimum).

    Notes
    -----
    Let ``p(t)`` be the path, ``c(t) = c_0 + u t`` the obstacle and ``c_p = c(t_p)`` the
    predicted point. Write ``q = p - c_p`` and ``w = c - c_p = u (t - t_p)``; the squared
    distance is ``G = |q - w|**2 = R**2 + phi + psi`` with ``phi = |q|**2 - R**2`` and
    ``psi = -2 q.w + |w|**2``.

    * ``phi >= 0`` everywhere: region 2 runs on the circle of radius R around ``c_p``
      (``phi = 0``, set exactly) and regions 1 and 3 on circles tangent to it from outside.
      On region 1 ``phi`` decreases monotonically towards the tangent point (the distance
      from a circle's point to an outside point grows with the angle from the nearest point,
      up to pi, and ``chi1 < pi``), on region 3 it increases, so over a sample interval its
      least value is at the end nearer region 2.
    * ``psi'' = -2 q''.w - 4 q'.u + 2 U**2``, with ``|q''| = a`` (the arc's lateral
      acceleration), ``|q'| = V``: ``|psi''| <= M = 2 a U tau + 4 V U + 2 U**2``, ``tau``
      the largest ``|t - t_p|`` on the interval. A function with ``|f''| <= M`` lies above
      its chord less ``M (t - t_a)(t_b - t) / 2 <= M dt**2 / 8``, so over the interval
      ``psi >= min(psi_a, psi_b) - M dt**2 / 8``.

    Hence ``G >= R**2 + phi_near + psi_end - M dt**2 / 8`` for both ends. Directly,
    ``G'' = 2 |p' - u|**2 + 2 (p - c).p''``, where ``|p' - u| <= W = |p'(t_a) - u| +
    V dtheta`` (the tangent turns by the interval's arc angle ``dtheta``) and
    ``|p - c| <= sqrt(max(G_a, G_b)) + W dt / 2``; so also ``G >= G_end - (2 W**2 + 2 a
    (sqrt(max(G_a, G_b)) + W dt / 2)) dt**2 / 8``, which is the tighter bound when the
    relative velocity is small (an overtaking). ``L`` is the larger of the two bounds of the
    interval, each taken at its lower end: one constraint per interval (continuous, and
    smooth but where the bound in use or the end switches). The first margin is
    proportional to U and the first bound the larger one in the static case, so the static
    problem is unchanged (``L = G = R**2`` on region 2). After the rejoin the vehicle flies
    straight with relative velocity ``v_r`` from relative position ``r``, and the least
    squared distance ahead is ``|r|**2 - max(0, -r.v_r)**2 / |v_r|**2`` in closed form
    (continuously differentiable).

    Examples
    --------
    >>> from ccm_opt.models.intruder_geometry import encounter_clearance
    >>> c, bound, sample = encounter_clearance(75.0, 300.0, 0.0, 0.0, 1.0, 157.0, 50.0)
    >>> round(float(c.max()), 9), round(bound, 9), round(sample, 9)
    (-107.0, 157.0, 157.0)
    """
    ux, uy = _velocity(u, theta, side)
    t_p, d, h, _, rr, chi1, _ = _passage(v, dd, ux, uy, rs)
    n = CLEARANCE_SAMPLES
    uvec = ca.vertcat(ux, uy)
    cp = ca.vertcat(d, -h)
    c0 = ca.vertcat(dd, 0)
    bounds, samples = [], []
    for region, (center, radius, sign, a0, a1, t0) in enumerate(_arcs(v, d, h, rr, rs, chi1)):
        a_lat = v**2 / radius
        phi, psi, times, gs, rel_speed = [], [], [], [], []
        dang = (a1 - a0) / n
        for k in range(n + 1):
            ang = a0 + dang * k
            t = t0 + radius * ca.fabs(a1 - a0) * k / (n * v)
            p = center + sign * radius * _left(ang)
            full = ca.sumsqr(p - cp)
            g = ca.sumsqr(p - (c0 + uvec * t))
            phi.append(0 * full if region == 1 else ca.fmax(full - rs**2, 0))
            psi.append(g - full)
            times.append(t)
            gs.append(g)
            # the vehicle's velocity, tangent to the arc, less the intruder's
            tangent = -sign * v * ca.vertcat(ca.cos(ang), ca.sin(ang)) * ca.sign(dang)
            rel_speed.append(ca.norm_2(tangent - uvec))
            samples.append(g)
        for k in range(n):
            near = phi[k + 1] if region == 0 else phi[k]
            dt = times[k + 1] - times[k]
            tau = ca.fmax(ca.fabs(times[k] - t_p), ca.fabs(times[k + 1] - t_p))
            margin = (2 * a_lat * u * tau + 4 * v * u + 2 * u**2) * dt**2 / 8
            w_max = rel_speed[k] + v * ca.fabs(dang)
            reach = ca.sqrt(ca.fmax(gs[k], gs[k + 1])) + w_max * dt / 2
            direct = (2 * w_max**2 + 2 * a_lat * reach) * dt**2 / 8
            split = rs**2 + near + ca.fmin(psi[k], psi[k + 1]) - margin
            bounds.append(ca.fmax(split, ca.fmin(gs[k], gs[k + 1]) - direct))
    t_end = (2 * rr + 2 * rs) * chi1 / v
    rel = ca.vertcat(2 * d, 0) - (c0 + uvec * t_end)
    vrel = ca.vertcat(v - ux, -uy)
    ahead = ca.fmax(0, -ca.dot(rel, vrel))
    after = ca.sumsqr(rel) - ahead**2 / ca.fmax(ca.sumsqr(vrel), 1e-300)
    bounds.append(after)
    samples.append(after)
    low = ca.vertcat(*bounds)
    clearance = (rp**2 - low) / (rp + rs)
    least = ca.mmin(low)
    return (
        clearance,
        ca.sqrt(ca.fmax(least, 0)),
        ca.sqrt(ca.fmax(ca.mmin(ca.vertcat(*samples)), 0)),
    )


@symbolic(["time", *_CASE], [("vehicle", (2, 1)), ("obstacle", (2, 1)), "region"])
def encounter_point(s_t, v, dd, u, theta, side, rs):
    """Vehicle and obstacle positions at a time of the encounter (Ch. 4, Figs. 8 and 10).

    Parameters
    ----------
    time : float or array_like
        Time since detection [s] (negative: on the commanded path before it).
    speed, detection_distance, intruder_speed, crossing_angle, side, r_sphere
        As in :data:`predicted_passage`.

    Returns
    -------
    vehicle : ndarray (..., 2)
        The vehicle on the three arcs around the predicted point, in the encounter frame [m].
    obstacle : ndarray (..., 2)
        The obstacle's centre, ``(dd, 0) + U t (cos theta, sin theta)`` [m].
    region : float or ndarray
        0 before detection, 1, 2, 3 on the arcs, 4 after the rejoin.

    Examples
    --------
    >>> from ccm_opt.models.intruder_geometry import encounter_point, predicted_passage
    >>> t = predicted_passage.named(75.0, 300.0, 10.0, 1.0, 1.0, 157.0)["t_pass"]
    >>> p, o, region = encounter_point(t, 75.0, 300.0, 10.0, 1.0, 1.0, 157.0)
    >>> round(float(((p - o) ** 2).sum() ** 0.5), 6), region
    (157.0, 2.0)
    """
    ux, uy = _velocity(u, theta, side)
    _, d, h, _, _, _, _ = _passage(v, dd, ux, uy, rs)
    rng = ca.sqrt(d**2 + h**2)
    pos, _, region = geometry.three_arc_point.casadi(v * s_t, rng, rs, h)
    # three_arc_point puts the predicted point at (sqrt(range^2 - h^2), -h) = (|d|, -h)
    vehicle = ca.vertcat(pos[0], side * pos[1])
    obstacle = ca.vertcat(dd + u * ca.cos(theta) * s_t, u * ca.sin(theta) * s_t)
    return vehicle, obstacle, region


__test__ = doctests(globals())
