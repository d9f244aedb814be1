"""The classical collision-cone guidance law against a moving obstacle (Chakravarthy and Ghose).

The comparison for the thesis's CCM against an intruder. Seen from the vehicle, the avoidance
sphere (radius ``r_sphere``) around the obstacle's *current* position subtends a cone; a
collision is coming when the relative velocity ``w = v - u`` (vehicle minus obstacle) lies
inside it (:data:`~ccm_opt.models.cone.collision_cone`). The law turns the vehicle until ``w``
lies on the cone's edge, holds it there until the closest approach, and returns to the
commanded line:

======  ========================================  ========================================
region  command (``|a_lat| <= a_max``, ``a ⊥ v``)  ends when (an event on the state)
======  ========================================  ========================================
0       none (cruise)                             distance to the obstacle falls to ``dd``
                                                  (then: on a collision course?)
1       ``a_lat`` along ``d``, turning ``w`` out  ``w`` reaches the edge: the miss
        of the cone as fast as it can             distance rises through ``r_sphere``
2       hold the edge (feedback on the miss       closest approach: the range rate rises
        distance, zero on the edge)               through 0
3       pursuit of the commanded line, the cone   the line regained: offset and heading
        kept as a barrier                         error below ``1e-7`` (settled there)
4       none (rejoined)                           --
======  ========================================  ========================================

Every quantity is one CasADi expression of the state ``[position, velocity, time]`` and the
region's parameters (:data:`cone_command`, :data:`cone_signals`); the replay locates each
switch as an event. In a plane (``plane="horizontal"`` or ``"vertical"``) the line of sight is
projected on the plane and the sphere is cut by it (radius ``sqrt(r_sphere**2 - p**2)``, ``p``
the obstacle's constant offset from the plane); for ``plane="3d"`` the geometry is spatial.

Usage: ``simulate(scenario, guidance=ConeGuidance(scenario))``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..._casadi import doctests, scalar_call, symbolic
from ..._validation import real_number
from ...errors import InvalidParameterError
from ...models.cone import collision_cone
from ..obstacles import ConstantVelocity, Static
from ..scenario import resolve_radius
from ..vehicles import PointMass
from .base import (
    TANGENT_TOL,
    Event,
    ManeuverPlan,
    Region,
    RegionLaw,
    detection_time,
    settle_velocity,
    within_detection,
)
from .planar import plane_frame

__all__ = ["CAPTURE_TOL", "ConeGuidance", "cone_command", "cone_signals"]

CAPTURE_TOL = 1e-7
"""Region 3 ends (the line regained) when ``(|y| / dd)**2 + |v/V - t|**2`` falls below
``CAPTURE_TOL**2``: ``y`` the offset from the commanded line, ``t`` its direction. A tenth of
:data:`~ccm_opt.sim.trajectory.SETTLE_TOL`, so that the flight is settled after it."""

_N_COMMAND = 26
_N_SIGNAL = 17
_SIGNALS = ["detection", "edge", "range_rate", "capture"]
_TINY = 1e-12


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
    parameters : array_like, shape (..., 26)
        ``[c0 (3), u (3), r_sphere (1), b (3), n0 (3), a_lat (1), a_max (1), gain (1),
        line origin (3), line direction t (3), lookahead (1), weights of regions 1-3 (3)]``,
        laid out by :meth:`ConeGuidance.command_parameters`: the obstacle at ``c0 + u t``,
        the plane normal ``b`` (zero in 3D), the side ``n0`` taken on an exactly head-on
        course, the turn, the limit, the gain ``k`` of the hold [1/s], the commanded line
        and the lookahead ``lambda`` of the return [m].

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

    The acceleration that changes ``m`` fastest, perpendicular to ``v`` and bounded, is along
    ``d = P_v n_w / g`` with ``P_v = I - v v^T / V**2`` and ``g = |P_v n_w|`` (for an
    obstacle at rest ``n_w`` is already perpendicular to ``v``, ``g = 1``, and ``d`` lies in
    the plane of ``v`` and the line of sight). Exactly head-on (``m = 0``) ``n_w`` is taken
    as ``n0`` made perpendicular to ``w``. The regions command:

    - region 1: ``a = a_lat d``;
    - region 2: ``a = clip(-k (m - R) / (g max(t_cpa, 1/k)), +-a_max) d``, so that
      ``d(m - R)/dt = -k (m - R)`` while ``t_cpa >= 1/k`` (bounded near the closest
      approach); zero on the edge;
    - region 3: the line pursuit ``a_nom = k_p V (e - (e . v) v / V**2)`` towards the point
      ``lambda`` ahead on the line (``e`` the unit vector to it, ``k_p = 4 V / lambda``:
      the linearised offset ``y'' + k_p y' + (k_p V / lambda) y = 0`` is critically damped
      and ``|a_nom| <= k_p V = 4 V**2 / lambda``), made safe by a second-order barrier on
      ``h = |r|**2 - R**2``: ``h' = -2 r . w`` and ``h'' = 2 |w|**2 - 2 r . a``, and
      ``h'' + 2 k h' + k**2 h >= 0`` (``psi = h' + k h`` then obeys ``psi' >= -k psi``;
      ``psi = h = 0`` at the closest approach, so ``h >= 0`` after it) is the half-space
      ``r . a <= |w|**2 - 2 k (r . w) + k**2 h / 2``. ``a_nom`` is projected on it along
      ``P_v r`` (the least change perpendicular to ``v``), which is continuous in the state;
      at the closest approach it lets the relative path curve towards the centre by at most
      ``|w|**2 / R``: it slides along the sphere, as the CCM's region 2 follows its circle.
      The result is scaled to ``|a| <= a_max``.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.cone_law import cone_command
    >>> q = [300, 40, 0, 0, 0, 0, 50, 0, 0, 0, 0, 1, 0, 20, 40, 1, 0, 0, 0, 1, 0, 0, 180,
    ...      1, 0, 0]
    >>> cone_command([0, 0, 0, 30, 0, 0, 0], q).round(9).tolist()  # turn away, -east
    [0.0, -20.0, 0.0]
    """
    c0, u, radius, b, n0 = q[0:3], q[3:6], q[6], q[7:10], q[10:13]
    a_lat, a_max, gain = q[13], q[14], q[15]
    origin, tangent, lookahead, w1, w2, w3 = q[16:19], q[19:22], q[22], q[23], q[24], q[25]
    pos, vel, r, w, ww, miss2, t_cpa = _geometry(x, c0, u, radius, b)
    miss = ca.sqrt(miss2)
    away = -(r - t_cpa * w)  # -P_w r, of norm m
    n_side = n0 - ca.dot(n0, w) / ww * w
    head_on = miss <= 1e-9 * ca.norm_2(r)
    n_w = ca.if_else(
        head_on, n_side / ca.fmax(ca.norm_2(n_side), _TINY), away / ca.fmax(miss, _TINY)
    )
    vv = ca.dot(vel, vel)
    pn = n_w - ca.dot(n_w, vel) / vv * vel
    g = ca.norm_2(pn)
    d = ca.if_else(g > 1e-9, pn / ca.fmax(g, _TINY), ca.DM.zeros(3))
    hold = -gain * (miss - radius) / (ca.fmax(g, 1e-9) * ca.fmax(t_cpa, 1.0 / gain))
    a1 = a_lat * d
    a2 = ca.fmin(ca.fmax(hold, -a_max), a_max) * d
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
    parameters : array_like, shape (..., 17)
        ``[c0 (3), u (3), r_sphere (1), b (3), dd (1), line origin (3), line direction t
        (3)]``, laid out by :meth:`ConeGuidance.signal_parameters`.

    Returns
    -------
    detection : float or ndarray
        ``|c0 + u t - p| - dd`` [m] (the spatial distance): falls through 0 at detection.
    edge : float or ndarray
        ``max(m**2 - r_sphere**2, -(r . w))`` [m^2, m^2/s], ``m`` the miss distance of the
        straight relative motion: rises through 0 when ``w`` reaches the cone's edge, or
        when the closest approach comes first (a detection too late for ``a_lat``: region
        1 then ends there, and the return starts).
    range_rate : float or ndarray
        ``-(r . w) / |r|`` [m/s]: rises through 0 at the closest approach.
    capture : float or ndarray
        ``(|y| / dd)**2 + |v / V - t|**2 - CAPTURE_TOL**2``, ``y`` the offset from the
        commanded line: falls through 0 when the line is regained.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.cone_law import cone_signals
    >>> q = [300, 40, 0, 0, 0, 0, 50, 0, 0, 0, 100, 0, 0, 0, 1, 0, 0]
    >>> [round(float(s), 4) + 0.0 for s in cone_signals([0, 0, 0, 30, 0, 0, 0], q)]
    [202.6549, -900.0, -29.7368, 0.0]
    """
    c0, u, radius, b, dd = q[0:3], q[3:6], q[6], q[7:10], q[10]
    origin, tangent = q[11:14], q[14:17]
    pos, vel, r, w, _, miss2, _ = _geometry(x, c0, u, radius, b)
    dist = ca.norm_2(c0 + u * x[6] - pos)
    rel = pos - origin
    y = rel - ca.dot(rel, tangent) * tangent
    heading = vel / ca.norm_2(vel) - tangent
    capture = ca.dot(y, y) / dd**2 + ca.dot(heading, heading) - CAPTURE_TOL**2
    return (
        dist - dd,
        ca.fmax(miss2 - radius**2, -ca.dot(r, w)),
        -ca.dot(r, w) / ca.fmax(ca.norm_2(r), _TINY),
        capture,
    )


class ConeGuidance:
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
        Naming ``obstacle.motion`` (a :class:`~ccm_opt.sim.obstacles.Track` or another
        model), ``obstacle.velocity`` (off the plane of a planar scenario), ``dynamics``
        (not a point mass), ``a_lat`` (not positive, above ``a_max``, or missing with an
        infinite ``a_max``) or ``gain``.

    Notes
    -----
    The law and its geometry are in :data:`cone_command`; the switches in
    :data:`cone_signals`. At detection (distance ``dd`` to the obstacle where it is then,
    while closing) the collision-cone test of the relative velocity decides
    (:data:`~ccm_opt.models.cone.collision_cone`, with
    :data:`~ccm_opt.sim.guidance.base.TANGENT_TOL` as for the CCM): an intruder on a
    non-colliding course is not avoided. After the closest approach the return is a pursuit
    of the commanded line (lookahead ``lambda = 4 V**2 / a_lat``, so ``|a| <= a_lat``),
    critically damped, ended when the offset and the heading error are below
    :data:`CAPTURE_TOL` (in units of ``dd`` and rad), where the vehicle takes the commanded
    direction (:func:`~ccm_opt.sim.guidance.base.settle_velocity`; the jump, below ``1e-7``
    rad, is the event's ``heading_jump``). Its convergence is exponential, so the return
    takes some ``10 lambda / V``: give ``simulate`` a ``t_final`` that covers it.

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
        motion = scenario.single_obstacle("ConeGuidance").motion
        if isinstance(motion, Static):
            u = np.zeros(3)
        elif isinstance(motion, ConstantVelocity):
            u = np.asarray(motion.vector, dtype=float)
        else:
            raise InvalidParameterError(
                "obstacle.motion", motion, "the cone law flies a Static or ConstantVelocity "
                "obstacle (a Track's turns are not in its prediction)"
            )  # fmt: skip
        if not isinstance(scenario.vehicle.dynamics, PointMass):
            raise InvalidParameterError(
                "dynamics", scenario.vehicle.dynamics, "the cone law commands a PointMass"
            )
        a_max = scenario.vehicle.a_max
        a_lat = real_number("a_lat", a_max if a_lat is None else a_lat, positive=True,
                            allow_inf=True)  # fmt: skip
        if not math.isfinite(a_lat):
            raise InvalidParameterError(
                "a_lat", a_lat, "must be finite: give it, or the vehicle a finite a_max"
            )
        if a_lat > a_max:
            raise InvalidParameterError("a_lat", a_lat, f"exceeds the vehicle's a_max={a_max:g}")
        self.gain = real_number("gain", gain, positive=True)
        tangent, side = plane_frame(scenario)
        c0 = np.asarray(scenario.obstacle.center, dtype=float)
        start = np.asarray(scenario.start, dtype=float)
        if scenario.plane == "3d":
            b, radius, n0 = np.zeros(3), scenario.r_sphere, side
        else:
            b = np.cross(tangent, side)
            b /= np.linalg.norm(b)
            if abs(float(u @ b)) > 1e-12 * max(1.0, float(np.linalg.norm(u))):
                raise InvalidParameterError(
                    "obstacle.velocity", tuple(u), f"must lie in the {scenario.plane} plane "
                    "of the maneuver (the planar cone law stays in it)"
                )  # fmt: skip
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
            1: ("edge", 1, "cone edge reached"),
            2: ("range_rate", 1, "closest approach"),
            3: ("capture", -1, "commanded line regained"),
            4: (None, -1, ""),
        }[k]
        pred = self._durations[k] if k < 4 else math.inf
        return RegionLaw(
            region=k, turn_rate=(0.0, 0.0, 0.0), radius=math.inf, signal=signal,
            direction=direction, ell=0.0, predicted_duration=pred, end_event=name,
        )  # fmt: skip

    def _parameters(self, region: int, base) -> np.ndarray:
        weights = np.zeros(3)
        if 1 <= region <= 3:
            weights[region - 1] = 1.0
        return np.concatenate([
            self.c0 - base, self.u, [self.radius], self.b, self.n0,
            [self.a_lat, self.a_max, self.gain], self.origin - base, self.tangent,
            [self.lookahead], weights,
        ])  # fmt: skip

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
        return np.concatenate([
            self.c0 - base, self.u, [self.radius], self.b,
            [self.scenario.detection_distance], self.origin - base, self.tangent,
        ])  # fmt: skip

    def _obstacle(self, t: float) -> np.ndarray:
        return self.c0 + self.u * t

    def detects(self, state) -> bool:
        """At the start (t = 0): within dd of the obstacle, and closing (relative velocity)."""
        state = np.asarray(state, dtype=float)
        r = self._obstacle(0.0) - state[:3]
        near = within_detection(np.linalg.norm(r), self.scenario.detection_distance)
        return bool(near and r @ (state[3:6] - self.u) > 0)

    def _cone(self, time: float, state) -> dict:
        r = self._obstacle(time) - state[:3]
        r = r - (r @ self.b) * self.b
        return scalar_call(collision_cone, r, state[3:6] - self.u, self.radius)

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """End the current region at ``(time, state)``: the event and the state after it."""
        state = np.array(state, dtype=float)
        old = int(self.region)
        if old == Region.CRUISE:
            self.plan = self._plan(time, state)
            if not self.plan.needed:
                return Event(float(time), "detection (path clear)", 0, 0), state
            self.region = Region.REGION1
            cone = self._cone(time, state)
            half = math.asin(min(self.radius / max(np.linalg.norm(state[:3] - self._obstacle(
                time)), self.radius), 1.0))  # fmt: skip
            beta = math.asin(min(cone["miss_distance"] / np.linalg.norm(
                self._obstacle(time) - state[:3]), 1.0))  # fmt: skip
            w = np.linalg.norm(state[3:6] - self.u)
            self._durations[1] = max(half - beta, 1e-3) * w / self.a_lat
            return Event(float(time), "detection", 0, 1), state
        if old == Region.REGION1:
            cone = self._cone(time, state)
            self._durations[2] = max(cone["time_to_closest"], 0.0)
            self.region = Region.REGION2
            if cone["time_to_closest"] <= 0.0:  # already past the closest approach
                self.region = Region.REGION3
                self._durations[3] = 10.0 * self.lookahead / self.scenario.speed
                return Event(float(time), "closest approach (edge not reached)", 1, 3), state
            return Event(float(time), "cone edge reached", 1, 2), state
        if old == Region.REGION2:
            self.region = Region.REGION3
            self._durations[3] = 10.0 * self.lookahead / self.scenario.speed
            return Event(float(time), "closest approach", 2, 3), state
        if old == Region.REGION3:
            self.region = Region.REJOINED
            state[3:6], jump = settle_velocity(state[3:6], self.tangent, self.plan.avoid_direction)
            return Event(float(time), "commanded line regained", 3, 4, float(jump)), state
        raise InvalidParameterError("region", old, "has no end condition")

    def flown(self, states, regions) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and turn-rate vector ``omega = v x a / V**2`` of each sample (N, 3)."""
        states = np.asarray(states, dtype=float)
        params = np.stack([self._parameters(int(k), np.zeros(3)) for k in range(5)])
        acc = np.reshape(cone_command(states, params[np.asarray(regions)]), (-1, 3))
        vel = states[:, 3:6]
        omega = np.cross(vel, acc) / np.einsum("ij,ij->i", vel, vel)[:, None]
        return vel.copy(), omega

    def status(self, t_final: float, failed: bool) -> list[tuple[str, str]]:
        """``Simulation_Incomplete`` when ``t_final`` came before the rejoin."""
        if self.region != Region.REJOINED and not failed:
            return [
                ("Simulation_Incomplete", f"t_final={t_final:g} s came before the rejoin "
                 f"(still in region {int(self.region)})")
            ]  # fmt: skip
        return []

    def review(self, trajectory) -> list[tuple[str, str]]:
        """Nothing: the replay judges the clearance, the acceleration and the rejoin."""
        return []

    # ------------------------------------------------------------------ helpers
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
        return ManeuverPlan(
            maneuver="cone", needed=needed, detection_time=float(time), detection_point=pos,
            detection_distance=float(np.linalg.norm(rel)), tangent=self.tangent,
            avoid_direction=n, normal=normal, along=float(rel @ self.tangent),
            offset=-float(rel @ n), out_of_plane=float(rel @ normal), miss_distance=float(miss),
            r_effective=self.radius, dd_effective=nan, r2=nan, chi1=nan, delta=nan, ell=nan,
            alpha=nan, radius=np.full(3, math.inf), duration=nan3,
            a_lat=np.array([self.a_lat, nan, nan]), centers=np.full((3, 3), nan), laws=(),
        )  # fmt: skip


__test__ = doctests(globals())
