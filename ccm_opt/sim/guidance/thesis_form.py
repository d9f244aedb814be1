"""The thesis's own 3D maneuver: coupled heading and elevation rates (Ch. 5, Eqs. 5.1-5.5).

:class:`ThesisGuidance` is the ``form="thesis"`` of :func:`ccm_opt.sim.replay.simulate`. It flies
the three regions of Ch. 4 (radii R2, R_sphere, R2 of Eq. 4.8, signs +, -, +), but instead of
turning the velocity about a fixed axis (the geometric form of
:class:`~ccm_opt.sim.guidance.ReactiveGuidance`) it integrates the thesis's angle rates
(:data:`~ccm_opt.models.frames.thesis_rates`, Eqs. 5.2-5.3) into the elevation phi and heading mu
(Eq. 5.4) and rebuilds the velocity from them with the DCM of Eq. 4.14 (Eq. 5.5). The state
integrated is ``[north, east, down, phi, mu, V]`` (:data:`~ccm_opt.models.frames.thesis_rhs`).

Reading choices (the thesis leaves them open)
---------------------------------------------
* ``R`` in Eqs. 5.1-5.3 is the radius of the region's arc (R2 or R_sphere), the R of Eq. 4.7;
  its sign is that of the planar turn (+ in regions 1 and 3, - in region 2).
* The first fix, 1 in place of ``tan(phi)`` "when both heading and elevation are 0 deg", is
  decided once, on the direction of flight at detection (within
  :data:`~ccm_opt.models.frames.ZERO_ANGLE_TOL`), and holds for the whole maneuver: the thesis
  means it as the case "the vehicle avoids the obstacle in elevation plane". Applied only at
  the instant the angles are zero, the turn would die out after the first step.
* The second fix, "an error bound around 90 deg", clips phi inside ``tan`` and ``cos`` to
  ``90 deg - elevation_band`` (default 1 deg).
* The thesis sizes R2 by Eq. 4.8 from the distance at detection; it knows only obstacles on
  the path, and so does this form (the collision-cone test still decides whether to turn).
* Region 1 ends at the tangent point (range rate rises through 0) and region 2 when the
  distance from the commanded line, in 3D, falls below ell (Eq. 4.19), as in Sec. 4.2.
* The transition logic of Sec. 5.1: region 3 ends when "the heading and elevation angles are
  the same as in the commanded trajectory". Eqs. 5.2-5.3 move the direction of flight back
  and forth along one curve of directions through the commanded one (the rates only scale
  with the sign and radius of the region), so region 3 ends where the velocity crosses the
  commanded direction along that curve: ``v . n0`` rises through 0, ``n0`` the direction of
  the first turn. There the heading and elevation errors are compared with ``settle_tol``
  (default 1e-6 rad): within it the vehicle is settled and flies straight on with the
  velocity it has (the thesis does not put it back on the commanded line); outside it the
  condition cannot hold and the vehicle keeps turning to the end of the replay.
* Sec. 5.1's first transition rule, ``transition="distance"``: region 3 ends when the
  distance to the obstacle rises back to the distance of detection
  (:func:`~ccm_opt.sim.guidance.base.distance_transition`), and the vehicle settles there:
  its heading and elevation are set to the commanded ones, a jump recorded in the event's
  ``heading_jump``, and it flies on from where it is
  (:func:`~ccm_opt.sim.guidance.base.settle_velocity`). The thesis gives the reason it keeps
  the heading rule for 3D: with coupled rates the vehicle is not on the commanded line there
  (on Table 3 it settles 7.95 m off it, turning by 21.1 deg, where the heading rule leaves it
  0.87 m off), and the replay's status says ``Not_Rejoined`` (after any graver trouble).

Where the equations give no turn at all (level flight heading South; vertical flight, where
the band makes both rates vanish) the law cannot avoid: it says so in the detection event and
flies on, and the replay's status and metrics show the crossing of the avoidance sphere.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..._casadi import doctests, scalar_call, symbolic
from ..._validation import real_number
from ...errors import InvalidParameterError
from ...models.frames import (
    flight_angles,
    flight_frame,
    thesis_rates,
    thesis_turn_direction,
    zero_angles,
)
from ...models.geometry import maneuver as three_arc_maneuver
from ...models.kinematics import body_to_ned, range_rate, turn_rate_vector, velocity_ned
from ..vehicles import AnglePointMass
from .base import (
    TRANSITIONS,
    Event,
    GuidanceBase,
    ManeuverPlan,
    ParameterLayout,
    Region,
    RegionLaw,
    arc_centers_ned,
    collision_course,
    detection_time,
    distance_transition,
    region_laws,
    settle_velocity,
    straight_law,
    within_detection,
)
from .signals import guidance_signals

__all__ = [
    "THESIS_SIGNALS",
    "ThesisGuidance",
    "thesis_acceleration",
    "thesis_command",
    "thesis_form_signals",
    "thesis_signals",
]

THESIS_SIGNALS = ("detection", "range_rate", "line_offset", "heading_offset")
"""Names of the outputs of :data:`thesis_signals`, in order."""

_SIGNAL_IN = [
    ("position", 3),
    ("velocity", 3),
    ("obstacle_center", 3),
    "detection_distance",
    ("path_origin", 3),
    ("tangent", 3),
    ("turn_direction", 3),
    "ell",
]


@symbolic(_SIGNAL_IN, list(THESIS_SIGNALS))
def thesis_signals(pos, vel, obstacle, dd, origin, t, n0, ell):
    """The state functions that switch the regions of the thesis form (Secs. 4.2 and 5.1).

    Parameters
    ----------
    position, velocity : array_like, shape (..., 3)
        Vehicle NED position [m] and velocity [m/s].
    obstacle_center : array_like, shape (..., 3)
        Obstacle center [m].
    detection_distance : float or array_like
        Detection distance dd [m].
    path_origin : array_like, shape (..., 3)
        A point of the commanded line (the start) [m].
    tangent : array_like, shape (..., 3)
        Unit commanded direction ``t``.
    turn_direction : array_like, shape (..., 3)
        Unit direction ``n0`` of the first turn (at detection).
    ell : float or array_like
        Threshold distance from the commanded line (Eq. 4.19) [m].

    Returns
    -------
    detection, range_rate : float or ndarray
        As in :data:`~ccm_opt.sim.guidance.guidance_signals` (Sec. 3.2, Eq. 4.16).
    line_offset : float or ndarray
        Distance from the commanded line minus ``ell`` [m]: falls through 0 when region 2
        ends (Eq. 4.19, the distance measured in 3D).
    heading_offset : float or ndarray
        ``v . n0 / |v|``: rises through 0 where region 3 brings the direction of flight back
        to the commanded one (Sec. 5.1's transition logic).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.thesis_form import thesis_signals
    >>> sig = thesis_signals([0, 3, 4], [30, 0, 0], [100, 0, 0], 75.0, [0, 0, 0],
    ...                      [1, 0, 0], [0, 1, 0], 4.0)
    >>> [round(float(s), 4) for s in sig]
    [25.1249, -29.9626, 1.0, 0.0]
    """
    s = guidance_signals.named(pos, vel, obstacle, dd, origin, n0, ell)
    line_offset = ca.norm_2(ca.cross(pos - origin, t)) - ell
    return s["detection"], s["range_rate"], line_offset, s["heading_offset"]


@symbolic([("state", 6), ("parameters", 3)], [("rates", (2, 1))])
def thesis_command(x, par):
    """The thesis form's command: elevation and heading rates of Eqs. 5.2-5.3 (Sec. 5.1).

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[north, east, down, phi, mu, V]`` of :class:`~ccm_opt.sim.vehicles.AnglePointMass`.
    parameters : array_like, shape (..., 3)
        ``[curvature, elevation_band, unit_tan]`` as in
        :data:`~ccm_opt.models.frames.thesis_rates`.

    Returns
    -------
    ndarray, shape (..., 2)
        ``[phi_dot, mu_dot]`` [rad/s]; with the angle point mass this is
        :data:`~ccm_opt.models.frames.thesis_rhs`.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.thesis_form import thesis_command
    >>> thesis_command([0, 0, 0, 0, 0, 30.0], [1 / 75, 0.0, 1.0]).round(6).tolist()
    [0.4, 0.0]
    """
    phidot, mudot = thesis_rates.casadi(x[3], x[4], x[5], par[0], par[1], par[2])
    return ca.vertcat(phidot, mudot)


THESIS_FORM_PARAMETERS = ParameterLayout(
    ("obstacle_center", 3),
    ("detection_distance", 1),
    ("path_origin", 3),
    ("tangent", 3),
    ("turn_direction", 3),
    ("ell", 1),
)
"""The thesis form's signal parameters, by name (the inputs of :data:`thesis_signals` after the
state): positions relative to the segment's start."""


