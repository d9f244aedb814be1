"""The three-arc CCM against a moving obstacle: an intruder (Sec. 7.1's further work).

The thesis's algorithm is developed for stationary obstacles (Sec. 7.1). This law extends it:

* **Detection** is where the distance to the obstacle's centre *where it is now* falls to
  ``dd``, a switch located as an event: the law reads the time (``clock = True``), and its
  signals hold the obstacle's motion as a CasADi expression of it (:func:`intruder_signals`).
  With ``trigger="tau"`` the maneuver starts earlier when the time to the protected range,
  DO-365's modified tau, falls below a threshold (:data:`tau_trigger_signal`), as
  detect-and-avoid alerting does: a fast intruder is then met in time.
* **The decision** is the collision-cone test in relative velocity
  (:data:`~ccm_opt.models.cone.collision_cone`, Chakravarthy and Ghose 1998): an intruder on a
  non-colliding course is not avoided.
* **The maneuver** is the thesis's three arcs (or the sharp turn) around a *virtual static
  obstacle*: the intruder's predicted position at passage, with a planning radius ``R'`` and
  a side chosen so that the planned path keeps ``r_sphere`` clear of the moving obstacle over
  the whole flight (:func:`plan_intruder`). The regions then switch on the virtual obstacle's
  signals exactly as the static law's do, and the vehicle rejoins its commanded line.

For an obstacle at rest the replay flies the static law
(:class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance`), which this one reduces to
(``c_p = c``, ``R' = r_sphere``).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import casadi as ca
import numpy as np

from ..._casadi import columns_call, doctests, scalar_call, symbolic
from ..._validation import check_choice, real_number
from ...errors import InvalidParameterError
from ...models.cone import collision_cone
from ...models.geometry import maneuver as three_arc_maneuver
from ...models.geometry import sharp_maneuver, sharp_turn_point, three_arc_point
from ...models.kinematics import range_rate, turn_acceleration
from ..obstacles import Track, next_prediction_change
from .base import (
    TANGENT_TOL,
    Event,
    ManeuverPlan,
    ParameterLayout,
    Region,
    RegionLaw,
    within_detection,
)
from .paths import _plan_pieces
from .planar import ReactiveGuidance, plan_about, plane_frame
from .signals import SIGNALS, guidance_signals
from .vector3 import _cos_sin, _cross3, _dot3, _norm3, _rows_cross3, _rows_dot3

__all__ = [
    "TRIGGERS",
    "IntruderGuidance",
    "clocked_turn_command",
    "intruder_parameters",
    "intruder_signals",
    "intruder_vector",
    "plan_intruder",
    "tau_trigger_signal",
]

TRIGGERS = ("range", "tau")
"""What starts the intruder law's maneuver: ``"range"``, the distance to the obstacle falling
to ``dd`` (the thesis's detection); ``"tau"``, that or DO-365's modified tau falling below a
threshold within the sensor's range (:data:`tau_trigger_signal`)."""

_ALERTING = (("tau_trigger", 1), ("dmod", 1), ("sensor_range", 1))

_SCAN = 20  # planning radii scanned between r_sphere and the detection range
_PER_REGION = 48  # samples of each region of a candidate path
_FIXED_POINT_TOL = 1e-12  # relative change of the passage point that ends the iteration
_FIXED_POINT_MAX = 60
_DD_GROWTH = 64.0  # search bound of the sufficient detection distance, in units of dd
_DD_STEPS = 14  # bisection steps on it
_KEPT_SAMPLES = 257  # samples of each piece of a plan checked against a new prediction
_GEOMETRY = ("a_lat", "duration")  # the outputs of a maneuver the planner reads
_CLOSEST = ("miss_distance", "time_to_closest")


@symbolic([("state", 7), ("parameters", 3)], [("acceleration", (3, 1))])
def clocked_turn_command(x, omega):
    """The turn command of a law with a clock: ``omega x v`` (Eqs. 3.6, 4.7).

    Parameters
    ----------
    state : array_like, shape (..., 7)
        ``[position, velocity, time]`` [m, m/s, s].
    parameters : array_like, shape (..., 3)
        Turn-rate vector ``omega`` [rad/s].

    Returns
    -------
    ndarray, shape (..., 3)
        :data:`~ccm_opt.models.kinematics.turn_acceleration` of the velocity.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.intruder import clocked_turn_command
    >>> clocked_turn_command([0, 0, 0, 30, 0, 0, 4.0], [0, 0, 0.6])
    array([ 0., 18.,  0.])
    """
    return turn_acceleration.casadi(x[3:6], omega)


@symbolic(
    [("relative_position", 3), ("relative_velocity", 3), "tau_trigger", "dmod"],
    ["tau_signal"],
)
def tau_trigger_signal(r, v, tau, dmod):
    """A smooth event function that falls through 0 where the modified tau falls to ``tau``.

    Parameters
    ----------
    relative_position : array_like, shape (..., 3)
        ``r = p_intruder - p_own`` [m] (the conventions of :mod:`~ccm_opt.models.well_clear`).
    relative_velocity : array_like, shape (..., 3)
        ``v = v_own - v_intruder`` [m/s]; the separation evolves as ``r - v t``.
    tau_trigger : float or array_like
        The threshold ``T`` [s] (positive).
    dmod : float or array_like
        DMOD ``D`` [m] (non-negative; 0 gives the classical tau, range over closure rate).

    Returns
    -------
    float or ndarray
        ``g = (|r|**2 - D**2 - T r.v) / (|r| + D)`` [m]: negative exactly where
        ``tau_mod < T`` while closing (or within DMOD while not diverging fast), positive
        while diverging outside DMOD.

    Notes
    -----
    DO-365's modified tau (:data:`~ccm_opt.models.well_clear.modified_tau`), with the range
    ``rho = |r|`` and its rate ``rho' = -r.v / rho``, is
    ``tau_mod = -(rho**2 - D**2) / (rho rho') = (rho**2 - D**2) / (r.v)`` outside DMOD while
    closing (``r.v > 0``). There, multiplying ``tau_mod < T`` by ``r.v > 0``,

    ``tau_mod < T  <=>  N = rho**2 - D**2 - T r.v < 0``,

    and ``g = N / (rho + D)`` has the sign of ``N``. Why this is a good event function:

    * it divides by ``rho + D``, never by the closure rate: ``tau_mod`` itself jumps from
      ``+inf`` to finite where ``r.v`` passes 0 and is ``0/0``-prone near it, ``N`` is a
      polynomial of the state, smooth everywhere, and so is ``g`` for ``rho + D > 0`` (all
      but a collision with ``D = 0``);
    * diverging outside DMOD (``r.v <= 0``, ``rho > D``) both terms of ``N`` are positive:
      no alert, as ``tau_mod = +inf`` gives none; within DMOD while closing ``N < 0``, as
      ``tau_mod = 0`` alerts;
    * it is a distance: ``g = rho - D - T rho rho' / (rho + D)``, for ``D = 0`` the range
      ``T`` seconds ahead on its tangent, ``rho + T rho'`` (the replay's switch tolerance and
      Newton steps act on metres, as for ``|p - c| - dd``);
    * along the straight relative motion ``N(t)`` is the quadratic
      ``|v|**2 t**2 - (2 r.v - T |v|**2) t + (rho**2 - D**2 - T r.v)``: its first
      root is the trigger's time in closed form, a simple root unless ``min tau_mod = T``.

    The one difference from the published definition: within DMOD while diverging faster
    than ``(D**2 - rho**2) / (T rho)`` the signal is positive where ``tau_mod`` is 0; a
    straight approach is inside DMOD only after its alert, which this signal raised on
    entry (``N < 0`` at ``rho = D`` while closing).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.intruder import tau_trigger_signal
    >>> round(float(tau_trigger_signal([3000.0, 0, 0], [100.0, 0, 0], 20.0, 0.0)), 9)
    1000.0
    >>> float(tau_trigger_signal([3000.0, 0, 0], [-100.0, 0, 0], 20.0, 0.0))  # diverging
    5000.0
    """
    rr = ca.dot(r, r)
    scale = ca.sqrt(rr) + dmod
    return (rr - dmod**2 - tau * ca.dot(r, v)) / ca.if_else(scale > 0, scale, 1)


def intruder_parameters(breakpoints: int, trigger: str = "range") -> ParameterLayout:
    """The intruder law's signal parameters, by name.

    The obstacle's motion (its centre at ``t = 0`` relative to the segment's start and its
    velocity), the static law's parameters
    (:data:`~ccm_opt.sim.guidance.planar.PLANAR_PARAMETERS` but the centre), then per waypoint of a
    :class:`~ccm_opt.sim.obstacles.Track` its time and velocity change; for the tau trigger
    then ``tau_trigger``, ``dmod`` and ``sensor_range``.

    Parameters
    ----------
    breakpoints : int
        The number of waypoints after the first.
    trigger : {"range", "tau"}, default "range"
        The law's trigger (:data:`TRIGGERS`).

    Returns
    -------
    ParameterLayout

    Examples
    --------
    >>> from ccm_opt.sim.guidance.intruder import intruder_parameters
    >>> layout = intruder_parameters(1)
    >>> layout.size, layout.names[-2:]
    (18, ('break_time_0', 'velocity_change_0'))
    >>> intruder_parameters(0, "tau").names[-3:]
    ('tau_trigger', 'dmod', 'sensor_range')
    """
    return _intruder_parameters(int(breakpoints), trigger == "tau")


@functools.lru_cache(maxsize=32)
def _intruder_parameters(breakpoints: int, tau: bool) -> ParameterLayout:
    waypoints = []
    for j in range(int(breakpoints)):
        waypoints += [(f"break_time_{j}", 1), (f"velocity_change_{j}", 3)]
    if tau:
        waypoints += list(_ALERTING)
    return ParameterLayout(
        ("center_at_zero", 3),
        ("velocity", 3),
        ("detection_distance", 1),
        ("path_origin", 3),
        ("avoid_direction", 3),
        ("ell", 1),
        *waypoints,
    )


def intruder_vector(
    center_at_zero,
    velocity,
    detection_distance,
    path_origin,
    avoid_direction,
    ell,
    breaks,
    alerting=None,
) -> np.ndarray:
    """The parameters of :func:`intruder_signals` packed by name (:func:`intruder_parameters`).

    Parameters
    ----------
    center_at_zero, velocity : array_like (3,)
        The obstacle's centre at ``t = 0`` [m] (relative to the segment's start) and velocity
        [m/s].
    detection_distance : float
        ``dd`` [m] (or the distance that ends the region).
    path_origin, avoid_direction : array_like (3,)
        The commanded line's origin [m] (relative to the segment's start) and the avoidance
        direction.
    ell : float
        The ``path_offset`` threshold [m].
    breaks : array_like (k, 4)
        Per waypoint its time [s] and velocity change [m/s].
    alerting : (float, float, float), optional
        For the tau trigger: ``tau_trigger`` [s], ``dmod`` [m] and ``sensor_range`` [m]
        (:func:`intruder_parameters` with ``trigger="tau"``); None for the range trigger.

    Returns
    -------
    ndarray (14 + 4 k,), or (17 + 4 k,) with ``alerting``

    Examples
    --------
    >>> from ccm_opt.sim.guidance.intruder import intruder_vector
    >>> intruder_vector([1, 0, 0], [0, 0, 0], 75.0, [0, 0, 0], [0, 1, 0], 4.0, []).size
    14
    """
    breaks = np.reshape(np.asarray(breaks, dtype=float), (-1, 4))
    waypoints = {}
    for j, row in enumerate(breaks):
        waypoints[f"break_time_{j}"], waypoints[f"velocity_change_{j}"] = row[0], row[1:]
    trigger = "range"
    if alerting is not None:
        trigger = "tau"
        waypoints.update(zip((name for name, _ in _ALERTING), alerting, strict=True))
    return intruder_parameters(len(breaks), trigger).pack(
        center_at_zero=center_at_zero,
        velocity=velocity,
        detection_distance=detection_distance,
        path_origin=path_origin,
        avoid_direction=avoid_direction,
        ell=ell,
        **waypoints,
    )


def intruder_signals(breakpoints: int = 0, trigger: str = "range"):
    """The switching signals with the obstacle's motion in them, for a law with a clock.

    Parameters
    ----------
    breakpoints : int, default 0
        Number of velocity changes of the obstacle's motion (the interior waypoints of a
        :class:`~ccm_opt.sim.obstacles.Track`; 0 for a constant velocity).
    trigger : {"range", "tau"}, default "range"
        The law's trigger (:data:`TRIGGERS`): ``"tau"`` adds the output ``trigger``.

    Returns
    -------
    SymbolicFunction
        ``(state (7), parameters (14 + 4 breakpoints))`` to the outputs of
        :data:`~ccm_opt.sim.guidance.signals.SIGNALS`. The parameters are ``[c0 (3), u0 (3),
        dd, path origin (3), n (3), ell]`` then ``[T_k, du_k (3)]`` per breakpoint; for the
        tau trigger then ``[tau_trigger, dmod, sensor_range]``
        (:func:`intruder_parameters`), and a fifth output ``trigger``, the signal that ends
        the cruise: ``min(|p - c(t)| - dd, max(g, |p - c(t)| - sensor_range))`` with ``g``
        the :data:`tau_trigger_signal` of the relative state. It falls through 0 at the first
        of the range falling to ``dd`` and the modified tau falling below ``tau_trigger``
        within the sensor's range (a sensor range of inf: seen at any range).

    Notes
    -----
    A piecewise-linear motion is a sum of ramps, one CasADi expression of the time ``t``
    (the last state):

    ``c(t) = c0 + u0 t + sum_k du_k max(t - T_k, 0)``, ``u(t) = u0 + sum_k du_k [t > T_k]``,

    with ``u0`` the velocity of the track's first segment, ``du_k`` the change of velocity at
    its interior waypoint time ``T_k`` and ``c0 = w_0 - u0 T_0``; before the first and after
    the last waypoint it dead-reckons, as :class:`~ccm_opt.sim.obstacles.Track` does. A sum
    of ramps keeps the signal continuous across the waypoints, so detection is located by
    the replay's event search whatever the waypoint times are, without splitting the replay
    there. ``detection`` is ``|p - c(t)| - dd`` and ``range_rate`` the rate of that distance,
    with the relative velocity ``v - u(t)``; ``path_offset`` and ``heading_offset`` are those
    of :data:`~ccm_opt.sim.guidance.signals.guidance_signals` (the law passes ``u = 0`` and
    the virtual obstacle in regions 1-3, where the static law's signals switch).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.intruder import intruder_signals
    >>> q = [160, 0, 0, -20, 0, 0, 75.0, 0, 0, 0, 0, 1, 0, 4.0]
    >>> [round(float(s), 4) for s in intruder_signals(0)([0, 10, 0, 30, 0, 0, 3.0], q)]
    [25.4988, -49.7519, 6.0, 0.0]
    >>> sig = intruder_signals(0, "tau").named([0, 10, 0, 30, 0, 0, 3.0], [*q, 20.0, 0.0, 1e4])
    >>> round(float(sig["trigger"]), 4)  # 100.5 m closing at 50 m/s: tau 2.02 s, below 20 s
    -894.5384
    """
    # one function per (breakpoints, trigger), however the arguments are spelt: the replay
    # caches its compiled segments per function
    return _intruder_signals(int(breakpoints), trigger == "tau")


@functools.lru_cache(maxsize=32)
def _intruder_signals(k: int, tau: bool):
    layout = _intruder_parameters(k, tau)
    names = [*SIGNALS, "trigger"] if tau else list(SIGNALS)

    @symbolic([("state", 7), ("parameters", layout.size)], names)
    def signals(x, q):
        pos, vel, t = x[0:3], x[3:6], x[6]
        p = layout.unpack(q)
        center, u = p["center_at_zero"] + p["velocity"] * t, p["velocity"]
        for j in range(k):
            tk, du = p[f"break_time_{j}"], p[f"velocity_change_{j}"]
            center = center + du * ca.fmax(t - tk, 0)
            u = u + du * ca.if_else(t > tk, 1, 0)
        static = [p[name] for name in ("detection_distance", "path_origin", "avoid_direction")]
        relative = guidance_signals.casadi(pos, vel - u, center, *static, p["ell"])
        own = guidance_signals.casadi(pos, vel, center, *static, p["ell"])
        if not tau:
            return relative[0], relative[1], own[2], own[3]
        g = tau_trigger_signal.casadi(center - pos, vel - u, p["tau_trigger"], p["dmod"])
        seen = ca.fmax(g, ca.norm_2(pos - center) - p["sensor_range"])
        return relative[0], relative[1], own[2], own[3], ca.fmin(relative[0], seen)

    signals.name = f"intruder_signals_{k}" + ("_tau" if tau else "")
    return signals


def _motion_parameters(obstacle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``c0, u0`` and the breakpoints ``(K, 4)`` of :func:`intruder_signals`."""
    motion = obstacle.motion
    if isinstance(motion, Track):
        times, points, vel = motion._arrays
        c0 = points[0] - vel[0] * times[0]
        rows = [[times[j], *(vel[j] - vel[j - 1])] for j in range(1, len(vel))]
        return c0, vel[0].copy(), np.reshape(np.asarray(rows, dtype=float), (-1, 4))
    return np.asarray(obstacle.center), obstacle.velocity(0.0), np.zeros((0, 4))


# ------------------------------------------------------------------------- the planner
class _Encounter:
    """A candidate planner at one detection: paths around virtual obstacles, their clearance."""

    def __init__(self, scenario, pos, vel, center, u, maneuver) -> None:
        self.scenario, self.maneuver = scenario, maneuver
        self.pos, self.vel = pos, vel
        self.center, self.u = center, u
        # the same numbers on every machine, and the exported C's (vector3)
        self.speed = _norm3(vel)
        self.tangent = vel / self.speed
        side = plane_frame(scenario)[1]
        side = side - self.tangent * _dot3(side, self.tangent)
        self.side = side / _norm3(side)
        self.rs = float(scenario.r_sphere)
        self.a_max = float(scenario.vehicle.a_max)
        self.closing = self.speed + _norm3(u)

    def _geometry(self, c, radius, n, b):
        """Offsets of a virtual centre ``c`` and the maneuver around it (None: straight)."""
        rel = c - self.pos
        along, h, p = _dot3(rel, self.tangent), -_dot3(rel, n), _dot3(rel, b)
        dist = _norm3(rel)
        miss = math.hypot(h, p)
        if dist <= radius or along <= 0 or miss >= radius * (1.0 - TANGENT_TOL):
            return None  # the detection point inside, or the straight path clears it
        r_eff = math.sqrt(radius**2 - p**2)
        dd_eff = math.sqrt(max(dist**2 - p**2, 0.0))
        if self.maneuver == "curvature":
            m = scalar_call(three_arc_maneuver, self.speed, dd_eff, r_eff, h)
            a_lat = np.asarray(m["a_lat"]).ravel()
        else:
            m = scalar_call(sharp_maneuver, self.speed, dd_eff, r_eff, h)
            a_lat = np.array([0.0, self.speed**2 / r_eff, 0.0])
        duration = np.asarray(m["duration"], dtype=float).ravel()
        return dd_eff, r_eff, h, duration, a_lat

    def candidate(self, radius: float, turn: float, start=None) -> dict | None:
        """The plan around the fixed point ``c_p = c(t_p)`` at this radius and side (the
        iteration starts from the relative closest approach, or from ``start``'s)."""
        n = turn * self.side
        b = _cross3(self.tangent, n)
        if start is None:
            cone = scalar_call(collision_cone, self.center - self.pos, self.vel - self.u, self.rs)
            c = self.center + self.u * max(float(cone["time_to_closest"]), 0.0)
        else:
            c = start["center"]
        geo = None
        scale = _norm3(self.center - self.pos) + radius
        for _ in range(_FIXED_POINT_MAX):
            geo = self._geometry(c, radius, n, b)
            if geo is None:
                return None
            tau = float(geo[3][0] + 0.5 * geo[3][1])
            c_new = self.center + self.u * tau
            step = _norm3(c_new - c)
            c = c_new
            if step <= _FIXED_POINT_TOL * scale:
                break
        geo = self._geometry(c, radius, n, b)
        if geo is None:
            return None
        dd_eff, r_eff, h, duration, a_lat = geo
        distance = self.least_distance(dd_eff, r_eff, h, duration, a_lat, n)
        return dict(
            radius=radius,
            turn=turn,
            center=c,
            tau=tau,
            distance=distance,
            a_ok=bool(a_lat.max() <= self.a_max * (1 + 1e-9)),
        )

    def least_distance(self, dd_eff, r_eff, h, duration, a_lat, n) -> float:
        """A lower bound of the least distance from the planned path to the predicted centre.

        Each region is sampled; on each interval the squared distance is bounded below by its
        cubic Hermite interpolant less the interpolation error; after the rejoin both move
        straight and the closest approach is closed form.
        """
        point = _compiled(three_arc_point if self.maneuver == "curvature" else sharp_turn_point)
        edges = np.concatenate([[0.0], np.cumsum(duration)])
        tau = np.concatenate(
            [np.linspace(edges[k], edges[k + 1], _PER_REGION + 1) for k in range(3)]
        )
        region = np.repeat(np.arange(3), _PER_REGION + 1)
        # each region's ends taken just inside it: the sharp turn jumps its heading there
        lo, hi = self.speed * edges[region], self.speed * edges[region + 1]
        s = np.clip(self.speed * tau, lo * (1 + 1e-15), hi * (1 - 1e-15))
        xy, angle, _ = point(s, dd_eff, r_eff, h)
        xy = np.reshape(xy, (-1, 2))
        angle = np.reshape(angle, -1)
        x = self.pos + np.outer(xy[:, 0], self.tangent) + np.outer(xy[:, 1], n)
        cos, sin = _cos_sin(angle)
        xdot = self.speed * (np.outer(cos, self.tangent) + np.outer(sin, n))
        r = self.center + np.outer(tau, self.u) - x
        f = _rows_dot3(r, r)
        fd = 2 * _rows_dot3(r, self.u - xdot)
        # the three regions' intervals in one bound: between two regions an interval of no
        # width (the same tau, both ends on the path) bounds by its ends alone
        snaps = []
        for k in range(3):
            sl = slice(k * (_PER_REGION + 1), (k + 1) * (_PER_REGION + 1))
            snaps += [self._snap(tau[sl], f[sl], a_lat[k]), np.zeros(int(k < 2))]
        lower = _hermite_lower(tau, f, fd, np.concatenate(snaps))
        v_rel = self.tangent * self.speed - self.u
        tail = scalar_call(collision_cone, r[-1], v_rel, self.rs)
        after = tail["miss_distance"] ** 2 if tail["time_to_closest"] > 0 else f[-1]
        return math.sqrt(max(min(lower, after), 0.0))

    def _snap(self, tau, f, a_lat) -> np.ndarray:
        """Bound of ``|d^4 |r|^2 / dt^4|`` on each interval (Notes of :func:`plan_intruder`)."""
        v = self.speed
        if a_lat == 0.0:
            return np.zeros(len(f) - 1)
        rho = v**2 / a_lat
        # the distance within an interval: at most the larger end plus half the interval
        # flown at the closing speed bound
        d_hi = np.sqrt(np.maximum(f[:-1], f[1:])) + 0.5 * self.closing * np.diff(tau)
        return 2 * (d_hi * v**4 / rho**3 + 4 * self.closing * v**3 / rho**2 + 3 * v**4 / rho**2)

    # ---- the same, for many candidates at once (the scan): per element the operations above
    def _geometries(self, c, radius, n, b, t):
        """:meth:`_geometry` of each row of ``c``, ``radius``, ``n``, ``b`` (``t``: rows of the
        tangent): the mask of the rows with a maneuver, and for those ``dd_eff, r_eff, h,
        duration (k, 3), a_lat (k, 3)``."""
        rel = c - self.pos
        along = _rows_dot3(rel, t)
        h, p = -_rows_dot3(rel, n), _rows_dot3(rel, b)
        dist = np.sqrt(_rows_dot3(rel, rel))
        miss = np.fromiter(map(math.hypot, h.tolist(), p.tolist()), float, len(h))
        valid = ~((dist <= radius) | (along <= 0) | (miss >= radius * (1.0 - TANGENT_TOL)))
        if not valid.all():
            rows = np.flatnonzero(valid)
            if not rows.size:
                return valid, (*np.zeros((3, 0)), np.zeros((0, 3)), np.zeros((0, 3)))
            radius, h, p, dist = radius[rows], h[rows], p[rows], dist[rows]
        # the powers of Python floats, as the scalar geometry takes them (the C library's pow,
        # which is not always the product x * x); then its differences and square roots
        p2 = _squares(p)
        r_eff = np.sqrt(_squares(radius) - p2)
        dd_eff = np.sqrt(np.maximum(_squares(dist) - p2, 0.0))
        if self.maneuver == "curvature":
            m = columns_call(three_arc_maneuver, len(h), _GEOMETRY, self.speed, dd_eff, r_eff, h)
            a_lat = m["a_lat"]
        else:
            m = columns_call(sharp_maneuver, len(h), _GEOMETRY[1:], self.speed, dd_eff, r_eff, h)
            a_lat = np.zeros((len(h), 3))
            a_lat[:, 1] = self.speed**2 / r_eff
        return valid, (dd_eff, r_eff, h, m["duration"], a_lat)

    def candidates(self, radii, turns, within_a_max: bool = False) -> list[dict | None]:
        """:meth:`candidate` (from the relative closest approach) of each pair of ``radii`` and
        ``turns``, evaluated together: the fixed-point iterations run side by side, each
        candidate frozen once its own criterion stops it (the same steps, the same numbers).
        With ``within_a_max``, those beyond ``a_max`` are None too (their least distances, most
        of what is left of their cost, are not evaluated: they cannot keep r_sphere)."""
        radius, turn = np.asarray(radii, dtype=float), np.asarray(turns, dtype=float)
        k = len(radius)
        n = turn[:, None] * self.side
        b = _rows_cross3(self.tangent, n)
        cone = scalar_call(collision_cone, self.center - self.pos, self.vel - self.u, self.rs)
        c = np.tile(self.center + self.u * max(float(cone["time_to_closest"]), 0.0), (k, 1))
        scale = _norm3(self.center - self.pos) + radius
        t = np.tile(self.tangent, (k, 1))
        tau = np.zeros(k)
        alive = np.ones(k, dtype=bool)  # with a geometry at every iterate so far
        # the candidates still iterating, compacted as they stop
        ids, cw, tw, rw, nw, bw, sw = np.arange(k), c.copy(), tau.copy(), radius, n, b, scale
        for _ in range(_FIXED_POINT_MAX):
            if not ids.size:
                break
            valid, geo = self._geometries(cw, rw, nw, bw, t[: ids.size])
            if not valid.all():
                alive[ids[~valid]] = False
                ids, cw, rw, nw, bw, sw = (a[valid] for a in (ids, cw, rw, nw, bw, sw))
            duration = geo[3]
            tw = duration[:, 0] + 0.5 * duration[:, 1]
            c_new = self.center + self.u * tw[:, None]
            gap = c_new - cw
            step = np.sqrt(_rows_dot3(gap, gap))
            cw = c_new
            done = step <= _FIXED_POINT_TOL * sw
            if done.any():
                c[ids[done]], tau[ids[done]] = cw[done], tw[done]
                keep = ~done
                ids, cw, tw, rw, nw, bw, sw = (a[keep] for a in (ids, cw, tw, rw, nw, bw, sw))
        c[ids], tau[ids] = cw, tw  # stopped by _FIXED_POINT_MAX: the last iterate
        out: list[dict | None] = [None] * k
        idx = np.flatnonzero(alive)
        if not idx.size:
            return out
        valid, geo = self._geometries(c[idx], radius[idx], n[idx], b[idx], t[: idx.size])
        idx = idx[valid]
        if not idx.size:
            return out
        a_ok = geo[4].max(axis=1) <= self.a_max * (1 + 1e-9)
        if within_a_max:
            idx, a_ok, geo = idx[a_ok], a_ok[a_ok], tuple(g[a_ok] for g in geo)
            if not idx.size:
                return out
        distance = self.least_distances(*geo, n[idx])
        for j, i in enumerate(idx.tolist()):
            out[i] = dict(
                radius=float(radius[i]),
                turn=float(turn[i]),
                center=c[i].copy(),
                tau=float(tau[i]),
                distance=distance[j],
                a_ok=bool(a_ok[j]),
            )
        return out

    def least_distances(self, dd_eff, r_eff, h, duration, a_lat, n) -> list[float]:
        """:meth:`least_distance` of each row (candidate), all samples evaluated together."""
        point = _compiled(three_arc_point if self.maneuver == "curvature" else sharp_turn_point)
        k = len(dd_eff)
        e1 = duration[:, 0]
        e2 = e1 + duration[:, 1]
        edges = np.stack([np.zeros(k), e1, e2, e2 + duration[:, 2]], axis=1)  # np.cumsum's sums
        tau = np.concatenate([_linspace_rows(edges[:, j], edges[:, j + 1]) for j in range(3)], 1)
        region = np.repeat(np.arange(3), _PER_REGION + 1)
        lo, hi = self.speed * edges[:, region], self.speed * edges[:, region + 1]
        s = np.clip(self.speed * tau, lo * (1 + 1e-15), hi * (1 - 1e-15))
        xy, angle, _ = point(s, dd_eff[:, None], r_eff[:, None], h[:, None])
        nn = n[:, None, :]
        x = self.pos + xy[..., 0:1] * self.tangent + xy[..., 1:2] * nn
        cos, sin = _cos_sin(angle)
        cos, sin = cos.reshape(*angle.shape, 1), sin.reshape(*angle.shape, 1)
        xdot = self.speed * (cos * self.tangent + sin * nn)
        r = self.center + tau[..., None] * self.u - x
        rows = r.reshape(-1, 3)
        f = _rows_dot3(rows, rows).reshape(tau.shape)
        fd = (2 * _rows_dot3(rows, (self.u - xdot).reshape(-1, 3))).reshape(tau.shape)
        snaps = []
        for j in range(3):
            sl = slice(j * (_PER_REGION + 1), (j + 1) * (_PER_REGION + 1))
            snaps += [self._snaps(tau[:, sl], f[:, sl], a_lat[:, j]), np.zeros((k, int(j < 2)))]
        lower = _hermite_bounds(tau, f, fd, np.concatenate(snaps, axis=1)).min(axis=1)
        v_rel = self.tangent * self.speed - self.u
        tail = columns_call(collision_cone, k, _CLOSEST, r[:, -1, :], v_rel, self.rs)
        out = []
        for low, miss, t_cpa, last in zip(
            lower.tolist(),
            tail["miss_distance"].tolist(),
            tail["time_to_closest"].tolist(),
            f[:, -1].tolist(),
            strict=True,
        ):
            after = miss**2 if t_cpa > 0 else last
            out.append(math.sqrt(max(min(low, after), 0.0)))
        return out

    def _snaps(self, tau, f, a_lat) -> np.ndarray:
        """:meth:`_snap` of each row of ``tau`` and ``f`` with its own ``a_lat``."""
        v = self.speed
        out = np.zeros((len(a_lat), tau.shape[1] - 1))
        rows = np.flatnonzero(a_lat != 0.0)
        if rows.size:
            rho = (v**2 / a_lat[rows]).tolist()
            rho2 = np.array([x**2 for x in rho])[:, None]  # Python's powers, as _snap's
            rho3 = np.array([x**3 for x in rho])[:, None]
            ff, tt = f[rows], tau[rows]
            d_hi = np.sqrt(np.maximum(ff[:, :-1], ff[:, 1:])) + 0.5 * self.closing * np.diff(tt)
            out[rows] = 2 * (d_hi * v**4 / rho3 + 4 * self.closing * v**3 / rho2 + 3 * v**4 / rho2)
        return out


@functools.cache
def _compiled(point):
    """A path's point function, evaluated compiled (built once per machine, in the user's
    cache; the same numbers as CasADi's virtual machine, some ten times faster on a
    candidate's samples)."""
    point.compile()
    return point


def _hermite_lower(t, f, fd, snap) -> float:
    """Lower bound of ``f`` on ``[t0, tn]`` from samples of ``f``, ``f'`` and ``|f''''|``.

    On each interval of width ``D``, ``f >= H - snap D**4 / 384`` with ``H`` the cubic
    Hermite interpolant; ``min H`` is taken at the ends or at a root of ``H'`` inside.
    """
    bound = _hermite_bounds(t, f, fd, snap)
    return float(bound.min()) if bound.size else float(f.min())


def _hermite_bounds(t, f, fd, snap) -> np.ndarray:
    """The bound of :func:`_hermite_lower` on each interval, along the last axis (rows of
    samples: one candidate's each)."""
    dt = np.diff(t)
    f0, f1, d0, d1 = f[..., :-1], f[..., 1:], fd[..., :-1] * dt, fd[..., 1:] * dt
    b, c, d = d0, 3 * (f1 - f0) - 2 * d0 - d1, 2 * (f0 - f1) + d0 + d1
    best = np.minimum(f0, f1)
    disc = (2 * c) ** 2 - 12 * d * b
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        for u in ((-2 * c + root) / (6 * d), (-2 * c - root) / (6 * d), -b / (2 * c)):
            ok = (disc >= 0) & (u > 0) & (u < 1) & np.isfinite(u)
            # powers as products: numpy's power kernel varies by machine (vector3)
            value = f0 + b * u + c * (u * u) + d * (u * u * u)
            best = np.where(ok, np.minimum(best, value), best)
    return best - snap * (dt * dt * dt * dt) / 384.0


def _linspace_rows(start, stop) -> np.ndarray:
    """``numpy.linspace(start[i], stop[i], _PER_REGION + 1)`` of each row, its operations
    element by element (numpy's one call on arrays takes the zero-step branch for every row
    when one row has a zero step)."""
    ramp = np.arange(_PER_REGION + 1, dtype=float)
    delta = stop - start
    step = delta / _PER_REGION
    with np.errstate(invalid="ignore"):
        y = np.where(
            (step == 0)[:, None], (ramp / _PER_REGION) * delta[:, None], ramp * step[:, None]
        )
    y = y + start[:, None]
    y[:, -1] = stop
    return y


def _squares(x) -> np.ndarray:
    """``x**2`` of each element as Python takes it of a float (the C library's ``pow``)."""
    return np.fromiter(map(pow, x.tolist(), itertools.repeat(2)), float, len(x))


def _grid(enc: _Encounter) -> np.ndarray:
    """The planning radii scanned, from ``r_sphere`` towards the detection range."""
    top = _norm3(enc.center - enc.pos)
    return enc.rs + (top - enc.rs) * (np.arange(_SCAN) / _SCAN) ** 2


def _keeps(enc: _Encounter, cand: dict | None) -> bool:
    """Whether a candidate keeps ``r_sphere`` within ``a_max``."""
    return cand is not None and cand["a_ok"] and cand["distance"] >= enc.rs


def _scan(enc: _Encounter, within_a_max: bool = False) -> dict[float, list[dict | None]]:
    """The candidates of :func:`_grid`'s radii on either side (``turn`` +1, then -1), all
    evaluated together (:meth:`_Encounter.candidates`)."""
    radii = _grid(enc).tolist()
    turns = [1.0] * len(radii) + [-1.0] * len(radii)
    cands = enc.candidates(radii + radii, turns, within_a_max)
    return {1.0: cands[: len(radii)], -1.0: cands[len(radii) :]}


def _search(enc: _Encounter) -> tuple[dict | None, dict | None]:
    """The smallest feasible planning radius over both sides, and the best infeasible one
    (the scan's candidates evaluated together, :func:`_scan`; the walk over them in order)."""
    scan = _scan(enc)
    best_bad, found = None, []
    for turn in (1.0, -1.0):
        prev = None
        for cand in scan[turn]:
            if cand is None:
                prev = None
                continue
            if _keeps(enc, cand):
                found.append(_refine(enc, prev, cand) if prev is not None else cand)
                break
            if best_bad is None or _better(cand, best_bad):
                best_bad = cand
            prev = cand
    if not found:
        return None, best_bad
    return min(found, key=lambda c: (c["radius"], -c["turn"] * _default_turn(enc))), best_bad


def _better(a: dict, b: dict) -> bool:
    """Within a_max first, then the larger separation."""
    return (a["a_ok"], a["distance"]) > (b["a_ok"], b["distance"])


def _default_turn(enc: _Encounter) -> float:
    lateral = _dot3(enc.center - enc.pos, enc.side)
    return -math.copysign(1.0, lateral) if lateral else 1.0


def _refine(enc: _Encounter, bad: dict, good: dict) -> dict:
    """The boundary between a failing and a passing radius, to 1e-9 r_sphere; the passing end.

    Regula falsi (Illinois) on the predicted distance less ``r_sphere`` while the failing end
    is within ``a_max``, bisection otherwise; the fixed point starts from the passing end's.
    """
    lo, hi = bad, good
    g_lo, g_hi = lo["distance"] - enc.rs, hi["distance"] - enc.rs
    side = 0
    while hi["radius"] - lo["radius"] > 1e-9 * enc.rs:
        width = hi["radius"] - lo["radius"]
        radius = 0.5 * (lo["radius"] + hi["radius"])
        if lo["a_ok"] and g_hi > g_lo:
            radius = lo["radius"] + width * (-g_lo) / (g_hi - g_lo)
            # keep the step inside, off the ends by at least a rounding-safe margin
            radius = min(max(radius, lo["radius"] + 1e-3 * width), hi["radius"] - 1e-3 * width)
        mid = enc.candidate(radius, good["turn"], start=hi)
        if mid is None:
            return hi
        if _keeps(enc, mid):
            hi, g_hi = mid, mid["distance"] - enc.rs
            g_lo = g_lo / 2 if side == 1 else g_lo
            side = 1
        else:
            lo, g_lo = mid, mid["distance"] - enc.rs
            g_hi = g_hi / 2 if side == -1 else g_hi
            side = -1
    return hi


def plan_intruder(scenario, position, velocity, maneuver: str = "curvature", time: float = 0.0):
    """The maneuver against a moving obstacle, decided at detection (three arcs, virtual obstacle).

    Three arcs around a virtual obstacle at the intruder's predicted position at passage.

    Parameters
    ----------
    scenario : Scenario
        The encounter, with a numeric ``r_sphere``.
    position, velocity : array_like (3,)
        The vehicle's state at detection.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The variant flown around the virtual obstacle.
    time : float, default 0
        Time of detection [s].

    Returns
    -------
    ManeuverPlan
        ``needed`` from the cone test in relative velocity (with ``miss_distance`` the
        relative miss distance); when needed, the geometry around the virtual obstacle
        (``planning_radius``, ``passage_point``, ``passage_time``), ``predicted_distance``,
        ``feasible`` and, when not, ``sufficient_detection_distance``.

    Notes
    -----
    *Decision.* With ``r = c - p`` and the relative velocity ``w = v - u`` at detection, the
    straight relative motion enters the sphere iff ``t_cpa = r.w / |w|**2 > 0`` and
    ``|r - w t_cpa| < r_sphere (1 - TANGENT_TOL)`` (:data:`~ccm_opt.models.cone.collision_cone`;
    for ``u = 0`` the static test, :func:`~ccm_opt.sim.guidance.base.collision_course`).

    *Prediction.* The intruder dead-reckons from detection, ``c(tau) = c_d + u_d tau`` (what a
    sensor of position and velocity predicts; exact for a constant velocity).

    *Virtual obstacle.* For a planning radius ``R'`` and a side ``n``, the three arcs of the
    static law (:func:`~ccm_opt.sim.guidance.planar.plan_about`) are flown around a static
    sphere of radius ``R'`` centred at ``c_p = c(tau_p)``, ``tau_p`` the time to the middle of
    region 2, where the symmetric maneuver is abeam of its centre (``tau_p = T1 + T2 / 2``,
    the region durations of :data:`~ccm_opt.models.geometry.maneuver` for the offsets of
    ``c_p``). ``c_p`` is a fixed point, ``c_p = c_d + u_d tau_p(c_p)``, found by iteration
    from the relative closest approach; ``tau_p`` changes by about ``|dc_p| / V``, so the map
    contracts by about ``|u| / V`` and converges for an intruder slower than the vehicle (the
    iteration is bounded; its last iterate is used otherwise, which only costs optimality,
    since the clearance below is measured on the path actually planned).

    *Clearance.* The planned path is closed form (circles, then the commanded line): the
    squared distance ``f = |c(tau) - X(tau)|**2`` to the predicted centre is sampled on each
    region with its derivative ``f' = 2 (c - X) . (u - X')``; on each interval of width ``D``,
    ``f >= H - M D**4 / 384`` with ``H`` the cubic Hermite interpolant and ``M`` a bound of
    ``|f''''| = 2 |3 |X''|**2 + 4 r' . X''' + r . X''''|`` for a circle of radius ``rho`` flown
    at ``V`` against a straight intruder: ``M = 2 (d V**4/rho**3 + 4 (V + |u|) V**3/rho**2 +
    3 V**4/rho**2)`` (0 on a straight leg, where ``f`` is a quadratic). After the rejoin both
    fly straight and the closest approach is that of the cone test. The bound is the
    predicted least distance; the plan is *clear* when it is at least ``r_sphere``.

    *Choice.* On each side (``n = +-side`` of the plane, even towards the virtual obstacle:
    the off-path geometry holds for offsets ``-R' < h < R'``), planning radii from
    ``r_sphere`` towards the distance at detection are scanned; the first clear one within
    ``a_max`` (``V**2 / R_2`` and ``V**2 / r_eff`` at most ``a_max``) is refined by bisection
    against the last failing one to ``1e-9 r_sphere`` (the passing end is kept). The side with
    the smaller ``R'`` is flown (on a tie, the static law's side, away from the centre).

    *Encounters that cannot be won.* When no scanned radius is clear within ``a_max``, the
    vehicle flies the candidate within ``a_max`` with the largest predicted distance (or, if
    none is within ``a_max``, the largest overall); ``feasible`` is False, and
    ``sufficient_detection_distance`` is the least detection distance at which the same
    planner finds a clear plan, by bisection (the state at an earlier detection on the same
    straight relative motion, where ``|r + w s| = dd'``), searched up to 64 dd.

    Static limit: for ``u = 0``, ``c_p = c_d`` and ``R' = r_sphere`` on the static law's side,
    clear exactly (region 2 is the avoidance circle; the sampled bound, conservative by its
    interpolation term, is not used there); the replay flies the static law itself.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario
    >>> from ccm_opt.sim.guidance.intruder import plan_intruder
    >>> s = Scenario(start=[0, 0, 0], velocity=[30, 0, 0], r_sphere=50.0, detection_distance=150.0,
    ...              obstacle=Obstacle([300, -60, 0], velocity=[0, 10, 0]))
    >>> plan = plan_intruder(s, [0, 0, 0], [30, 0, 0])
    >>> plan.needed, plan.feasible, round(plan.planning_radius, 3)
    (True, True, 54.115)
    >>> round(plan.predicted_distance, 6)  # r_sphere kept from the moving centre
    50.0
    """
    pos = np.asarray(position, dtype=float)
    vel = np.asarray(velocity, dtype=float)
    obstacle = scenario.obstacle
    center, u = obstacle.position(float(time)), obstacle.velocity(float(time))
    return _plan(scenario, pos, vel, maneuver, float(time), center, u, search_dd=True)


def _plan(scenario, pos, vel, maneuver, time, center, u, search_dd: bool) -> ManeuverPlan:
    rs = float(scenario.r_sphere)
    cone = scalar_call(collision_cone, center - pos, vel - u, rs)
    miss, t_cpa = float(cone["miss_distance"]), float(cone["time_to_closest"])
    needed = bool(t_cpa > 0 and miss < rs * (1.0 - TANGENT_TOL))
    moving = dict(obstacle_velocity=np.asarray(u, dtype=float))
    if not needed:
        plan = plan_about(scenario, pos, vel, maneuver, time, center, rs, needed=False)
        return dataclasses.replace(plan, miss_distance=miss, **moving)
    enc = _Encounter(scenario, pos, vel, center, u, maneuver)
    if not np.any(u):  # at rest: the thesis's geometry keeps r_sphere exactly (region 2)
        cand = enc.candidate(rs, _default_turn(enc))
        good, bad = (None, None) if cand is None else (dict(cand, distance=rs), None)
    else:
        good, bad = _search(enc)
    chosen = good if good is not None else bad
    if chosen is None:
        # no virtual obstacle has a geometry (the intruder's passage point within R' of the
        # vehicle): fly the static geometry around where it is now, and measure that
        plan = plan_about(scenario, pos, vel, maneuver, time, center, rs, needed=True)
        distance = enc.least_distance(
            plan.dd_effective,
            plan.r_effective,
            plan.offset,
            plan.duration,
            plan.a_lat,
            plan.avoid_direction,
        )
        chosen = dict(radius=rs, center=center, tau=0.0, distance=distance)
        good = None
        plan_fallback = plan
    else:
        plan_fallback = None
    plan = plan_fallback or plan_about(
        scenario,
        pos,
        vel,
        maneuver,
        time,
        chosen["center"],
        chosen["radius"],
        turn=chosen["turn"],
        needed=True,
    )
    feasible = good is not None
    sufficient = math.nan
    if not feasible and search_dd:
        sufficient = _sufficient_dd(scenario, pos, vel, maneuver, center, u)
    return dataclasses.replace(
        plan,
        detection_distance=_norm3(center - pos),
        miss_distance=miss,
        planning_radius=float(chosen["radius"]),
        passage_time=time + float(chosen["tau"]),
        passage_point=np.asarray(chosen["center"], dtype=float),
        predicted_distance=float(chosen["distance"]),
        feasible=feasible,
        sufficient_detection_distance=sufficient,
        **moving,
    )


def _feasible(scenario, pos, vel, maneuver, center, u) -> bool:
    """Whether :func:`_plan` from this detection would be needed and feasible, without
    planning: the same decisions (the cone test, then a passing candidate of the static
    geometry or of the scan, on either side), none refined (a refined radius passes too)."""
    rs = float(scenario.r_sphere)
    cone = scalar_call(collision_cone, center - pos, vel - u, rs)
    if not (cone["time_to_closest"] > 0 and cone["miss_distance"] < rs * (1.0 - TANGENT_TOL)):
        return False
    enc = _Encounter(scenario, pos, vel, center, u, maneuver)
    if not np.any(u):
        return enc.candidate(rs, _default_turn(enc)) is not None
    scan = _scan(enc, within_a_max=True)  # what is beyond a_max does not keep (_keeps)
    return any(_keeps(enc, cand) for t in (1.0, -1.0) for cand in scan[t])


def _same_velocity(u, v) -> bool:
    """Whether two velocities agree to ``1e-9`` of the larger (a prediction that holds)."""
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    scale = max(float(np.max(np.abs(u))), float(np.max(np.abs(v))), 1e-300)
    return bool(np.max(np.abs(u - v)) <= 1e-9 * scale)


def _sufficient_dd(scenario, pos, vel, maneuver, center, u) -> float:
    """Least detection distance with a feasible plan, on the same relative motion (bisection)."""
    rel, w = center - pos, vel - u
    dd0 = _norm3(rel)

    def feasible(dd: float) -> bool:
        # earlier by s on the same straight motions: |rel + w s| = dd
        rw, ww = _dot3(rel, w), _dot3(w, w)
        s = (-rw + math.sqrt(max(rw**2 - ww * (_dot3(rel, rel) - dd**2), 0.0))) / ww
        return _feasible(scenario, pos - vel * s, vel, maneuver, center - u * s, u)

    lo, hi = dd0, 2 * dd0
    while not feasible(hi):
        lo, hi = hi, 2 * hi
        if hi > _DD_GROWTH * dd0:
            return math.inf
    for _ in range(_DD_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return float(hi)


def _tau_trigger_time(scenario, tau, dmod, sensor_range) -> float:
    """When the tau trigger fires on the straight relative motion from the start [s] (the
    first root of the quadratic of :data:`tau_trigger_signal`'s Notes, no earlier than the
    sensor's range): it only sizes the cruise's integration horizon."""
    r = np.asarray(scenario.obstacle.position(0.0)) - np.asarray(scenario.start, dtype=float)
    v = np.asarray(scenario.velocity, dtype=float) - scenario.obstacle.velocity(0.0)

    def first_root(a, b, c) -> float:  # of a t^2 + b t + c, c > 0 (positive now)
        disc = b * b - 4 * a * c
        if a <= 0 or disc < 0 or b >= 0:
            return math.inf
        return (-b - math.sqrt(disc)) / (2 * a)

    rr, rv, vv = float(r @ r), float(r @ v), float(v @ v)
    c = rr - dmod**2 - tau * rv
    t_tau = 0.0 if c <= 0 else first_root(vv, -(2 * rv - tau * vv), c)
    t_seen = 0.0 if rr <= sensor_range**2 else first_root(vv, -2 * rv, rr - sensor_range**2)
    return max(t_tau, t_seen)


# ------------------------------------------------------------------------- the law
class IntruderGuidance(ReactiveGuidance):
    """The CCM against a moving obstacle: detection on its motion, arcs (:func:`plan_intruder`).

    Three arcs around a virtual obstacle at the intruder's predicted position at passage.

    Parameters
    ----------
    scenario : Scenario
        The encounter, with a numeric ``r_sphere`` and a
        :class:`~ccm_opt.sim.obstacles.ConstantVelocity` or
        :class:`~ccm_opt.sim.obstacles.Track` obstacle.
    maneuver, dynamics, transition
        As in :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` (the distance rule ends
        region 3 at the distance of detection from the virtual obstacle, the rejoin point).
    trigger : {"range", "tau"}, default "range"
        What starts the maneuver (:data:`TRIGGERS`): the range falling to ``dd``, or the first
        of that and the modified tau falling below ``tau_trigger`` within ``sensor_range``.
    tau_trigger : float, optional
        The threshold of the tau trigger [s], positive and finite (required by, and only
        read by, ``trigger="tau"``).
    dmod : float, default 0
        DMOD of the modified tau [m], >= 0 and finite (0: the classical tau, range over
        closure rate; DO-365's is 4000 ft, :data:`~ccm_opt.models.well_clear.DO365_PHASE1`).
    sensor_range : float, default inf
        The range within which the tau trigger can fire [m], at least ``dd`` (inf: the
        intruder's track is known at any range, as from cooperative surveillance); the range
        trigger is the perfect sensor's, within ``dd``.

    Raises
    ------
    InvalidParameterError
        For an unknown ``trigger``, a ``tau_trigger`` that is missing, not positive or not
        finite (or given to the range trigger), a negative or non-finite ``dmod``, a
        ``sensor_range`` below ``dd``; at flight time for the tau trigger with a rated sensor
        or a pop-up obstacle (the sensor's test, not the law's signal, would detect).

    Notes
    -----
    The law reads the time (``clock = True``): in cruise its ``detection`` signal is the
    distance to the obstacle where it is at that time (:func:`intruder_signals`); in regions
    1-3 the signals are those of the static law about the virtual obstacle (``u = 0``), so
    every switch is located as an event, as for a static obstacle. A plan that cannot keep
    the sphere clear is flown all the same and reported by :meth:`review`
    (``Cannot_Keep_Sphere``).

    *The tau trigger.* The cruise ends on the signal ``trigger`` of :func:`intruder_signals`,
    ``min(|p - c(t)| - dd, max(g, |p - c(t)| - sensor_range))`` with ``g`` the smooth
    :data:`tau_trigger_signal`: a sign change located by the replay's event search, as the
    range's is (both replay engines fly it alike). Near its zero one branch is active, so
    the Newton steps of the event search act on a smooth function. The range trigger stays
    beside the tau trigger (a slow intruder, or a static obstacle, is still met at ``dd``),
    and the maneuver is planned from wherever the first of them fires
    (:func:`plan_intruder`, which takes the state at detection, whatever its range). The
    modified tau is that of the whole relative position (3D), as ``r_sphere`` and ``dd``
    are distances in 3D; in the horizontal plane it is DO-365's
    (:data:`~ccm_opt.models.well_clear.modified_tau`).

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario, Vehicle, simulate
    >>> from ccm_opt.sim.guidance.intruder import IntruderGuidance
    >>> s = Scenario(start=[0, 0, 0], velocity=[30, 0, 0], r_sphere=50.0, detection_distance=150.0,
    ...              obstacle=Obstacle([300, -60, 0], velocity=[0, 10, 0]))
    >>> traj = simulate(s, guidance=IntruderGuidance(s))
    >>> traj.status, traj.metrics().clearance >= -1e-6 * 50
    ('ok', True)

    A head-on intruder closing at 300 m/s, met by a range trigger sized for a static
    obstacle (``dd`` 1100 m, the static least ``sqrt(r_sphere**2 + 2 r_sphere V**2/a_max)``
    being 1033 m) and by a tau trigger of 10 s (at 3000 m):

    >>> s = Scenario(start=[0, 0, 0], velocity=[170, 0, 0], r_sphere=600.0,
    ...              detection_distance=1100.0, obstacle=Obstacle([9000, 20, 0], 5.0,
    ...              velocity=[-130, 0, 0]), vehicle=Vehicle(a_max=49.0))
    >>> simulate(s, guidance=IntruderGuidance(s)).status
    'Cannot_Keep_Sphere'
    >>> traj = simulate(s, guidance=IntruderGuidance(s, trigger="tau", tau_trigger=10.0))
    >>> traj.status, round(traj.events[0].time, 4)
    ('ok', 20.0004)
    """

    clock = True
    command = clocked_turn_command

    def __init__(
        self,
        scenario,
        maneuver="curvature",
        dynamics=None,
        transition="heading",
        trigger: str = "range",
        tau_trigger: float | None = None,
        dmod: float = 0.0,
        sensor_range: float = math.inf,
    ):
        self.trigger = check_choice("trigger", trigger, TRIGGERS)
        if trigger == "tau" and tau_trigger is None:
            raise InvalidParameterError("tau_trigger", None, "trigger='tau' needs it")
        tau_trigger = real_number("tau_trigger", tau_trigger, positive=True, allow_none=True)
        dmod = real_number("dmod", dmod, nonneg=True)
        sensor_range = real_number("sensor_range", sensor_range, positive=True, allow_inf=True)
        if trigger == "range":  # what only the tau trigger reads is refused, not ignored
            for name, value, default in (
                ("tau_trigger", tau_trigger, None),
                ("dmod", dmod, 0.0),
                ("sensor_range", sensor_range, math.inf),
            ):
                if value != default:
                    raise InvalidParameterError(name, value, "is read only by trigger='tau'")
        if sensor_range < scenario.detection_distance:
            raise InvalidParameterError(
                "sensor_range",
                sensor_range,
                f"must be at least the detection distance dd = {scenario.detection_distance:g}",
            )
        super().__init__(scenario, maneuver, dynamics, transition)
        if self.dynamics.state_size != 6:
            raise InvalidParameterError(
                "dynamics", dynamics, "the intruder law commands the point mass (state 6)"
            )
        self._c0, self._u0, self._breaks = _motion_parameters(scenario.obstacle)
        self._predicted = self._u0  # the velocity the plan in force dead-reckons
        self.signals = intruder_signals(len(self._breaks), self.trigger)
        self.tau_trigger, self.dmod, self.sensor_range = tau_trigger, dmod, sensor_range
        self._alerting = None if tau_trigger is None else (tau_trigger, dmod, sensor_range)
        if self._alerting is not None:
            guess = _tau_trigger_time(scenario, *self._alerting)
            self._cruise_guess = min(self._cruise_guess, guess)

    def use_sensor(self, sensor) -> None:
        """Told the sensor before the flight (:meth:`ReactiveGuidance.use_sensor`).

        Raises
        ------
        InvalidParameterError
            For the tau trigger with a rated sensor or a pop-up obstacle: the replay would
            detect by the sensor's test (a range, at its updates), never by the tau signal.
        """
        super().use_sensor(sensor)
        if self._alerting is not None and self.sensed:
            raise InvalidParameterError(
                "sensor",
                sensor,
                "trigger='tau' detects by the law's own signal: it needs the perfect sensor "
                "and an obstacle present from the start (no pop_up_time)",
            )

    def law(self) -> RegionLaw:
        """The law of the current region; with the tau trigger the cruise ends on ``trigger``."""
        law = super().law()
        if self._alerting is not None and self.region == Region.CRUISE and self.plan is None:
            return dataclasses.replace(law, signal="trigger")
        return law

    def _decide(self, position, velocity, time: float) -> ManeuverPlan:
        self._predicted = self.scenario.obstacle.velocity(float(time))  # what it plans on
        return plan_intruder(self.scenario, position, velocity, self.maneuver, time)

    def next_revision(self, time: float, t_end: float) -> float:
        """The next time after ``time``, at most ``t_end``, the law looks at the intruder
        again (:meth:`revise`): where the straight prediction it planned on can change.

        Before detection there is none (the detection comes first); after it, the next
        waypoint time of a :class:`~ccm_opt.sim.obstacles.Track`, every
        :data:`~ccm_opt.sim.obstacles.REVISION_PERIOD` for a user's motion model, never for a
        constant velocity (:func:`~ccm_opt.sim.obstacles.next_prediction_change`).
        """
        if self.plan is None:
            return t_end
        return next_prediction_change(self.scenario.obstacle.motion, time, t_end)

    def revise(self, time: float, state) -> tuple[Event, np.ndarray] | None:
        """Look at the intruder again at ``(time, state)``; re-plan when it matters.

        Returns
        -------
        (Event, ndarray) or None
            None when nothing changes: the intruder is beyond ``dd``, or its new straight
            prediction is no threat to the straight flight (cruise, or after the rejoin), or
            the maneuver in force still keeps ``r_sphere`` from it. Otherwise the re-plan
            (an event named ``"prediction changed: ..."``) and the state after it.

        Notes
        -----
        The plan made at detection dead-reckons the intruder, ``c(t) = c_d + u_d (t - t_d)``.
        When its velocity differs from the one planned on (by more than ``1e-9`` of its
        magnitude: a track's waypoint, a user's model that turns), the new prediction
        ``c(t) = c(t_r) + u(t_r) (t - t_r)`` is checked as the detection checked the first:
        in straight flight by the collision-cone test from the current state, during a
        maneuver by the
        least distance of the rest of the planned path (its arcs and legs sampled, then the
        straight flight after the rejoin, whose closest approach is closed form) from the
        new prediction, against ``r_sphere (1 - TANGENT_TOL)``. A threat, or a maneuver
        that no longer keeps the sphere, is re-planned from the current state by
        :func:`plan_intruder`, the path of the new plan being the current line of flight
        (its origin the current position): a maneuver begun off the commanded line ends on
        that new line, which the status reports (``Not_Rejoined``) when it is not the
        commanded one. A maneuver whose re-plan finds the straight flight clear is left
        for it. Within ``dd`` is the watch's range, as it is the detection's (with the tau
        trigger, within ``sensor_range``).
        """
        state = np.array(state, dtype=float)
        pos = state[:3]
        obstacle = self.scenario.obstacle
        center, u = obstacle.position(float(time)), obstacle.velocity(float(time))
        watch = self.scenario.detection_distance if self._alerting is None else self.sensor_range
        if np.linalg.norm(center - pos) > watch:
            return None
        if _same_velocity(u, self._predicted):  # the prediction in force still holds
            return None
        self._predicted = u
        flying = self.region in (Region.REGION1, Region.REGION2, Region.REGION3)
        if flying and self._keeps(time, center, u):
            return None
        plan = self._plan_from(time, state)
        old = int(self.region)
        if not plan.needed:
            if not flying:
                return None
            self.region = Region.REJOINED  # the plan in force stays the one reported
            name = "prediction changed: maneuver left, the straight flight clears it"
            return Event(float(time), name, old, int(Region.REJOINED)), state
        self.plan, self.origin = plan, pos.copy()
        event, state = self._begin(time, state, "prediction changed: re-planned")
        return dataclasses.replace(event, region_from=old), state

    def _keeps(self, time: float, center, u) -> bool:
        """Whether the rest of the maneuver in force keeps r_sphere from ``center + u t``."""
        plan, rs = self.plan, float(self.scenario.r_sphere)
        least = math.inf
        pieces = _plan_pieces(self, plan, self.maneuver, time)
        for piece in pieces:
            times, pts = piece.sample(_KEPT_SAMPLES)
            gaps = pts - (center + np.outer(np.asarray(times) - time, u))
            least = min(least, float(np.sqrt(np.einsum("ij,ij->i", gaps, gaps).min())))
        if pieces:  # then straight along the commanded direction, from the rejoin
            t_end, end = pieces[-1].t1, pieces[-1].end
            w = self.scenario.speed * plan.tangent - u
            cone = scalar_call(collision_cone, center + u * (t_end - time) - end, w, rs)
            if cone["time_to_closest"] > 0:
                least = min(least, float(cone["miss_distance"]))
        return least >= rs * (1.0 - TANGENT_TOL)

    def signal_parameters(self, origin=None) -> np.ndarray:
        """``[c0, u0, dd, path origin, n, ell, breakpoints]`` of :func:`intruder_signals`:
        the obstacle's motion in cruise, the virtual obstacle at rest after detection."""
        base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        dd = self.scenario.detection_distance
        breaks = self._breaks.copy()
        if self.plan is None or not self.plan.needed:
            c0, u0 = self._c0, self._u0
        else:
            c0, u0 = self.plan.passage_point, np.zeros(3)
            breaks[:, 1:] = 0.0
            if self.region == 3 and self.transition == "distance":
                dd = float(np.linalg.norm(self.plan.passage_point - self.plan.detection_point))
        n = np.zeros(3) if self.plan is None else self.plan.avoid_direction
        origin, ell = self.origin - base, self.law().ell
        return intruder_vector(c0 - base, u0, dd, origin, n, ell, breaks, self._alerting)

    def detects(self, state) -> bool:
        """Within dd of the obstacle where it is at ``t = 0``, and closing on it; with the
        tau trigger, or with its modified tau below ``tau_trigger`` within the sensor's
        range (the signal ``trigger`` at or below 0)."""
        pos, vel = np.asarray(state[:3]), self.dynamics.velocity(state)
        center = self.scenario.obstacle.position(0.0)
        u = self.scenario.obstacle.velocity(0.0)
        near = within_detection(np.linalg.norm(pos - center), self.scenario.detection_distance)
        if self._alerting is not None and not near:
            x = np.concatenate([pos, vel, [0.0]])
            near = float(self.signals.named(x, self.signal_parameters())["trigger"]) <= 0.0
        return bool(near and scalar_call(range_rate, pos, vel - u, center)["range_rate"] < 0)

    def review(self, trajectory) -> list[tuple[str, str]]:
        """``Cannot_Keep_Sphere`` when the plan could not keep the sphere clear."""
        plan = self.plan
        if plan is None or not plan.needed or plan.feasible:
            return []
        ro = self.scenario.obstacle.radius
        return [
            (
                "Cannot_Keep_Sphere",
                f"no three-arc maneuver the intruder law searched "
                f"(planning radii from r_sphere to the detection range, on either side, within "
                f"a_max, about the predicted passage point) keeps r_sphere "
                f"{self.scenario.r_sphere:g} m clear of the moving obstacle: the best planned "
                f"keeps {plan.predicted_distance:.6g} m from its centre (separation "
                f"{plan.predicted_distance - ro:.6g} m from its surface); a detection distance "
                f"of {plan.sufficient_detection_distance:.6g} m would have sufficed (a law of "
                f"another shape, such as ConeGuidance, may keep it at this one)",
            )
        ]


__test__ = doctests(globals())
