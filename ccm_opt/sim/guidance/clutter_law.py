"""The collision cone method in a cluttered world: many obstacles, seen late (Sec. 7.1).

The thesis avoids one obstacle, reported by a perfect sensor at the detection distance. Its
Sec. 7.1 asks for pop-up obstacles and a detection algorithm. :class:`ClutterGuidance` flies
a field of obstacles, static and moving mixed, as the sensor reports them (the replay asks the
sensor in every region; see ``watches`` in :mod:`~ccm_opt.sim.guidance.base`). It is a state
machine over the single-obstacle laws:

* **Threat selection.** Of the obstacles detected and not yet passed, those whose avoidance
  sphere the straight flight from the vehicle's state enters are threats (the collision-cone
  test in relative velocity, :data:`~ccm_opt.models.cone.collision_cone`); the one with the
  earliest closest approach is avoided first.
* **The maneuver** is the single-obstacle law's from the vehicle's state at that instant:
  :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` around a static threat,
  :class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance` around a moving one, each planned
  on the line of flight the vehicle is on.
* **Enclosing spheres.** Static obstacles whose spheres overlap (centres closer than
  ``2 r_sphere``: no path between keeps both spheres) are avoided as one, the smallest sphere
  enclosing their spheres (:func:`~ccm_opt.models.enclosing.enclosing_sphere`). So is a static
  obstacle whose sphere the planned path would enter: it joins the group, and the group is
  planned again, until the planned path keeps every known static sphere.
* **Re-planning.** A detection during a maneuver re-plans from the state at that instant when
  the rest of the planned path enters the newly detected obstacle's sphere; otherwise the
  maneuver goes on and the obstacle is assessed when it ends.
* **Late detection.** Detected closer than the three arcs need at ``a_max`` for
  ``r_sphere`` (Eq. 6.10: ``R2 >= V**2 / a_max``), the radius is re-sized at the actual range
  by :func:`~ccm_opt.optimize.radius.optimize_radius`; when no radius is feasible there, the
  vehicle turns at ``a_max`` away from the threat until it has passed it
  (``Avoidance_Infeasible``, with the range that would have sufficed).
* **Shortfalls.** When no maneuver the law can fly keeps every known sphere (a cluster seen
  too late, a vehicle already inside a group's enclosing sphere), the one planned to enter them
  least is flown, and the status says so (``Clutter_Infeasible``, with the depth planned).
* **Return.** After the last threat the vehicle flies back to the commanded line on two arcs
  (:func:`~ccm_opt.sim.guidance.paths.return_path`), when that path keeps every known sphere
  clear; otherwise it flies on until it does.

The law reads the time (``clock = True``), as the intruder law does, so that static and
moving obstacles share one set of signals (:func:`~ccm_opt.sim.guidance.intruder.
intruder_signals`). With one obstacle, :func:`~ccm_opt.sim.replay.simulate` keeps flying the
single-obstacle laws; this law with one static obstacle flies the same path to the
integrator's tolerance.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..._casadi import doctests, scalar_call
from ...errors import InvalidParameterError
from ...models.cone import collision_cone
from ...models.enclosing import enclosing_sphere, overlap_clusters
from ...models.geometry import maneuver as three_arc_maneuver
from ...models.geometry import r2
from ...optimize.radius import optimize_radius
from ..obstacles import ConstantVelocity, Obstacle, is_moving, next_prediction_change
from ..sensors import PerfectSensor
from .base import TANGENT_TOL, TRANSITIONS, Event, GuidanceBase, Region, RegionLaw
from .intruder import (
    IntruderGuidance,
    _motion_parameters,
    _same_velocity,
    clocked_turn_command,
    intruder_parameters,
    intruder_signals,
    intruder_vector,
)
from .paths import _Piece, _plan_pieces, _return_pieces, _rotate_in_plane, return_path
from .planar import MANEUVERS, PLANAR_PARAMETERS, ReactiveGuidance, plan_about, plane_frame

__all__ = [
    "MANEUVER_KINDS",
    "ClutterGuidance",
    "ClutterManeuver",
    "ObstacleEncounter",
]

MANEUVER_KINDS = ("avoid", "escape", "return")
"""What a :class:`ClutterManeuver` is: the three arcs (or the sharp turn) around a threat or
an enclosing sphere, a turn at ``a_max`` away from a threat no radius avoids, or the two arcs
back to the commanded line."""

_SAMPLES = 48  # samples per region of a planned path checked against the known spheres
_CLEAR_TOL = 1e-6  # relative to r_sphere: a planned path this close to a sphere keeps it
_MAX_GROUP = 12  # largest group planned as one enclosing sphere
_ON_LINE_TOL = 1e-7  # offset (in dd) and heading [rad] within which the vehicle is on its line:
# a tenth of the replay's tolerance of "settled", far above what the return flies to


@dataclass(frozen=True)
class ClutterManeuver:
    """One maneuver the clutter law decided, from the vehicle's state at ``time``.

    Attributes
    ----------
    index : int
        Its place in the flight (0 first).
    kind : str
        One of :data:`MANEUVER_KINDS`.
    time : float
        When it was decided [s].
    threats : tuple of int
        The obstacles it avoids (indices into ``scenario.obstacles``; several for an
        enclosing sphere, none for a return).
    center : ndarray (3,)
        Centre of the sphere avoided at ``time`` [m] (the enclosing sphere's, or the
        obstacle's where it is then); NaN for a return.
    radius : float
        Radius of the sphere avoided [m]: ``r_sphere``, a re-sized radius, or the enclosing
        sphere's; NaN for a return.
    range : float
        Distance from the vehicle to ``center`` at ``time`` [m].
    plan : ManeuverPlan or None
        The single-obstacle law's plan (None for an escape or a return).
    feasible : bool
        Whether the maneuver keeps its sphere within ``a_max``.
    resized : bool
        Whether the radius was re-sized at a late detection (below the one asked for).
    needed_range : float
        For an infeasible threat: the least detection range at which a radius is feasible
        [m] (``sqrt(R_lo**2 + 2 R_lo V**2 / a_max)``, see :class:`ClutterGuidance`); NaN
        otherwise.
    reason : str
        Why it was decided (the detection, the end of the maneuver before, ...).
    """

    index: int
    kind: str
    time: float
    threats: tuple[int, ...]
    center: np.ndarray
    radius: float
    range: float
    plan: object
    feasible: bool
    resized: bool
    needed_range: float
    reason: str


@dataclass(frozen=True)
class ObstacleEncounter:
    """What happened with one obstacle of the field: its detection and what avoided it.

    Attributes
    ----------
    index : int
        Index into ``scenario.obstacles``.
    detected : bool
        Whether the sensor ever reported it.
    detection_time, detection_range : float
        When, and at what distance from its centre (where it was), it was first reported
        [s, m]; NaN when never.
    avoided_by : tuple of int
        The maneuvers (:attr:`ClutterManeuver.index`) that had it among their threats.
    radius : float
        The radius its avoidance was sized for [m]: ``r_sphere`` (the scenario's; also for
        a member of an enclosing sphere, whose sphere it contains), or the re-sized radius
        of a late detection (the smallest, if several).
    """

    index: int
    detected: bool
    detection_time: float
    detection_range: float
    avoided_by: tuple[int, ...]
    radius: float


def _planning_copy(obstacle) -> Obstacle:
    """The obstacle as a single-obstacle law plans around it: no pop-up (it is detected) and,
    at rest, no physical radius (a re-sized radius may come down to it); a moving one keeps
    its radius, which the intruder law reports the separation from."""
    if is_moving(obstacle):
        return Obstacle(obstacle.center, obstacle.radius, motion=obstacle.motion)
    return Obstacle(obstacle.center)


class _SidedGuidance(ReactiveGuidance):
    """The planar law, its turn forced to one side when ``turn`` is set (+1 or -1 times the
    plane's side, as :func:`~ccm_opt.sim.guidance.planar.plan_about` takes it)."""

    turn = None

    def _decide(self, position, velocity, time: float):
        center = self.scenario.obstacle.position(time)
        return plan_about(
            self.scenario,
            position,
            velocity,
            self.maneuver,
            time,
            center,
            self.scenario.r_sphere,
            turn=self.turn,
        )


class ClutterGuidance(GuidanceBase):
    """The CCM law over a field of obstacles, as the sensor reports them (Sec. 7.1).

    Parameters
    ----------
    scenario : Scenario
        The field, with a numeric ``r_sphere`` (:func:`~ccm_opt.sim.scenario.resolve_radius`),
        in the horizontal or vertical plane; one obstacle or several
        (``scenario.obstacles``), static and moving mixed.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The single-obstacle maneuver flown against each threat.
    dynamics : VehicleDynamics, optional
        The vehicle model (the point mass, state 6); default the scenario's.
    transition : {"heading", "distance"}, default "heading"
        How region 3 of each three-arc maneuver ends (Sec. 5.1).
    return_radius : float, optional
        Radius of the arcs back to the commanded line [m]. Default: the thesis's R2 of the
        scenario on its path (``(dd**2 - r_sphere**2) / (2 r_sphere)``, Eq. 4.8), at least
        ``V**2 / a_max``.

    Raises
    ------
    InvalidParameterError
        Naming the parameter: a 3D scenario, an unknown maneuver or transition, a
        non-positive ``return_radius``, or dynamics other than the point mass.

    Notes
    -----
    *Threat order.* A known obstacle ``k`` at ``c_k`` with velocity ``u_k`` is a threat when
    the straight flight at the vehicle's velocity ``v`` enters its sphere:
    ``collision_cone(c_k - p, v - u_k, r_sphere)`` gives a miss distance below
    ``r_sphere (1 - TANGENT_TOL)`` and a time to closest approach ``t_k > 0``. The threat
    with the smallest ``t_k`` is avoided first; a tie goes to the lower index.

    *Candidates.* Each maneuver the law could fly is checked before it is flown, as arcs and
    legs (:mod:`~ccm_opt.sim.guidance.paths`), against every other known obstacle: exactly
    for one at rest (the distance from its centre to each arc), on samples against where it
    will be for a moving one. Its *margin* is the least clearance from their spheres (and, for
    a re-sized radius, what it gives up on its own). In threat order, for each threat: the
    maneuver around its group on the law's own side, then (at rest) on the other side, then
    around the threat alone; the first with a margin of at least ``-1e-6 r_sphere`` is flown.
    When none has, the one with the largest margin is flown (``Clutter_Infeasible``, with its
    depth), or, during a maneuver, that maneuver goes on if its own margin is larger.

    *Enclosing sphere.* For equal spheres the smallest sphere enclosing a group is the
    smallest ball around their centres, of radius ``rho_c``, grown by ``r_sphere``; it
    contains every member's sphere, so keeping it keeps them all, and no smaller sphere
    does. Its physical core (the radius passed to the radius problem on a late detection)
    is ``rho_c + max r_obstacle``. Only static obstacles are grouped: a moving one has no
    fixed enclosing sphere; it is avoided alone, by the intruder law.

    *Late detection.* At a range ``d`` the three arcs around a sphere of radius ``R`` need
    ``R2 = (d**2 - R**2) / (2 R) >= k = V**2 / a_max`` (Eq. 6.10), i.e.
    ``R <= R_max(d) = d**2 / (k + sqrt(k**2 + d**2))``. When the sphere asked for is larger,
    the radius is re-sized by ``optimize_radius(V, d, R_lo, a_max)``, ``R_lo`` the
    physical radius (the core of an enclosing sphere), which also keeps region 2 within
    ``a_max`` (Eq. 6.9, ``R >= k``). When ``max(R_lo, k) > R_max(d)`` no radius is feasible:
    ``R_max(d) >= R_lo`` needs ``d >= sqrt(R_lo**2 + 2 k R_lo)``, the range reported as
    ``needed_range``; the vehicle turns at ``a_max`` away from the threat until its range
    rate to it rises through 0. These are Eq. 6.10 on the path; off it (an offset ``h``) the
    arcs of Eq. 4.8 are tighter, so the radius is then the largest, down to ``max(R_lo, k)``,
    whose three arcs keep ``a_max`` (bisection on the radius over the plan's own geometry). A
    moving threat no maneuver within ``a_max`` keeps clear of (the intruder law's plan
    infeasible) is escaped in the same way, with the intruder law's sufficient detection
    distance as ``needed_range``.

    *Re-planning.* A detection during a maneuver re-plans from the state at that instant when
    the rest of the maneuver enters the new obstacle's sphere, or when the new obstacle is a
    threat of the line the maneuver rejoins (planned later, it would be nearer, and harder).
    A plan from a state off the commanded line returns the vehicle to the line
    of flight it was planned on; the return to the commanded line
    (:func:`~ccm_opt.sim.guidance.paths.return_path`) comes after the last threat, flown only
    when its path keeps every known sphere (else the vehicle flies on straight, a detection
    distance at a time, and checks again).

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario, simulate
    >>> field = Scenario([0, 0, 0], [30, 0, 0], obstacles=[Obstacle([400, 10, 0]),
    ...                  Obstacle([900, -15, 0])], r_sphere=50.0, detection_distance=150.0)
    >>> traj = simulate(field)
    >>> traj.status, [m.kind for m in traj.maneuvers]
    ('ok', ['avoid', 'avoid'])
    """

    clock = True
    watches = True
    command = clocked_turn_command

    def __init__(
        self,
        scenario,
        maneuver: str = "curvature",
        dynamics=None,
        transition: str = "heading",
        return_radius: float | None = None,
    ) -> None:
        if maneuver not in MANEUVERS:
            raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
        if transition not in TRANSITIONS:
            raise InvalidParameterError(
                "transition", transition, f"must be one of {list(TRANSITIONS)}"
            )
        if scenario.plane == "3d":
            raise InvalidParameterError(
                "scenario.plane", "3d", "the clutter law flies the horizontal or vertical plane"
            )
        if not isinstance(scenario.r_sphere, float):
            raise InvalidParameterError(
                "scenario.r_sphere", scenario.r_sphere, "must be resolved (resolve_radius)"
            )
        dynamics = scenario.vehicle.dynamics if dynamics is None else dynamics
        if getattr(dynamics, "state_size", None) != 6 or dynamics.command_size != 3:
            raise InvalidParameterError(
                "dynamics", dynamics, "the clutter law commands the point mass (state 6)"
            )
        self.dynamics = dynamics
        self.scenario = scenario
        self.maneuver = maneuver
        self.transition = transition
        rs, dd, speed = scenario.r_sphere, scenario.detection_distance, scenario.speed
        self._k = speed**2 / scenario.vehicle.a_max  # V^2 / a_max (0 without a limit)
        if return_radius is None:
            return_radius = max(scalar_call(r2, dd, rs, 0.0)["r2"], self._k)
        elif not (isinstance(return_radius, int | float) and return_radius > 0):
            raise InvalidParameterError("return_radius", return_radius, "must be > 0")
        self.return_radius = float(return_radius)
        # a closest approach this soon is passing now (an escape ends there): not ahead
        self._ahead = 1e-9 * dd / speed
        self._motion = [_motion_parameters(ob) for ob in scenario.obstacles]
        self._nbreak = max(len(m[2]) for m in self._motion)
        self.signals = intruder_signals(self._nbreak)
        self.tangent, self.side = plane_frame(scenario)
        self.normal = np.cross(self.tangent, self.side)
        self.origin = np.asarray(scenario.start, dtype=float)
        self.region = Region.CRUISE
        self.plan = None
        self.maneuvers: list[ClutterManeuver] = []
        self._detected: dict[int, tuple[float, float]] = {}
        self._predicted: dict[int, np.ndarray] = {}  # the velocity each was last seen at
        self._radius: dict[int, float] = {}
        self._mode = "cruise"  # cruise, avoid, escape, return, hold, straight, rejoined
        self._sub = None  # the single-obstacle law of the current avoid maneuver
        self._group: tuple[int, ...] = ()
        self._laws: list[RegionLaw] = []  # own laws (escape, return, hold)
        self._params: list[np.ndarray] = []  # their signal parameters (absolute positions)
        self._time = 0.0
        self._trouble: list[tuple[str, str]] = []
        self._sub_reviews: list = []
        self._log: list[tuple[float, np.ndarray]] = [(0.0, np.zeros(3))]  # cruise from t = 0

    # ----------------------------------------------------------------- the seam
    def initial_state(self) -> np.ndarray:
        """The vehicle's state in the commanded flight at the start."""
        return self.dynamics.initial_state(self.scenario.start, self.scenario.velocity)

    def law(self) -> RegionLaw:
        """The law of the current region (the single-obstacle law's while avoiding)."""
        if self._mode == "avoid":
            return self._sub.law()
        if self._laws:
            return self._laws[0]
        return RegionLaw(int(self.region), (0.0, 0.0, 0.0), math.inf, None, -1, 0.0, math.inf, "")

    def command_parameters(self) -> np.ndarray:
        """Turn-rate vector of the current region."""
        return np.asarray(self.law().turn_rate, dtype=float)

    def signal_parameters(self, origin=None) -> np.ndarray:
        """The parameters of :func:`~ccm_opt.sim.guidance.intruder.intruder_signals`.

        ``[c0, u0, dd, path origin, n, ell, breakpoints]``, positions relative to ``origin``:
        the single-obstacle law's while avoiding (a static law's with ``u0 = 0`` and no
        breakpoints), else those of the current region's own law.
        """
        base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        if self._mode == "avoid":
            q = np.asarray(self._sub.signal_parameters(base), dtype=float)
            if not self._sub.clock:  # the static law's layout: at rest, no waypoints
                p = PLANAR_PARAMETERS.unpack(q)
                at_rest = (p["obstacle_center"], np.zeros(3), p["detection_distance"])
                q = intruder_vector(*at_rest, p["path_origin"], p["avoid_direction"], p["ell"], [])
        elif self._params:
            q = self._params[0].copy()
            p = intruder_parameters(self._nbreak).unpack(q)  # views of q
            p["center_at_zero"] -= base
            p["path_origin"] -= base
        else:
            q = np.zeros(intruder_parameters(0).size)
        pad = intruder_parameters(self._nbreak).size - len(q)  # waypoints that change nothing
        return np.concatenate([q, np.zeros(pad)]) if pad else q

    def detects(self, state) -> bool:
        """Whether the perfect sensor sees an obstacle from ``state`` at ``t = 0`` (within dd,
        closing, popped up). The replay asks its sensor instead: this law ``watches``."""
        pos, vel = np.asarray(state[0:3], dtype=float), np.asarray(state[3:6], dtype=float)
        obs = [ob for ob in self.scenario.obstacles if not ob.pop_up_time]
        rel = np.array([ob.position(0.0) for ob in obs]).reshape(-1, 3) - pos
        w = vel - np.array([ob.velocity(0.0) for ob in obs]).reshape(-1, 3)
        dd = self.scenario.detection_distance
        return bool(np.any(PerfectSensor().detects(None, rel, w, vel, dd)))

    def watched(self) -> list[int]:
        """The obstacles not detected yet (the replay asks the sensor for these only)."""
        return [k for k in range(len(self.scenario.obstacles)) if k not in self._detected]

    def sense(self, time: float, state, seen) -> tuple[Event, np.ndarray]:
        """The sensor reported the obstacles ``seen`` at ``(time, state)``: decide again.

        Parameters
        ----------
        time : float
            Time of the detection [s].
        state : array_like (6,)
            The vehicle's state there.
        seen : sequence of int
            The newly detected obstacles (indices into ``scenario.obstacles``).

        Returns
        -------
        event : Event
            The detection (and the maneuver it starts, if any).
        state : ndarray
            The state after it (a sharp turn's jump applied).
        """
        state = np.array(state, dtype=float)
        pos = state[0:3]
        for k in seen:
            ob = self.scenario.obstacles[k]
            self._detected[k] = (float(time), float(np.linalg.norm(ob.position(time) - pos)))
            self._predicted[k] = ob.velocity(float(time))
        names = "+".join(str(k) for k in sorted(seen))
        return self._reconsider(time, state, seen, f"obstacle {names} detected")

    def _reconsider(self, time, state, which, label, quiet=False):
        """Decide again at ``(time, state)`` about the known obstacles ``which``.

        Out of a maneuver, decide as at a detection; in one, re-plan only when the rest of
        the maneuver enters their spheres, or when one of them is a threat of the line it
        rejoins. ``quiet`` (a look again, not a detection): None instead of an event when
        nothing changes (no threat among ``which`` out of a maneuver, or the maneuver kept).
        """
        if self._mode != "avoid":
            if quiet:
                threats = {k for _, k in self._threats(time, state[0:3], state[3:6])}
                if not threats.intersection(which):
                    return None
            return self._decide(time, state, label)
        pieces = _plan_pieces(self._sub, self._sub.plan, self.maneuver, time)
        conflict = self._margins(pieces, which)[0] is not None
        # a threat of the line the maneuver rejoins is nearer, and harder, when it ends
        plan = self._sub.plan
        t_end, end = pieces[-1].t1, pieces[-1].end
        later = {
            k for _, k in self._threats(t_end, end, plan.tangent * np.linalg.norm(state[3:6]))
        }
        ahead = any(k in later for k in which) and bool(
            self._threats(time, state[0:3], state[3:6])
        )
        if not conflict and not ahead:  # the rest of the maneuver keeps them
            if quiet:
                return None
            region = int(self.region)
            return Event(float(time), f"{label} (maneuver kept)", region, region), state
        others = [k for k in self._detected if k not in self._group]
        keep = self._margins(pieces, others)[1]
        return self._decide(time, state, f"{label}: re-planned", keep=keep)

    def _changing(self) -> list[int]:
        """The known obstacles whose straight prediction can change: those on a track or
        under a user's motion model (a constant velocity never changes)."""
        obstacles = self.scenario.obstacles
        return [
            k
            for k in self._detected
            if is_moving(obstacles[k]) and not isinstance(obstacles[k].motion, ConstantVelocity)
        ]

    def next_revision(self, time: float, t_end: float) -> float:
        """The next time after ``time``, at most ``t_end``, the law looks again at the known
        obstacles whose prediction can change (:meth:`revise`): a track's next waypoint
        time, every :data:`~ccm_opt.sim.obstacles.REVISION_PERIOD` for a user's motion model
        (:func:`~ccm_opt.sim.obstacles.next_prediction_change`)."""
        obstacles = self.scenario.obstacles
        return min(
            [t_end]
            + [next_prediction_change(obstacles[k].motion, time, t_end) for k in self._changing()]
        )

    def revise(self, time: float, state):
        """Look again at the known obstacles, within dd, whose velocity has changed.

        Only those whose velocity differs from the one last seen (:func:`_same_velocity`)
        are looked at. Returns None when nothing changes (none of them is a threat of the
        straight flight, or the maneuver in force keeps their spheres), else the re-plan's
        event and the state after it (:meth:`sense`'s rules, the obstacles' detections kept
        as they were).
        """
        state = np.array(state, dtype=float)
        dd = self.scenario.detection_distance
        obstacles = self.scenario.obstacles
        seen = self._predicted
        which = [
            k
            for k in self._changing()
            if np.linalg.norm(obstacles[k].position(time) - state[0:3]) <= dd
            and not _same_velocity(obstacles[k].velocity(time), seen[k])
        ]
        if not which:
            return None
        for k in which:
            self._predicted[k] = obstacles[k].velocity(float(time))
        names = "+".join(str(k) for k in sorted(which))
        return self._reconsider(
            time, state, which, f"prediction of obstacle {names} changed", quiet=True
        )

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """End the current region at ``(time, state)`` (its signal crossed zero)."""
        state = np.array(state, dtype=float)
        self._time = float(time)
        if self._mode == "avoid":
            event, state = self._sub.switch(time, state)
            self.region = Region(int(self._sub.region))
            if self._sub.region != Region.REJOINED:
                self._record(time, self._sub.law().turn_rate)
                return event, state
            done = f"maneuver {len(self.maneuvers) - 1} ended ({event.name})"
            after, state = self._decide(time, state, done)
            return Event(
                float(time),
                done,
                event.region_from,
                after.region_to,
                event.heading_jump + after.heading_jump,
            ), state
        law = self._laws.pop(0)
        self._params.pop(0)
        if self._laws:
            nxt = self._laws[0].region
            self._record(time, self._laws[0].turn_rate)
            return Event(float(time), law.end_event, int(law.region), int(nxt)), state
        return self._decide(time, state, law.end_event)

    def flown(self, states, regions) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and the commanded turn-rate vector of each sample (from the log)."""
        states = np.asarray(states, dtype=float)
        velocity = states[:, 3:6].copy()
        times = states[:, -1]  # the clock, after the vehicle's states
        log = self._log
        starts = np.array([t0 for t0, _ in log])
        omegas = np.array([om for _, om in log])
        idx = np.searchsorted(starts, times, side="right") - 1
        # a switch is sampled twice, end of one law then start of the next: the first of the
        # pair belongs to the law that ends there
        twin = np.flatnonzero(np.diff(times) == 0.0)
        twin = twin[(idx[twin] > 0) & (starts[np.maximum(idx[twin], 0)] == times[twin])]
        idx[twin] -= 1
        return velocity, omegas[np.clip(idx, 0, len(log) - 1)]

    def status(self, t_final: float, failed: bool) -> list[tuple[str, str]]:
        """Infeasible avoidance, and a flight that ended before the maneuvers did."""
        found = list(self._trouble)
        if self._mode not in ("cruise", "rejoined", "straight") and not failed:
            found.append(
                (
                    "Simulation_Incomplete",
                    f"t_final={t_final:g} s came before the maneuvers "
                    f"ended (in a {self._mode} maneuver, region {int(self.region)})",
                )
            )
        return found

    def review(self, trajectory) -> list[tuple[str, str]]:
        """What the single-obstacle laws report (``Cannot_Keep_Sphere`` of an intruder)."""
        found = []
        for sub in self._sub_reviews:
            found.extend(sub.review(trajectory))
        return found

    # ----------------------------------------------------------------- results
    def encounters(self) -> tuple[ObstacleEncounter, ...]:
        """One :class:`ObstacleEncounter` per obstacle of the field."""
        out = []
        for k in range(len(self.scenario.obstacles)):
            t_det, r_det = self._detected.get(k, (math.nan, math.nan))
            by = tuple(m.index for m in self.maneuvers if k in m.threats)
            out.append(
                ObstacleEncounter(
                    k,
                    k in self._detected,
                    t_det,
                    r_det,
                    by,
                    self._radius.get(k, self.scenario.r_sphere),
                )
            )
        return tuple(out)

    # ----------------------------------------------------------------- decisions
    def _record(self, time, omega) -> None:
        """The commanded turn-rate vector from ``time`` on (the log :meth:`flown` reads)."""
        if self._log and self._log[-1][0] == float(time):
            self._log.pop()  # decided again at the same instant: the last decision holds
        self._log.append((float(time), np.asarray(omega, dtype=float)))

    def _threats(self, time, pos, vel, exclude=()) -> list[tuple[float, int]]:
        """Known obstacles the straight flight enters the sphere of: ``(t_close, k)``."""
        rs = self.scenario.r_sphere
        found = []
        for k in self._detected:
            if k in exclude:
                continue
            ob = self.scenario.obstacles[k]
            rel = ob.position(time) - pos
            cone = scalar_call(collision_cone, rel, vel - ob.velocity(time), rs)
            miss, t_close = float(cone["miss_distance"]), float(cone["time_to_closest"])
            if t_close > self._ahead and miss < rs * (1.0 - TANGENT_TOL):
                found.append((t_close, k))
        return sorted(found)

    def _margins(self, pieces, which) -> tuple[int | None, float]:
        """The first obstacle in ``which`` whose sphere a planned path enters (or None), and
        the least clearance of the path from their spheres [m] (inf for none).

        Exact for a static obstacle (the distance from its centre to each arc and leg); for a
        moving one, on samples of the path against its centre at the same times.
        """
        rs, first, least = self.scenario.r_sphere, None, math.inf
        for k in which:
            ob = self.scenario.obstacles[k]
            if is_moving(ob):
                dist = math.inf
                for piece in pieces:
                    times, pts = piece.sample(_SAMPLES)
                    gaps = np.linalg.norm(pts - ob.position(times), axis=1)
                    dist = min(dist, float(np.min(gaps)))
            else:
                center = ob.position(0.0)
                dist = min((piece.distance(center) for piece in pieces), default=math.inf)
            gap = dist - rs
            least = min(least, gap)
            if first is None and gap < -_CLEAR_TOL * rs:
                first = k
        return first, least

    def _decide(self, time, state, reason, keep=-math.inf) -> tuple[Event, np.ndarray]:
        """From ``(time, state)``: avoid the first threat, or return to the line, or fly on
        (``keep``: the margin of the maneuver in progress, which a re-plan must beat)."""
        region0 = int(self.region)
        pos, vel = state[0:3], state[3:6]
        threats = self._threats(time, pos, vel)
        if threats:
            return self._avoid(time, state, [k for _, k in threats], reason, region0, keep)
        self._sub = None
        offset, heading, n = self._line_offset(pos, vel)
        speed = float(np.linalg.norm(vel))
        on_line = offset <= _ON_LINE_TOL * self.scenario.detection_distance
        if on_line and abs(heading) <= _ON_LINE_TOL:
            self._mode = "rejoined" if self.maneuvers else "cruise"
            self.region = Region.REJOINED if self.maneuvers else Region.CRUISE
            self._laws, self._params = [], []
            self._record(time, np.zeros(3))
            return Event(float(time), reason, region0, int(self.region)), state
        pieces, _ = return_path(offset, heading, self.return_radius)
        path = _return_pieces(
            pos, self.tangent, n, heading, pieces, self.return_radius, time, speed
        )
        blocker = self._margins(path, list(self._detected))[0]
        if blocker is not None:  # fly on straight, a detection distance, and look again
            self._mode, self.region = "straight", Region.CRUISE
            self._hold(time, pos, blocker)
            return Event(
                float(time), f"{reason}; return blocked by obstacle {blocker}", region0, 0
            ), state
        self._start_return(time, pieces, heading, n, speed)
        return Event(float(time), f"{reason}; return to the commanded line", region0, 3), state

    def _line_offset(self, pos, vel):
        """Offset from the commanded line (>= 0), heading from it, and the side measured."""
        y = float((pos - self.origin) @ self.side)
        psi = math.atan2(float(vel @ self.side), float(vel @ self.tangent))
        sign = 1.0 if y > 0 or (y == 0 and psi >= 0) else -1.0
        return abs(y), sign * psi, sign * self.side

    def _hold(self, time, pos, blocker, passing=False) -> None:
        """Straight flight until the distance to ``blocker`` grows by a detection distance,
        or (``passing``) until the closest approach to it is passed (its range rate rises
        through 0), when the law decides again."""
        ob = self.scenario.obstacles[blocker]
        dist = float(np.linalg.norm(ob.position(time) - pos))
        c0, u0, breaks = self._motion[blocker]
        q = intruder_vector(
            c0, u0, dist + self.scenario.detection_distance, self.origin, np.zeros(3), 0.0, breaks
        )
        signal, name = ("range_rate", "passed") if passing else ("detection", "clear of")
        law = RegionLaw(
            0,
            (0.0, 0.0, 0.0),
            math.inf,
            signal,
            +1,
            0.0,
            self.scenario.detection_distance / self.scenario.speed,
            f"{name} obstacle {blocker}",
        )
        self._laws, self._params = [law], [q]
        self._record(time, np.zeros(3))

    def _start_return(self, time, pieces, heading, n, speed) -> None:
        """The regions of the return (:func:`~ccm_opt.sim.guidance.paths.return_path`), each
        ended by a signal."""
        t, rho = self.tangent, self.return_radius
        b = np.cross(t, n)  # a positive turn about b takes t towards n
        laws, params = [], []
        psi = heading
        for k, (sign, end, length) in enumerate(pieces):
            if sign == 0:
                ell = rho * (1.0 - math.cos(end))
                law = RegionLaw(
                    3,
                    (0.0, 0.0, 0.0),
                    math.inf,
                    "path_offset",
                    -1,
                    ell,
                    length / speed,
                    "return: turn back",
                )
                nn = n
            else:
                nn = _rotate_in_plane(n, -t, end)  # v . nn = V sin(psi - end)
                omega = tuple(float(x) + 0.0 for x in sign * (speed / rho) * b)
                last = k == len(pieces) - 1
                name = "commanded line regained" if last else "return: heading reached"
                law = RegionLaw(3, omega, rho, "heading_offset", sign, 0.0, length / speed, name)
                ell = 0.0
                psi = end
            q = intruder_vector(
                np.zeros(3),
                np.zeros(3),
                self.scenario.detection_distance,
                self.origin,
                nn,
                ell,
                np.zeros((self._nbreak, 4)),
            )
            laws.append(law)
            params.append(q)
        del psi
        self._laws, self._params = laws, params
        self._mode, self.region = "return", Region.REGION3
        self.maneuvers.append(
            ClutterManeuver(
                len(self.maneuvers),
                "return",
                float(time),
                (),
                np.full(3, np.nan),
                math.nan,
                math.nan,
                None,
                True,
                False,
                math.nan,
                "return",
            )
        )
        self._record(time, laws[0].turn_rate)

    def _group_of(self, time, first) -> tuple[int, ...]:
        """``first`` and the known static obstacles whose spheres overlap its group's."""
        ob = self.scenario.obstacles[first]
        if is_moving(ob):
            return (first,)
        static = [k for k in self._detected if not is_moving(self.scenario.obstacles[k])]
        centers = np.array([self.scenario.obstacles[k].position(time) for k in static])
        for group in overlap_clusters(centers, self.scenario.r_sphere):
            members = tuple(sorted(static[j] for j in group))
            if first in members:
                return members
        return (first,)  # pragma: no cover - first is static and known

    def _candidates(self, time, state, first, reason):
        """The plans against the threat ``first``: with its group, then (when the group's
        sphere holds the vehicle or the group's plan is infeasible) alone.

        Yields ``(sub, entry, switched, group, margin, others)``: the single-obstacle law
        switched into its maneuver (None when no radius is feasible), its
        :class:`ClutterManeuver`, the event and state of that switch, the obstacles avoided,
        and the margins of :meth:`_margin_of` [m]: the planned path keeps every other known
        sphere (static ones at rest, moving ones where they will be) when ``others >=
        -_CLEAR_TOL r_sphere``.
        """
        group = self._group_of(time, first)
        tried, merge = set(), True
        alone_moving = is_moving(self.scenario.obstacles[first])
        while group not in tried:
            tried.add(group)
            target = self._target(time, group)
            hits, margins = [], []
            for flip in (False, True):  # the law's own side, then (at rest) the other
                if flip and (alone_moving or not margins or margins[0] >= 0):
                    break
                sub, entry, switched = self._sub_law(time, state, group, target, reason, flip)
                if sub is None:
                    yield sub, entry, switched, group, -math.inf, -math.inf
                    break
                hit, margin, others = self._margin_of(time, state, sub, entry, group, target)
                yield sub, entry, switched, group, margin, others
                hits.append(hit)
                margins.append(margin)
                if not sub.plan.needed:
                    break
            if not hits:  # no radius is feasible for the group: the threat alone
                if len(group) > 1:
                    group, merge = (first,), False
                continue
            hit = hits[0]
            mergeable = (
                merge
                and hit is not None
                and not is_moving(self.scenario.obstacles[hit])
                and not alone_moving
                and len(group) < _MAX_GROUP
            )
            if mergeable:  # a static sphere the plan enters joins the group
                group = tuple(sorted({*group, hit, *self._group_of(time, hit)}))
            elif len(group) > 1 and max(margins) < 0:
                group, merge = (first,), False

    def _short(self, time, group, margin) -> None:
        """Report a maneuver flown although it cannot keep every known sphere."""
        names = "+".join(str(k) for k in group)
        self._trouble.append(
            (
                "Clutter_Infeasible",
                f"at t={time:.6g} s no maneuver keeps every known sphere: "
                f"the one flown around obstacle {names} is planned {-margin:.6g} m inside one",
            )
        )

    def _margin_of(self, time, state, sub, entry, group, target):
        """The first other known obstacle a candidate's path enters (or None), its margin (the
        least clearance from every other known sphere and, for a re-sized radius or a path
        flown on straight, what it gives up on the group's own sphere) and the first of these
        alone [m]."""
        own = entry.radius - target[1]  # a re-sized radius gives up the difference
        if sub.plan.needed:
            path = _plan_pieces(sub, sub.plan, self.maneuver, time)
        else:  # the straight flight on, to well past the closest approach
            pos, vel = state[0:3], state[3:6]
            span = 2 * self.scenario.detection_distance / float(np.linalg.norm(vel))
            path = [_Piece(time, time + span, pos, pos + span * vel)]
            own = sub.plan.miss_distance - target[1]
        hit, margin = self._margins(path, [k for k in self._detected if k not in group])
        return hit, min(margin, own), margin

    def _avoid(self, time, state, threats, reason, region0, keep=-math.inf):
        """Avoid the first of ``threats`` (sorted by closest approach) from ``(time, state)``;
        if its maneuver enters another known sphere, the first whose maneuver keeps every
        known sphere; failing that, the feasible one that enters them least (the current
        maneuver goes on instead when its own ``keep`` margin is larger); failing that, escape
        the first."""
        chosen = best = None
        keeps = -_CLEAR_TOL * self.scenario.r_sphere
        for k in threats:
            for candidate in self._candidates(time, state, k, reason):
                sub, margin = candidate[0], candidate[4]
                if sub is not None and (best is None or margin > best[4]):
                    best = candidate
                if sub is not None and margin >= keeps:
                    chosen = candidate
                    break
            if chosen is not None:
                break
        current = keep > -math.inf  # a maneuver in progress, with that margin
        if current and chosen is None and (best is None or best[4] < keep):  # it is better
            region = int(self.region)
            if keep < -_CLEAR_TOL * self.scenario.r_sphere:
                self._short(time, self._group, keep)
            return Event(
                float(time), f"{reason}: maneuver kept (no re-plan keeps more)", region, region
            ), state
        if chosen is None and best is not None and best[5] < -_CLEAR_TOL * self.scenario.r_sphere:
            self._short(time, best[3], best[5])
        chosen = chosen or best
        if chosen is None:  # no radius is feasible: turn away from the first threat at a_max
            _, entry, _, group, _, _ = next(self._candidates(time, state, threats[0], reason))
            return self._escape(time, state, group, entry, reason, region0)
        sub, entry, switched, group, _, _ = chosen
        event, new_state = switched
        self._laws, self._params = [], []
        if not sub.plan.needed:  # flown on past it, then decided again (back to the line)
            self._sub, self._mode, self.region = None, "straight", Region.CRUISE
            self._hold(time, state[0:3], threats[0], passing=True)
            return Event(float(time), f"{reason} (path tangent: flown on)", region0, 0), state
        self._sub, self._group = sub, group
        self._sub_reviews.append(sub)
        self._mode = "avoid"
        self.region = Region(int(sub.region))
        self.plan = self.plan or sub.plan
        entry = dataclasses.replace(entry, plan=sub.plan, index=len(self.maneuvers))
        self.maneuvers.append(entry)
        # each member keeps the sphere that the flown one contains around it: r_sphere, less
        # what a late detection took off the enclosing sphere
        own = entry.radius - (self._target(time, group)[1] - self.scenario.r_sphere)
        for k in group:
            self._radius[k] = min(self._radius.get(k, math.inf), own)
        self._record(time, sub.law().turn_rate)
        names = "+".join(str(k) for k in group)
        what = "enclosing sphere of obstacles" if len(group) > 1 else "obstacle"
        text = f"{reason}; avoid {what} {names}"
        if entry.resized:
            text += f" (radius re-sized to {entry.radius:.6g} m)"
        return Event(float(time), text, region0, int(self.region), event.heading_jump), new_state

    def _target(self, time, group) -> tuple[np.ndarray, float, float]:
        """Centre, sphere radius and physical core radius of the group at ``time``."""
        obs = [self.scenario.obstacles[k] for k in group]
        rs = self.scenario.r_sphere
        if len(obs) == 1:
            return np.asarray(obs[0].position(time), dtype=float), rs, obs[0].radius
        centers = np.array([ob.position(time) for ob in obs])
        center, rho = enclosing_sphere(centers, 0.0)
        return np.asarray(center, dtype=float), rho + rs, rho + max(ob.radius for ob in obs)

    def _sub_law(self, time, state, group, target, reason, flip=False):
        """The single-obstacle law planned from ``state`` against ``target``, switched into
        its region 1 (``flip``: turned to the other side than the law's own, for a static
        target); or ``(None, entry, None)`` when no radius is feasible at this range."""
        center, radius, core = target
        pos, vel = state[0:3], state[3:6]
        speed = float(np.linalg.norm(vel))
        dist = float(np.linalg.norm(center - pos))
        k = self._k
        r_max = dist**2 / (k + math.sqrt(k * k + dist * dist)) if math.isfinite(k) else 0.0
        resized = False
        first = self.scenario.obstacles[group[0]]
        moving = is_moving(first)
        needed = math.nan
        feasible = radius < dist and (k == 0.0 or radius <= r_max * (1 + 1e-12))
        limited = math.isfinite(self.scenario.vehicle.a_max)
        if not feasible and not moving and limited and dist > core * (1 + 1e-9):
            sol = optimize_radius(
                speed,
                max(dist, 1e-9),
                core,
                self.scenario.vehicle.a_max,
                objective=self.scenario.objective,
            )
            if sol.feasible and sol.r_sphere < dist:
                radius, resized, feasible = float(sol.r_sphere), True, True
        if not feasible and not moving:
            # without a limit any range beyond the sphere would do; with one, Eq. 6.10's
            low = max(core, k)
            needed = math.sqrt(low * low + 2.0 * k * low) if limited else radius
        entry = ClutterManeuver(
            0,
            "avoid" if feasible or moving else "escape",
            float(time),
            tuple(group),
            center,
            float(radius),
            dist,
            None,
            bool(feasible),
            resized,
            needed,
            reason,
        )
        if not feasible and not moving:
            return None, entry, None
        if moving and dist <= radius:  # inside the moving sphere already: no three arcs
            entry = dataclasses.replace(entry, kind="escape", feasible=False, needed_range=radius)
            return None, entry, None
        obstacle = _planning_copy(first) if len(group) == 1 else Obstacle(tuple(center))
        dd = max(self.scenario.detection_distance, dist * (1 + 1e-9))
        sub_scenario = self.scenario._planning(pos, vel, radius, dd, obstacle)
        if moving:
            sub = IntruderGuidance(sub_scenario, self.maneuver, self.dynamics, self.transition)
            switched = sub.switch(time, state)
            plan = sub.plan
            a_max = self.scenario.vehicle.a_max
            if plan.needed and (not plan.feasible or np.max(plan.a_lat) > a_max * (1 + 1e-9)):
                # no maneuver within a_max keeps the moving sphere: turn away at a_max
                needed = plan.sufficient_detection_distance
                entry = dataclasses.replace(
                    entry, kind="escape", feasible=False, needed_range=float(needed)
                )
                return None, entry, None
            return sub, entry, switched
        if limited and self.maneuver == "curvature":
            # Eq. 6.10 above holds on the path; off it the arcs are tighter (Eq. 4.8 with the
            # offset h): the largest radius whose arcs keep a_max, found on the plan's geometry
            sub, entry = self._off_path(sub_scenario, time, state, flip, entry, core)
            if sub is None:
                return None, entry, None
        else:
            sub = self._sided(sub_scenario, state, flip)
        return sub, entry, sub.switch(time, state)

    def _sided(self, scenario, state, flip) -> _SidedGuidance:
        """The planar law for ``scenario``, turned to the other side when ``flip``."""
        sub = _SidedGuidance(scenario, self.maneuver, self.dynamics, self.transition)
        if flip:
            pos, vel = state[0:3], state[3:6]
            t_dir = vel / float(np.linalg.norm(vel))
            side = self.side - t_dir * float(self.side @ t_dir)
            lateral = float((np.asarray(scenario.obstacle.center) - pos) @ side)
            sub.turn = math.copysign(1.0, lateral) if lateral else -1.0
        return sub

    def _off_path(self, scenario, time, state, flip, entry, core):
        """The planar law at ``scenario``'s radius, or at the largest smaller one (down to the
        physical core, and ``V**2 / a_max`` for region 2) whose three arcs keep ``a_max``
        (Eq. 4.8 off the path, by bisection on the radius); ``(None, entry)`` when none does."""
        a_max = self.scenario.vehicle.a_max
        probe = self._sided(scenario, state, flip)
        plan = probe._decide(state[0:3], state[3:6], float(time))
        if not plan.needed or float(np.max(plan.a_lat)) <= a_max * (1 + 1e-9):
            return probe, entry
        speed, h, p = float(np.linalg.norm(state[3:6])), plan.offset, plan.out_of_plane

        def keeps(r) -> bool:
            if r * r <= p * p or r >= plan.dd_effective:
                return False
            m = scalar_call(
                three_arc_maneuver, speed, plan.dd_effective, math.sqrt(r * r - p * p), h
            )
            return float(np.max(m["a_lat"])) <= a_max * (1 + 1e-9)

        lo, hi = max(core, self._k, abs(h), abs(p)) * (1 + 1e-9), float(scenario.r_sphere)
        if not keeps(lo):
            low = max(core, self._k)
            needed = math.sqrt(low * low + 2.0 * self._k * low)
            return None, dataclasses.replace(
                entry, kind="escape", feasible=False, needed_range=max(needed, entry.range)
            )
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if keeps(mid) else (lo, mid)
            if hi - lo <= 1e-9 * hi:
                break
        scenario = scenario.replace(r_sphere=lo)
        entry = dataclasses.replace(entry, radius=lo, resized=True)
        return self._sided(scenario, state, flip), entry

    def _escape(self, time, state, group, entry, reason, region0):
        """Turn at ``a_max`` away from the threat until the range rate to it rises through 0."""
        first = group[0] if len(group) == 1 else self._threats(time, state[0:3], state[3:6])
        first = (
            first
            if isinstance(first, int)
            else next((k for _, k in first if k in group), group[0])
        )  # the member closing first
        center = np.asarray(self.scenario.obstacles[first].position(time), dtype=float)
        pos, vel = state[0:3], state[3:6]
        speed = float(np.linalg.norm(vel))
        t_dir = vel / speed
        side = self.side - t_dir * float(self.side @ t_dir)
        side /= np.linalg.norm(side)
        lateral = float((center - pos) @ side)
        n = -math.copysign(1.0, lateral) if lateral != 0.0 else 1.0
        b = np.cross(t_dir, n * side)
        a_max = self.scenario.vehicle.a_max
        # at a_max; a vehicle without a limit turns on a circle of half the range
        rate = a_max / speed if math.isfinite(a_max) else 2.0 * speed / max(entry.range, 1e-9)
        omega = tuple(float(x) + 0.0 for x in rate * b)
        c0, u0, breaks = self._motion[first]  # its range rate ends the escape
        pad = np.zeros((self._nbreak - len(breaks), 4))
        q = intruder_vector(
            c0,
            u0,
            self.scenario.detection_distance,
            self.origin,
            np.zeros(3),
            0.0,
            np.vstack([np.reshape(breaks, (-1, 4)), pad]),
        )
        law = RegionLaw(
            1,
            omega,
            speed / rate if rate else math.inf,
            "range_rate",
            +1,
            0.0,
            math.pi / max(rate, 1e-9),
            "threat passed (escape ended)",
        )
        self._laws, self._params = [law], [q]
        self._mode, self.region = "escape", Region.REGION1
        self._sub = None
        self.maneuvers.append(dataclasses.replace(entry, index=len(self.maneuvers), kind="escape"))
        names = "+".join(str(k) for k in group)
        text = (
            f"obstacle {names} detected at {entry.range:.6g} m: no "
            f"avoidance radius is feasible within a_max there (a detection range of "
            f"{entry.needed_range:.6g} m was needed, {entry.needed_range - entry.range:.6g} m "
            f"more); turned at a_max away from it"
        )
        if ("Avoidance_Infeasible", text) not in self._trouble:
            self._trouble.append(("Avoidance_Infeasible", text))
        self._record(time, omega)
        return Event(
            float(time), f"{reason}; escape from obstacle {names} at a_max", region0, 1
        ), state


__test__ = doctests(globals())