@symbolic([("state", 6), ("parameters", THESIS_FORM_PARAMETERS.size)], list(THESIS_SIGNALS))
def thesis_form_signals(x, q):
    """The thesis form's switching signals of an angle state, with its parameter vector.

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[north, east, down, phi, mu, V]``.
    parameters : array_like, shape (..., 14)
        ``[obstacle centre (3), dd, path origin (3), tangent t (3), first turn n0 (3), ell]``,
        the vector :meth:`ThesisGuidance.signal_parameters` lays out.

    Returns
    -------
    detection, range_rate, line_offset, heading_offset : float or ndarray
        :data:`thesis_signals` at the velocity of Eq. 5.5.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.thesis_form import thesis_form_signals
    >>> q = [100, 0, 0, 75.0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 4.0]
    >>> [round(float(s), 4) for s in thesis_form_signals([0, 3, 4, 0, 0, 30], q)]
    [25.1249, -29.9626, 1.0, 0.0]
    """
    vel = velocity_ned.casadi(x[5], x[4], x[3])
    p = THESIS_FORM_PARAMETERS.unpack(q)
    return thesis_signals.casadi(x[0:3], vel, *(p[name] for name in THESIS_FORM_PARAMETERS.names))


class ThesisGuidance(GuidanceBase):
    """The thesis's 3D guidance law (Ch. 5) as a state machine on ``[R, phi, mu, V]``.

    Parameters
    ----------
    scenario : Scenario
        The encounter (any plane; the thesis form does not use ``avoidance``).
    elevation_band : float, default radians(1)
        Half-width of the band around +-90 deg elevation [rad] (:data:`~ccm_opt.models.frames.
        thesis_rates`).
    settle_tol : float, default 1e-6
        Tolerance on the heading and elevation errors at which the vehicle counts as settled
        on the commanded direction [rad].
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends (Sec. 5.1, :data:`~ccm_opt.sim.guidance.base.TRANSITIONS`): the
        heading and elevation regained, or the distance to the obstacle back at the distance
        of detection, where the heading and elevation are set to the commanded ones.

    Attributes
    ----------
    settled : bool or None
        None until region 3 ends; then whether the heading and elevation were regained (under
        the distance rule they are set, so True).
    settle_error : tuple of float
        Heading and elevation errors where region 3 ended [rad] (NaN before); under the
        distance rule, the jumps of the settle.
    no_turn : bool
        The equations give no turn at the direction of flight at detection.
    unit_tan : bool
        The first fix (1 in place of tan(phi)) is on for this maneuver.

    Notes
    -----
    The module notes list the reading choices. It implements
    :class:`~ccm_opt.sim.guidance.base.Guidance`: it commands the rates of Eqs. 5.2-5.3
    (:data:`thesis_command`) to its own vehicle model, the point mass in the angle state
    (:class:`~ccm_opt.sim.vehicles.AnglePointMass`), and its trouble (no turn, not settled,
    the sphere crossed, the plane left) comes back from :meth:`status` and :meth:`review`.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.thesis_form import ThesisGuidance
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> g = ThesisGuidance(thesis_scenario(3))
    >>> g.law().signal, [round(float(x), 6) for x in g.initial_state()[3:]]
    ('detection', [0.523599, 1.047198, 30.0])
    """

    dynamics = AnglePointMass()
    command = thesis_command
    signals = thesis_form_signals

    def __init__(
        self,
        scenario,
        elevation_band: float = math.radians(1.0),
        settle_tol=1e-6,
        transition: str = "heading",
    ):
        scenario.single_obstacle("ThesisGuidance")
        elevation_band = real_number("elevation_band", elevation_band)
        settle_tol = real_number("settle_tol", settle_tol, positive=True)
        if not 0.0 <= elevation_band < math.pi / 2:
            raise InvalidParameterError("elevation_band", elevation_band, "must be in [0, pi/2)")
        if transition not in TRANSITIONS:
            raise InvalidParameterError(
                "transition", transition, f"must be one of {list(TRANSITIONS)}"
            )
        self.scenario = scenario
        self.maneuver = "curvature"
        self.transition = transition
        self.region = Region.CRUISE
        self.plan: ManeuverPlan | None = None
        self.origin = np.asarray(scenario.start, dtype=float)
        self.tangent = np.asarray(scenario.velocity, dtype=float) / scenario.speed
        self.heading0, self.elevation0 = flight_angles(scenario.velocity)
        self.elevation_band = elevation_band
        self.settle_tol = settle_tol
        self.unit_tan = zero_angles(self.heading0, self.elevation0)
        self.settled: bool | None = None
        self.settle_error = (math.nan, math.nan)
        self.no_turn = False
        self._gave_up = False
        self._time = 0.0
        self._cruise_guess = detection_time(scenario)

    def initial_state(self) -> np.ndarray:
        """``[start, phi, mu, V]`` of the commanded flight."""
        return self.dynamics.initial_state(self.origin, self.scenario.velocity)

    def velocity(self, state) -> np.ndarray:
        """NED velocity of a state (Eq. 5.5): ``C(B, NED) [V 0 0]``, shape (3,) or (3, N)."""
        return self.dynamics.velocity(state)

    def law(self) -> RegionLaw:
        """The law of the current region (``turn_rate`` is the nominal planar one)."""
        if self.region in (Region.REGION1, Region.REGION2, Region.REGION3):
            law = self.plan.laws[self.region - 1]
            if self._gave_up:
                law = RegionLaw(**{**law.__dict__, "signal": None})
            return law
        return straight_law(self.region, self.plan, self._cruise_guess)

    def command_parameters(self) -> np.ndarray:
        """``[curvature, elevation_band, unit_tan]`` of :data:`thesis_command`."""
        k = 0.0
        if self.region in (Region.REGION1, Region.REGION2, Region.REGION3):
            sign = -1.0 if self.region == Region.REGION2 else 1.0
            k = sign / self.plan.radius[self.region - 1]
        return np.array([k, self.elevation_band, float(self.unit_tan)])

    def curvatures(self) -> np.ndarray:
        """Signed curvature ``+-1/R`` of regions 0-4 [1/m] (0 outside the maneuver)."""
        out = np.zeros(5)
        if self.plan is not None and self.plan.needed and not self.no_turn:
            out[1:4] = np.array([1.0, -1.0, 1.0]) / self.plan.radius
        return out

    def signal_parameters(self, origin=None) -> np.ndarray:
        """The parameters of :data:`thesis_form_signals`, positions relative to ``origin``.

        ``[obstacle centre, dd, path origin, tangent t, first turn n0, ell]``; in region 3
        under the distance rule the ``dd`` slot holds the distance of detection.
        """
        base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        n0 = np.zeros(3) if self.plan is None else self.plan.avoid_direction
        center = self.scenario.obstacle.position(self._time)
        dd = self.scenario.detection_distance
        if self.region == Region.REGION3 and self.transition == "distance":
            dd = self.plan.detection_distance
        return THESIS_FORM_PARAMETERS.pack(
            obstacle_center=center - base,
            detection_distance=dd,
            path_origin=self.origin - base,
            tangent=self.tangent,
            turn_direction=n0,
            ell=self.law().ell,
        )

    def detects(self, state) -> bool:
        """Detection test on a state: within dd and closing on the obstacle (Eq. 4.16)."""
        pos, vel = np.asarray(state[:3], dtype=float), self.velocity(state)
        center = self.scenario.obstacle.position(self._time)
        near = within_detection(np.linalg.norm(pos - center), self.scenario.detection_distance)
        return bool(near and scalar_call(range_rate, pos, vel, center)["range_rate"] < 0)

    def _plan(self, time, pos, vel) -> ManeuverPlan:
        sc = self.scenario
        center = sc.obstacle.position(time)
        rs, speed = sc.r_sphere, float(np.linalg.norm(vel))
        tangent = vel / speed
        rel = center - pos
        dist = float(np.linalg.norm(rel))
        needed, miss, _ = collision_course(pos, vel, center, rs)
        n0 = thesis_turn_direction(vel, self.elevation_band, self.unit_tan)
        self.no_turn = needed and not np.any(n0)
        if not np.any(n0):  # a frame for the record only: the up side of the elevation
            n0 = flight_frame(vel)[2]
        b = np.cross(tangent, n0)
        m = scalar_call(three_arc_maneuver, speed, dist, rs, 0.0)
        radius, duration, a_lat, r2_, chi1, delta, ell = (
            m[k] for k in ("radius", "duration", "a_lat", "r2", "chi1", "delta", "ell")
        )
        centers = arc_centers_ned(pos, tangent, n0, dist, rs, 0.0)
        # the equations turn slower than V / R away from special directions: size the
        # integration horizon (only that) by the rate at detection
        chi, gamma = flight_angles(vel)
        rates = scalar_call(
            thesis_rates, gamma, chi, 1.0, 1.0, self.elevation_band, float(self.unit_tan)
        )
        phidot, mudot = rates["elevation_rate"], rates["heading_rate"]
        factor = max(math.hypot(phidot, mudot * math.cos(gamma)), 0.05)
        signals = [("range_rate", +1, 0.0), ("line_offset", -1, ell), ("heading_offset", +1, 0.0)]
        names = ["tangent point", "leave avoidance circle", "commanded heading and elevation"]
        signed = [s * speed / r for s, r in zip((1, -1, 1), radius, strict=True)]
        laws = region_laws(b, signed, radius, np.asarray(duration) / factor, signals, names)
        if self.transition == "distance":
            laws = (*laws[:2], distance_transition(laws[2]))
        return ManeuverPlan(
            maneuver="curvature",
            needed=needed,
            detection_time=float(time),
            detection_point=pos,
            detection_distance=dist,
            tangent=tangent,
            avoid_direction=n0,
            normal=b,
            along=float(rel @ tangent),
            offset=-float(rel @ n0),
            out_of_plane=float(rel @ b),
            miss_distance=float(miss),
            r_effective=rs,
            dd_effective=dist,
            r2=float(r2_),
            chi1=float(chi1),
            delta=float(delta),
            ell=float(ell),
            alpha=math.nan,
            radius=np.asarray(radius, dtype=float),
            duration=np.asarray(duration, dtype=float),
            a_lat=np.asarray(a_lat, dtype=float),
            centers=centers,
            laws=laws if needed else (),
        )

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """Apply the end of the current region at ``(time, state)``.

        Returns
        -------
        event : Event
            The switch (``region_from == region_to`` when nothing changes: path clear, no
            turn possible, or heading and elevation not regained).
        state : ndarray (6,)
            The state after it: unchanged, except under the distance rule at the end of
            region 3, where the heading and elevation are set to the commanded ones.
        """
        state = np.array(state, dtype=float)
        self._time = float(time)
        old = self.region
        if old == Region.CRUISE:
            self.plan = self._plan(time, state[:3], self.velocity(state))
            if not self.plan.needed:
                return Event(float(time), "detection (path clear)", 0, 0), state
            if self.no_turn:
                name = "detection (no turn: Eqs. 5.2-5.3 vanish at this direction)"
                return Event(float(time), name, 0, 0), state
            self.region = Region.REGION1
            return Event(float(time), "detection", 0, 1), state
        if old in (Region.REGION1, Region.REGION2):
            self.region = Region(old + 1)
            return Event(float(time), self.plan.laws[old - 1].end_event, old, old + 1), state
        if old == Region.REGION3 and self.transition == "distance":
            return self._settle(time, state)
        if old == Region.REGION3 and not self._gave_up:
            d_mu = abs(math.remainder(state[4] - self.heading0, 2 * math.pi))
            d_phi = abs(state[3] - self.elevation0)
            self.settle_error = (d_mu, d_phi)
            self.settled = max(d_mu, d_phi) <= self.settle_tol
            if self.settled:
                self.region = Region.REJOINED
                return Event(float(time), "commanded heading and elevation regained", 3, 4), state
            self._gave_up = True
            name = f"heading and elevation not regained (errors {d_mu:.3g}, {d_phi:.3g} rad)"
            return Event(float(time), name, 3, 3), state
        raise InvalidParameterError("region", int(old), "has no end condition")

    def _settle(self, time: float, state: np.ndarray) -> tuple[Event, np.ndarray]:
        """Sec. 5.1's first rule: at the distance of detection, take the commanded angles."""
        d_mu = math.remainder(state[4] - self.heading0, 2 * math.pi)
        d_phi = state[3] - self.elevation0
        self.settle_error = (abs(d_mu), abs(d_phi))
        self.settled = True
        _, jump = settle_velocity(self.velocity(state), self.tangent, self.plan.avoid_direction)
        state[3], state[4] = self.elevation0, state[4] - d_mu
        self.region = Region.REJOINED
        return Event(float(time), self.plan.laws[2].end_event, 3, 4, jump), state

    def flown(self, states, regions) -> tuple[np.ndarray, np.ndarray]:
        """Velocity (Eq. 5.5) and the turn-rate vector of the acceleration actually flown.

        The turn rate is ``v x a / V**2``, so that ``omega x v`` is the acceleration of
        :func:`thesis_acceleration` (perpendicular to the velocity).
        """
        states = np.asarray(states, dtype=float)
        velocity = self.velocity(states.T).T
        acc = thesis_acceleration(
            states, self.curvatures()[regions], self.elevation_band, self.unit_tan
        )
        speed2 = np.sum(velocity**2, axis=1)
        return velocity, turn_rate_vector(velocity, acc, speed2)

    def status(self, t_final: float, failed: bool) -> list[tuple[str, str]]:
        """What kept the thesis form from completing its maneuver (Sec. 5.1).

        ``Cannot_Avoid`` (no turn at this direction), ``Not_Rejoined`` (region 3 came back
        without the heading and elevation; under the distance rule, the settle had to turn
        the vehicle by more than ``settle_tol``) or ``Simulation_Incomplete`` (``t_final``
        first).
        """
        if self.no_turn:
            chi, gamma = np.degrees([self.heading0, self.elevation0]) + 0.0
            return [
                (
                    "Cannot_Avoid",
                    f"thesis form cannot avoid: Eqs. 5.2-5.3 give no turn at "
                    f"heading {chi:.6g} deg, elevation {gamma:.6g} deg",
                )
            ]
        if self.transition == "distance" and self.settled:
            jumps = np.degrees(self.settle_error)
            if max(self.settle_error) > self.settle_tol:
                return [
                    (
                        "Not_Rejoined",
                        f"settled at the detection distance by a jump of "
                        f"{jumps[0]:.3g} deg in heading and {jumps[1]:.3g} deg in elevation",
                    )
                ]
            return []
        if self.settled is False:
            errors = ", ".join(f"{e:.3g}" for e in self.settle_error)
            return [
                (
                    "Not_Rejoined",
                    f"did not settle: heading and elevation errors ({errors}) "
                    f"rad exceed settle_tol={self.settle_tol:g} where region 3 came back",
                )
            ]
        if self.region != 4 and not failed:
            return [
                (
                    "Simulation_Incomplete",
                    f"did not settle before t_final={t_final:g} s "
                    f"(still in region {int(self.region)})",
                )
            ]
        return []

    def review(self, trajectory) -> list[tuple[str, str]]:
        """Where the thesis form's path leaves the plane of the maneuver it means to fly.

        The clearance and the rejoin are judged by the replay for every law.
        """
        m = trajectory.metrics()
        if m.plane_deviation > 1e-6:
            return [("Plane_Left", f"path leaves the plane by {m.plane_deviation:.3g} m")]
        return []


def thesis_acceleration(states, curvatures, elevation_band, unit_tan) -> np.ndarray:
    """Acceleration of the thesis form at sampled states (Eqs. 5.2-5.5).

    Parameters
    ----------
    states : array_like (N, 6)
        ``[north, east, down, phi, mu, V]`` as integrated by the thesis form.
    curvatures : array_like (N,)
        Signed ``+-1/R`` of the region of each sample [1/m] (0 in cruise).
    elevation_band : float
        As in :data:`~ccm_opt.models.frames.thesis_rates` [rad].
    unit_tan : bool
        The thesis's first fix.

    Returns
    -------
    ndarray (N, 3)
        ``a = V (phi_dot up + mu_dot cos(phi) right)`` [m/s^2], the time derivative of the
        velocity of Eq. 5.5; perpendicular to the velocity, its norm is the lateral
        acceleration (Eq. 3.6).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.thesis_form import thesis_acceleration
    >>> thesis_acceleration([[0, 0, 0, 0, 0, 30.0]], [1 / 75], 0.0, True).round(6) + 0.0
    array([[  0.,   0., -12.]])
    """
    x = np.atleast_2d(np.asarray(states, dtype=float))
    phi, mu, v = x[:, 3], x[:, 4], x[:, 5]
    phidot, mudot = thesis_rates(phi, mu, v, curvatures, elevation_band, float(unit_tan))
    phidot, mudot = np.reshape(phidot, -1), np.reshape(mudot, -1)
    dcm = np.reshape(body_to_ned(mu, phi), (-1, 3, 3))
    right, up = dcm[:, :, 1], -dcm[:, :, 2]  # the flight frame's sides (flight_frame)
    return v[:, None] * (phidot[:, None] * up + (mudot * np.cos(phi))[:, None] * right)


__test__ = doctests(globals())
