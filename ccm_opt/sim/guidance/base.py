"""The interface every guidance law implements, and what the laws share (Secs. 4.2, 5.1).

A guidance law is a state machine over regions (:class:`Region`): in each region it commands
the vehicle (a CasADi expression of the state and the region's parameters) and names the
signal (a CasADi state function) whose zero crossing ends the region; at the crossing the
simulator calls :meth:`Guidance.switch` with the time and the state there, and the law moves
on. :func:`ccm_opt.sim.replay.simulate` drives any :class:`Guidance` this way, without knowing
which law it has.

Adding a law
------------
Subclass :class:`GuidanceBase` and write the required members of :class:`Guidance`:
``dynamics`` (the :class:`~ccm_opt.sim.vehicles.VehicleDynamics` commanded), ``command`` and
``signals`` (two :class:`~ccm_opt.SymbolicFunction` of ``(state, parameters)``, the second with
one named output per switching signal), ``region``, ``plan``, and ``initial_state``, ``law``,
``command_parameters``, ``signal_parameters``, ``detects``, ``switch``, ``flown``, ``status``
and ``review``. :class:`GuidanceBase` gives the rest of the contract its defaults; override
the ones the law needs (among them the class methods ``switch_many`` and ``sense_many``,
which the lockstep engine calls for all the cases of one class that switch together: a law
whose decisions are cheaper together overrides them, each result what its own ``switch``
returns). Pass the law to ``simulate(scenario, guidance=...)``. The tests fly a
minimal law that never turns, and refuse one that lacks a member of the contract.

A law that reads the time (to follow a moving obstacle, say) sets ``clock = True``: the
replay then integrates the time as one more state, appended to the vehicle's, so that
``command`` and ``signals`` take a state of ``dynamics.state_size + 1`` entries whose last is
the time [s] (absolute, from the start of the replay), and so do the samples given to
``flown`` (to recompute a command that depends on the time); what else the law is given or
returns (``initial_state``, ``detects``, asked at t = 0, and ``switch``, given the time) is
the vehicle's state alone. The tests fly a minimal law with a clock.

A law that leaves every detection to the sensor (several obstacles, seen at any time) sets
``watches = True`` and implements ``watched()`` (the indices into ``scenario.obstacles`` it
still waits for) and ``sense(time, state, seen)`` (the newly detected ones; returns the event
and the state after it, like ``switch``). The replay then asks the sensor about the watched
obstacles in every region, not only in cruise (the perfect sensor: within ``dd`` and
closing; a :class:`~ccm_opt.sim.sensors.Sensor` at its updates), ends the region at the first
detection and calls ``sense``; the law's own signals still end regions through ``switch``. Such
a law may also keep ``maneuvers`` and give ``encounters()``, which the replay records on the
:class:`~ccm_opt.sim.trajectory.Trajectory`
(:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance` is the one). A law whose
obstacle's prediction can change stops the flight at ``next_revision(time, t_end)`` and
re-plans in ``revise(time, state)``; one that needs a longer flight than the scenario's default
says so in ``horizon()``.

Transition rules (Sec. 5.1)
---------------------------
How region 3 ends is the law's *transition rule*, one of :data:`TRANSITIONS`: the commanded
heading (and elevation) regained (``"heading"``, the default of both laws), or the vehicle a
detection distance away from the obstacle again (``"distance"``, Sec. 5.1's first rule). A law
offering both keeps the rule in a ``transition`` attribute, ends region 3 by
:func:`distance_transition` and settles the vehicle there with :func:`settle_velocity`; the
replay records the attribute on its result.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..._casadi import SymbolicFunction, columns_call, scalar_call
from ...models.geometry import arc_centers, cone_angles, effective_detection_distance
from ...models.kinematics import angle_between
from ..vehicles import VehicleDynamics

__all__ = [
    "DETECTION_RTOL",
    "TANGENT_TOL",
    "TRANSITIONS",
    "Event",
    "Guidance",
    "GuidanceBase",
    "ManeuverPlan",
    "ParameterLayout",
    "Region",
    "RegionLaw",
    "arc_centers_ned",
    "arc_centers_rows",
    "closest_approach_time",
    "collision_course",
    "detection_time",
    "distance_transition",
    "region_laws",
    "settle_velocity",
    "straight_law",
    "within_detection",
]


class Region(enum.IntEnum):
    """Regions of the maneuver (Fig. 10): 0 cruise, 1-3 the three parts, 4 rejoined."""

    CRUISE = 0
    REGION1 = 1
    REGION2 = 2
    REGION3 = 3
    REJOINED = 4


TRANSITIONS = ("heading", "distance")
"""Transition rules, how region 3 ends (Sec. 5.1): ``"heading"``, when the commanded heading
(and elevation) is regained, the rule the thesis keeps for 3D; ``"distance"``, when the vehicle
is a detection distance away from the obstacle again, its first rule ("settling the vehicle on
the trajectory when the vehicle is a detection distance away from the obstacle"), at which the
vehicle takes the commanded direction where it is (:func:`settle_velocity`)."""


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
    lead : float, default 0
        Time by which the region ends early [s]: when the signal's value that far ahead,
        ``g + lead g'``, crosses 0 (a law that anticipates a lagging vehicle; 0: on the
        signal itself).
    """

    region: int
    turn_rate: tuple[float, float, float]
    radius: float
    signal: str | None
    direction: int
    ell: float
    predicted_duration: float
    end_event: str
    lead: float = 0.0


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
        Distance to the obstacle center at detection [m] (dd, or less when the start is
        already inside it).
    tangent, avoid_direction, normal : ndarray (3,)
        Commanded direction ``t``, avoidance direction ``n`` and plane normal ``b = t x n``.
    along, offset, out_of_plane : float
        Obstacle position relative to the detection point: along ``t``, against ``n`` (the
        off-path offset h of NOTES), along ``b`` [m].
    miss_distance : float
        Distance of the commanded path from the center [m].
    r_effective, dd_effective : float
        Avoidance-circle radius and detection distance in the plane of the maneuver [m].
    r2, chi1, delta, ell, alpha : float
        Geometry (Eqs. 4.8, 4.17-4.19; alpha of Eq. 4.1, NaN for the curvature maneuver, and
        ``r2, chi1, delta`` NaN for the sharp turn). ``ell`` is the threshold of region 2.
    radius, duration, a_lat : ndarray (3,)
        Radius [m], closed-form duration [s] and lateral acceleration [m/s^2] of each region.
    centers : ndarray (3, 3)
        Centers of the three arcs (rows; the middle one is the obstacle's projection) [m].
    laws : tuple of RegionLaw
        Laws of regions 1, 2, 3 (empty when no maneuver is needed).
    obstacle_velocity : ndarray (3,)
        Velocity of the obstacle at detection [m/s] (zero for a static obstacle); the fields
        below are those of a plan against a moving obstacle
        (:func:`~ccm_opt.sim.guidance.intruder.plan_intruder`), NaN for a static one, whose
        plan is the thesis's geometry around the obstacle itself.
    planning_radius : float
        Radius R' of the virtual static obstacle the three arcs are flown around [m]
        (``r_effective`` is its cut by the plane of the maneuver, as for ``r_sphere``).
    passage_time : float
        Time of passage t_p [s]: the middle of region 2, where the planned path is abeam of
        the virtual obstacle.
    passage_point : ndarray (3,)
        The virtual obstacle's centre, the obstacle's predicted position at passage
        ``c_p = c(t_p)`` [m] (its position at detection for a static obstacle).
    predicted_distance : float
        Least distance from the planned path to the predicted (moving) centre, from
        detection on [m] (a lower bound, see ``plan_intruder``).
    feasible : bool
        Whether the plan keeps ``r_sphere`` clear of the moving obstacle within ``a_max``
        (True for a static obstacle: the thesis's geometry keeps it exactly).
    sufficient_detection_distance : float
        When not feasible: the least detection distance at which the same planner finds a
        feasible plan [m] (inf when none up to its search bound); NaN otherwise.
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
    obstacle_velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    planning_radius: float = math.nan
    passage_time: float = math.nan
    passage_point: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))
    predicted_distance: float = math.nan
    feasible: bool = True
    sufficient_detection_distance: float = math.nan


@runtime_checkable
class Guidance(Protocol):
    """A guidance law as the replay drives it: the whole contract, every member declared.

    The replay (:func:`~ccm_opt.sim.replay.simulate`) reads these members and nothing else;
    it never asks which law it holds. The members from ``clock`` on have defaults in
    :class:`GuidanceBase`, which the laws subclass.

    Attributes
    ----------
    dynamics : VehicleDynamics
        The vehicle model the law commands.
    command : SymbolicFunction
        ``(state, parameters) -> command``: the input of ``dynamics`` in the current region,
        the parameters being :meth:`command_parameters`.
    signals : SymbolicFunction
        ``(state, parameters) -> one output per switching signal`` (read by name, as
        :attr:`RegionLaw.signal` names them), the parameters being :meth:`signal_parameters`.
    region : int
        The current region.
    plan : ManeuverPlan or None
        The maneuver decided at detection (None before).
    clock : bool
        Whether ``command`` and ``signals`` read the time: the replay then integrates it as
        a last state (module notes).
    watches : bool
        Whether the law leaves every detection to the sensor, in every region (several
        obstacles): the replay asks the sensor about :meth:`watched` and calls :meth:`sense`.
    transition : str
        How region 3 ends, one of :data:`TRANSITIONS` (recorded on the trajectory).
    lead : float
        The time by which the law anticipates its vehicle [s] (0: none).
    maneuvers : tuple
        The maneuvers the law decided, recorded on the trajectory (``()`` for a law that
        flies one plan, :attr:`plan`).
    """

    dynamics: VehicleDynamics
    command: SymbolicFunction
    signals: SymbolicFunction
    region: int
    plan: ManeuverPlan | None
    clock: bool
    watches: bool
    transition: str
    lead: float
    maneuvers: tuple

    def initial_state(self) -> np.ndarray:
        """The vehicle's state at ``t = 0``."""

    def law(self) -> RegionLaw:
        """What the current region commands and which signal ends it."""

    def command_parameters(self) -> np.ndarray:
        """The parameters of :attr:`command` in the current region."""

    def signal_parameters(self, origin=None) -> np.ndarray:
        """The parameters of :attr:`signals`, positions taken relative to ``origin``."""

    def detects(self, state) -> bool:
        """Whether the obstacle is detected at ``state`` (before any switch)."""

    def switch(self, time: float, state) -> tuple[Event, np.ndarray]:
        """End the current region at ``(time, state)``; the event and the state after it."""

    def flown(self, states: np.ndarray, regions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """NED velocity and turn-rate vector ``omega`` (``a = omega x v``) of samples (N, 3)."""

    def status(self, t_final: float, failed: bool) -> list[tuple[str, str]]:
        """What kept the maneuver from completing by ``t_final``: ``(code, detail)`` pairs.

        Codes are those of :data:`~ccm_opt.sim.trajectory.STATUSES` (empty when it did).
        """

    def review(self, trajectory) -> list[tuple[str, str]]:
        """What the flown trajectory shows that the law did not mean: ``(code, detail)``.

        The trajectory itself judges the clearance, the collision and the rejoin from the
        samples; a law adds what only it knows (empty when nothing).
        """

    @classmethod
    def switch_many(cls, laws, times, states) -> list[tuple[Event, np.ndarray]]:
        """:meth:`switch` of several laws of this class at once, in order (the lockstep
        engine's call for the cases that switch together)."""

    @classmethod
    def sense_many(cls, laws, times, states, seen) -> list[tuple[Event, np.ndarray]]:
        """:meth:`sense` of several laws of this class at once, in order."""

    def use_sensor(self, sensor) -> None:
        """Told once, before the flight, which sensor detects for the law."""

    def watched(self) -> list[int]:
        """The indices into ``scenario.obstacles`` the law still waits to detect."""

    def sense(self, time: float, state, seen) -> tuple[Event, np.ndarray]:
        """The sensor detected the obstacles ``seen`` at ``(time, state)``: the event and the
        state after it."""

    def encounters(self) -> tuple:
        """What the law knows of each obstacle after the flight (recorded on the trajectory)."""

    def next_revision(self, time: float, t_end: float) -> float:
        """The next time after ``time``, at most ``t_end``, the law looks at its obstacles
        again (:meth:`revise`)."""

    def revise(self, time: float, state) -> tuple[Event, np.ndarray] | None:
        """Look at the obstacles again at ``(time, state)``: a re-plan's event and state, or
        None when nothing changes."""

    def horizon(self) -> float:
        """How long the law needs to fly its maneuver [s] (the replay flies at least that
        long when ``t_final`` is not given; 0 when the scenario's default suffices)."""


class GuidanceBase:
    """The defaults of :class:`Guidance`'s optional members, shared by every law.

    A law that subclasses it writes the required members (``dynamics``, ``command``,
    ``signals``, ``region``, ``plan``, :meth:`~Guidance.initial_state`,
    :meth:`~Guidance.law`, :meth:`~Guidance.command_parameters`,
    :meth:`~Guidance.signal_parameters`, :meth:`~Guidance.detects`,
    :meth:`~Guidance.switch`, :meth:`~Guidance.flown`, :meth:`~Guidance.status`,
    :meth:`~Guidance.review`) and overrides the defaults that differ: a law without a clock,
    that detects its one obstacle by its own signal in cruise (the perfect sensor's test,
    or a sensor's in the replay), records no maneuvers of its own, never looks again and
    needs no longer than the scenario's default flight.

    Attributes
    ----------
    clock : bool
        False.
    watches : bool
        False.
    transition : str
        ``"heading"``.
    lead : float
        0.0.
    maneuvers : tuple
        ``()``.

    Examples
    --------
    >>> from ccm_opt.sim.guidance import GuidanceBase, ReactiveGuidance
    >>> from ccm_opt.studies.thesis import scenario
    >>> law = ReactiveGuidance(scenario(1))
    >>> isinstance(law, GuidanceBase), law.watches, law.next_revision(0.0, 20.0)
    (True, False, 20.0)
    """

    clock: bool = False
    watches: bool = False
    transition: str = "heading"
    lead: float = 0.0
    maneuvers: tuple = ()

    @classmethod
    def switch_many(cls, laws, times, states) -> list[tuple[Event, np.ndarray]]:
        """Each law's :meth:`~Guidance.switch`, one after the other.

        A law whose decisions are cheaper together (the planar law plans every detection
        among them in one call) overrides it; each result must be what the law's own
        ``switch`` returns, so that a case is flown alike alone or in any batch.

        Parameters
        ----------
        laws : sequence of Guidance
            Laws of this class.
        times : sequence of float
            Each law's time of the switch [s].
        states : sequence of array_like
            Each law's state there.

        Returns
        -------
        list of (Event, ndarray)
        """
        return [law.switch(t, x) for law, t, x in zip(laws, times, states, strict=True)]

    @classmethod
    def sense_many(cls, laws, times, states, seen) -> list[tuple[Event, np.ndarray]]:
        """Each law's :meth:`~Guidance.sense` of the obstacles ``seen``: their
        :meth:`switch_many` when the law's sensing is its own switch (this class's
        :meth:`sense`), else one after the other."""
        if cls.sense is GuidanceBase.sense:
            return cls.switch_many(laws, times, states)
        return [law.sense(t, x, seen) for law, t, x in zip(laws, times, states, strict=True)]

    def use_sensor(self, sensor) -> None:
        """Nothing: the law plans alike whichever sensor detects."""

    def watched(self) -> list[int]:
        """``[]``: a law that does not watch leaves nothing to the sensor beyond cruise."""
        return []

    def sense(self, time: float, state, seen) -> tuple[Event, np.ndarray]:
        """A detection by the sensor is the law's own detection: :meth:`~Guidance.switch`."""
        return self.switch(time, state)

    def encounters(self) -> tuple:
        """``()``: the trajectory measures the one obstacle itself."""
        return ()

    def next_revision(self, time: float, t_end: float) -> float:
        """``t_end``: the law never looks again."""
        return t_end

    def revise(self, time: float, state) -> tuple[Event, np.ndarray] | None:
        """None: nothing changes."""
        return None

    def horizon(self) -> float:
        """0.0: the scenario's default flight suffices."""
        return 0.0


class ParameterLayout:
    """Named parts of a flat parameter vector, from one declaration.

    No code reads a law's parameters by index: the law packs them by name (numpy) and its
    symbolic functions unpack them by name (CasADi or numpy).

    Parameters
    ----------
    *parts : (str, int)
        Each part's name and length, in the vector's order; a part of length 1 is a scalar.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import ParameterLayout
    >>> layout = ParameterLayout(("center", 3), ("detection_distance", 1))
    >>> q = layout.pack(center=[100.0, 0.0, 0.0], detection_distance=75.0)
    >>> q.tolist(), layout.size, float(layout.unpack(q)["detection_distance"])
    ([100.0, 0.0, 0.0, 75.0], 4, 75.0)
    >>> layout.extend(("lead", 1)).names
    ('center', 'detection_distance', 'lead')
    """

    def __init__(self, *parts: tuple[str, int]) -> None:
        self.parts = tuple((str(name), int(length)) for name, length in parts)
        self.names = tuple(name for name, _ in self.parts)
        edges = np.cumsum([0] + [length for _, length in self.parts])
        self._slices = {
            name: (int(lo), int(hi))
            for (name, _), lo, hi in zip(self.parts, edges[:-1], edges[1:], strict=True)
        }
        self.size = int(edges[-1])
        self._name_set = frozenset(self.names)

    def extend(self, *parts: tuple[str, int]) -> ParameterLayout:
        """This layout with ``parts`` appended."""
        return ParameterLayout(*self.parts, *parts)

    def pack(self, **values) -> np.ndarray:
        """The vector of ``values`` by name, in the layout's order (every part given).

        Raises
        ------
        KeyError
            For a part missing or not in the layout (a law's own mistake, not a user's).
        ValueError
            For a part of another length than the layout's.
        """
        if values.keys() != self._name_set:
            odd = sorted(set(values) ^ self._name_set)
            raise KeyError(f"parts {odd} do not fit the layout {self.names}")
        out = np.empty(self.size)  # filled in place: a law packs at every region it begins
        for name, (lo, hi) in self._slices.items():
            value = values[name]
            if hi - lo > 1:
                value = np.asarray(value, dtype=float)
                if value.size != hi - lo:
                    raise ValueError(f"part {name!r} has {value.size} values, not {hi - lo}")
                value = value.reshape(-1)
            out[lo:hi] = value
        return out

    def unpack(self, q) -> dict:
        """The parts of a vector ``q`` (CasADi or numpy) by name: slices, scalars for the
        parts of length 1."""
        return {
            name: q[lo] if hi - lo == 1 else q[lo:hi] for name, (lo, hi) in self._slices.items()
        }


TANGENT_TOL = 1e-7
"""Relative tolerance of the collision-cone test: a straight flight whose miss distance is
within ``TANGENT_TOL * r_sphere`` below ``r_sphere`` is tangent to the avoidance zone, not on a
collision course (see :func:`collision_course`)."""


def collision_course(position, velocity, center, r_sphere) -> tuple[bool, float, float]:
    """The collision-cone test of the straight flight from a state (Sec. 4.2, Fig. 7).

    Parameters
    ----------
    position, velocity : array_like (3,)
        The vehicle's position [m] and velocity [m/s].
    center : array_like (3,)
        The obstacle's centre [m].
    r_sphere : float
        The avoidance-zone radius [m].

    Returns
    -------
    needed : bool
        Whether the straight flight enters the zone ahead: closing (``t > 0``) with a miss
        distance below ``r_sphere (1 - TANGENT_TOL)``.
    miss_distance, time_to_closest : float
        Of :data:`~ccm_opt.models.geometry.cone_angles` [m, s].

    Notes
    -----
    Tangency is a decided case. A path that misses the center by ``r_sphere (1 - eps)``
    enters the zone by ``eps r_sphere``; the three-arc maneuver that would avoid it turns by
    ``chi1 ~ 2 eps r_sphere / sqrt(dd**2 - r_sphere**2)``, and its region 2 shrinks to an arc
    whose distance from the path changes by about ``r_sphere chi1**2``: for ``eps`` near
    rounding (1e-16) the geometry is decided by rounding and the replay could stall or orbit,
    and well below 1e-6 the switches of regions 2 and 3 are below what the integrator
    resolves. For ``eps <= TANGENT_TOL`` (1e-7) the vehicle flies straight instead: it grazes
    the zone by at most 1e-7 ``r_sphere``, a tenth of the tolerance below which the metrics
    count the zone as kept (``TrajectoryMetrics.sphere_crossed``, 1e-6 ``r_sphere``).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import collision_course
    >>> collision_course([0, 0, 0], [30, 0, 0], [300, 40, 0], 50.0)
    (True, 40.0, 10.0)
    """
    cone = scalar_call(cone_angles, position, velocity, center, r_sphere)
    miss, t_close = cone["miss_distance"], cone["time_to_closest"]
    return bool(_on_collision(miss, t_close, r_sphere)), miss, t_close


def _on_collision(miss, t_close, r_sphere):
    """The cone test's decision from its miss distance and time to closest approach (floats
    or arrays): closing, and missing by less than ``r_sphere (1 - TANGENT_TOL)``."""
    return (t_close > 0) & (miss < r_sphere * (1.0 - TANGENT_TOL))


def arc_centers_ned(point, tangent, avoid_direction, dd, r_sphere, offset) -> np.ndarray:
    """Centres of the three arcs in NED: :data:`~ccm_opt.models.geometry.arc_centers`, placed.

    Parameters
    ----------
    point : array_like (3,)
        The detection point [m], origin of the maneuver frame.
    tangent, avoid_direction : array_like (3,)
        The frame's axes: commanded direction ``t`` and avoidance direction ``n``.
    dd, r_sphere, offset : float
        Detection distance, avoidance radius and off-path offset in the plane [m].

    Returns
    -------
    ndarray (3, 3)
        One centre per row (the middle one is the obstacle's projection) [m].

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import arc_centers_ned
    >>> arc_centers_ned([0, 0, 0], [1, 0, 0], [0, 1, 0], 75.0, 50.0, 0.0)[1].tolist()
    [75.0, 0.0, 0.0]
    """
    return arc_centers_rows(
        np.asarray(point, dtype=float)[None],
        np.asarray(tangent, dtype=float)[None],
        np.asarray(avoid_direction, dtype=float)[None],
        [dd],
        [r_sphere],
        [offset],
    )[0]


def arc_centers_rows(points, tangents, avoid_directions, dd, r_sphere, offset) -> np.ndarray:
    """:func:`arc_centers_ned` of many maneuvers at once, one per row.

    Parameters
    ----------
    points, tangents, avoid_directions : ndarray (N, 3)
        Each maneuver's detection point and frame axes ``t`` and ``n``.
    dd, r_sphere, offset : array_like (N,)
        Each maneuver's detection distance, avoidance radius and off-path offset [m].

    Returns
    -------
    ndarray (N, 3, 3)
        Each maneuver's three centres, one per row [m].

    Notes
    -----
    Each centre is ``point + w_t t + w_n n`` of its maneuver-frame coordinates ``(w_t, w_n)``
    (:data:`~ccm_opt.models.geometry.arc_centers`, a serial map evaluating each row as one
    call does), the products and sums taken in that order for every row alike.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.sim.guidance.base import arc_centers_rows
    >>> axes = np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])
    >>> arc_centers_rows(np.zeros((1, 3)), *axes, [75.0], [50.0], [0.0])[0, 1].tolist()
    [75.0, 0.0, 0.0]
    """
    k = len(points)
    if not k:
        return np.empty((0, 3, 3))
    names = ("center1", "center2", "center3")
    arcs = columns_call(arc_centers, k, names, dd, r_sphere, offset)
    w = np.stack([arcs[name] for name in names], axis=1)  # (N, 3 centres, 2) maneuver frame
    return (
        points[:, None, :]
        + w[:, :, 0, None] * tangents[:, None, :]
        + (w[:, :, 1, None] * avoid_directions[:, None, :])
    )


def region_laws(normal, signed_rates, radii, durations, signals, names) -> tuple[RegionLaw, ...]:
    """The laws of regions 1-3: a turn about the plane normal, ended by a named signal.

    Parameters
    ----------
    normal : array_like (3,)
        Unit normal ``b`` of the plane of the maneuver.
    signed_rates : sequence of 3 float
        Turn rate of each region about ``b`` [rad/s] (``V / radius``, signed; 0 straight).
    radii, durations : sequence of 3 float
        Radius [m] (inf straight) and predicted duration [s] of each region.
    signals : sequence of 3 (str, int, float)
        The signal that ends each region, its crossing direction and its threshold.
    names : sequence of 3 str
        The events that end the regions.

    Returns
    -------
    tuple of 3 RegionLaw

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import region_laws
    >>> laws = region_laws([0, 0, 1], [0.96, -0.6, 0.96], [31.25, 50.0, 31.25], [1, 2, 1],
    ...                    [("range_rate", 1, 0.0)] * 3, ["a", "b", "c"])
    >>> laws[1].turn_rate, laws[1].region
    ((0.0, 0.0, -0.6), 2)
    """
    b = np.asarray(normal, dtype=float)
    return tuple(
        RegionLaw(
            region=k + 1,
            turn_rate=tuple(float(x) + 0.0 for x in signed_rates[k] * b),
            radius=float(radii[k]),
            signal=signals[k][0],
            direction=signals[k][1],
            ell=float(signals[k][2]),
            predicted_duration=float(durations[k]),
            end_event=names[k],
        )
        for k in range(3)
    )


def straight_law(region, plan, cruise_guess) -> RegionLaw:
    """The law of straight flight: cruise waiting for detection, or flying on after it.

    Parameters
    ----------
    region : int
        The region (cruise before detection, or rejoined).
    plan : ManeuverPlan or None
        The plan (None while waiting for detection).
    cruise_guess : float
        The predicted time to detection [s], which only sizes the integration horizon.

    Returns
    -------
    RegionLaw
        No turn; the ``detection`` signal while waiting, no signal after the rejoin.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import Region, straight_law
    >>> law = straight_law(Region.CRUISE, None, 2.5)
    >>> law.signal, law.turn_rate, law.predicted_duration
    ('detection', (0.0, 0.0, 0.0), 2.5)
    """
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


def distance_transition(law: RegionLaw) -> RegionLaw:
    """Region 3's law under Sec. 5.1's first transition rule: ended a detection distance away.

    Parameters
    ----------
    law : RegionLaw
        The law of region 3 under the heading rule (its turn and predicted duration are kept).

    Returns
    -------
    RegionLaw
        The same turn, ended when the ``detection`` signal, ``|R - R_obstacle|`` minus the
        threshold the law passes in its ``detection_distance`` slot, rises through 0 (the
        vehicle leaving the obstacle), with the event ``"settled at the detection distance"``.

    Notes
    -----
    Sec. 5.1: "The transition is handled by settling the vehicle on the trajectory when the
    vehicle is a detection distance away from the obstacle." The laws pass as the threshold
    the distance at which they detected, ``plan.detection_distance``: ``dd``, or less when the
    flight starts inside ``dd`` ("a detection distance away ... again").

    For the three-arc maneuver the rule ends region 3 exactly where the heading rule does.
    The circle of region 3 (radius ``R2``) is externally tangent to the avoidance circle, so
    its center lies at ``D = R_sphere + R2`` from the obstacle; a point of it at the angle
    ``theta`` from the tangent point (seen from the center) is at
    ``|P - O|**2 = D**2 + R2**2 - 2 D R2 cos(theta)`` from the obstacle, which rises
    monotonically on ``[0, pi]``. Region 3 turns through ``chi1``, ``cos(chi1) = R2 / D``
    (Eqs. 4.17-4.18), where ``|P - O|**2 = D**2 - R2**2 = dd**2`` (Eq. 4.8): the distance first
    reaches ``dd`` at the rejoin point, on the commanded line with the commanded heading, at
    ``2 dd`` along the path from detection and ``2 chi1 (R2 + R_sphere) / V`` after it. The
    maneuver is symmetric about the normal to the path through the obstacle, so an obstacle
    off the path (offset ``h``) or off the plane (the geometric 3D form) and the sharp turn's
    mirrored tangent leave at the distance of detection too. That is why the thesis says the
    rule "works on a 2D motion"; in its coupled 3D equations (Eqs. 5.1-5.5) the vehicle is not
    on the line there, and the thesis switches to the heading rule.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import distance_transition, region_laws
    >>> laws = region_laws([0, 0, 1], [0.96, -0.6, 0.96], [31.25, 50.0, 31.25], [1, 2, 1],
    ...                    [("heading_offset", 1, 0.0)] * 3, ["a", "b", "c"])
    >>> law = distance_transition(laws[2])
    >>> law.signal, law.direction, law.turn_rate, law.end_event
    ('detection', 1, (0.0, 0.0, 0.96), 'settled at the detection distance')
    """
    return dataclasses.replace(
        law,
        signal="detection",
        direction=+1,
        ell=0.0,
        end_event="settled at the detection distance",
    )


def settle_velocity(velocity, tangent, avoid_direction) -> tuple[np.ndarray, float]:
    """The velocity after settling on the commanded trajectory, and the turn it takes (Sec. 5.1).

    Parameters
    ----------
    velocity : array_like (3,)
        The velocity where the vehicle settles [m/s].
    tangent : array_like (3,)
        Unit commanded direction ``t``.
    avoid_direction : array_like (3,)
        Unit direction ``n`` of the avoidance turn (signs the jump).

    Returns
    -------
    velocity : ndarray (3,)
        ``|v| t``: the commanded direction at the speed flown.
    jump : float
        The angle between ``v`` and ``t`` [rad], positive when the velocity turns towards
        ``n`` (as :attr:`Event.heading_jump`): ``-sign(v . n) atan2(|v x t|, v . t)``.

    Notes
    -----
    Reading of Sec. 5.1's "settling the vehicle on the trajectory": the turn stops and the
    velocity takes the commanded direction, the turn angles of Eqs. 4.9-4.14 (or the heading
    and elevation of Eq. 5.4) set back to the commanded ones; the position, the integral of
    the velocity, is where the vehicle is. The thesis rotates only the velocity (Eqs. 4.10,
    4.12, 5.5) and nowhere moves a position, and it identifies "in the commanded trajectory"
    with "the heading and elevation angles are the same as in the commanded trajectory".
    Where the vehicle is off the commanded line when it settles, it flies on parallel to it
    (the replay's status says ``Not_Rejoined``).

    Examples
    --------
    >>> import math
    >>> from ccm_opt.sim.guidance.base import settle_velocity
    >>> v, jump = settle_velocity([30 * math.cos(0.1), 30 * math.sin(0.1), 0], [1, 0, 0],
    ...                           [0, 1, 0])
    >>> v.round(12).tolist(), round(jump, 12)
    ([30.0, 0.0, 0.0], -0.1)
    """
    v = np.asarray(velocity, dtype=float)
    t = np.asarray(tangent, dtype=float)
    angle = scalar_call(angle_between, v, t)["angle"]
    jump = -math.copysign(angle, float(v @ np.asarray(avoid_direction, dtype=float)))
    return float(np.linalg.norm(v)) * t, jump + 0.0


DETECTION_RTOL = 1e-12
"""Relative rounding within which a distance equal to dd counts as within it."""


def within_detection(distance: float, dd: float) -> bool:
    """Whether a distance is within the detection distance, a start on it included.

    Parameters
    ----------
    distance, dd : float
        The distance to the obstacle's centre and the detection distance [m].

    Returns
    -------
    bool
        ``distance <= dd (1 + DETECTION_RTOL)``.

    Notes
    -----
    A vehicle that starts on the detection sphere, to rounding, is detected at the start. The
    replay's detection signal, ``|p - c| - dd`` evaluated on positions relative to the
    region's start, is then exactly 0 there and only falls: it never crosses zero, and the
    start's own distance, from absolute positions, can round a unit above ``dd``. Without
    the tolerance such a vehicle flew on without ever detecting (a case found by a
    property test: 5.750000000000001 against dd = 5.75).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.base import within_detection
    >>> within_detection(5.750000000000001, 5.75), within_detection(5.7501, 5.75)
    (True, False)
    """
    return bool(distance <= dd * (1.0 + DETECTION_RTOL))


def detection_time(scenario) -> float:
    """Closed-form time at which the commanded straight flight comes within dd [s].

    Against a moving obstacle, of the straight relative motion: the obstacle's velocity at
    ``t = 0`` held (exact for :class:`~ccm_opt.sim.obstacles.ConstantVelocity`).

    Parameters
    ----------
    scenario : Scenario
        The encounter.

    Returns
    -------
    float
        0 when the start is already within dd and closing; inf when it never comes within.

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.sim.guidance.base import detection_time
    >>> round(detection_time(thesis.scenario(3)), 6)  # 100 m before the obstacle, at 30 m/s
    3.333333
    """
    return _encounter(*_encounter_key(scenario), scenario.detection_distance)[0]


def closest_approach_time(scenario) -> float:
    """Time to the closest point of approach of the commanded straight flight [s].

    Against a moving obstacle, of the straight relative motion, as :func:`detection_time`.

    Parameters
    ----------
    scenario : Scenario
        The encounter.

    Returns
    -------
    float
        Time from the start [s]; negative when the obstacle is already behind
        (:data:`~ccm_opt.models.geometry.cone_angles`).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.sim.guidance.base import closest_approach_time
    >>> round(closest_approach_time(thesis.scenario(3)), 6)  # 200 m at 30 m/s
    6.666667
    """
    return _encounter(*_encounter_key(scenario), scenario.detection_distance)[1]


def _encounter_key(scenario) -> tuple:
    """The straight relative motion from the start: the vehicle's velocity relative to the
    obstacle's at ``t = 0`` (the vehicle's own for an obstacle at rest, to the last bit)."""
    center = tuple(scenario.obstacle.position(0.0))
    relative = tuple(np.subtract(scenario.velocity, scenario.obstacle.velocity(0.0)) + 0.0)
    return (scenario.start, relative, center, scenario.r_sphere)


@functools.lru_cache(maxsize=1024)
def _encounter(start, velocity, center, r_sphere, dd) -> tuple[float, float]:
    _, miss, t_close = collision_course(start, velocity, center, r_sphere)
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0:  # flying along with the obstacle: the separation never changes
        return math.inf, math.inf
    if np.linalg.norm(np.subtract(center, start)) <= dd and t_close > 0:
        return 0.0, t_close
    if t_close > 0 and miss < dd:
        along = scalar_call(effective_detection_distance, dd, miss)["distance"]
        return t_close - along / speed, t_close
    return math.inf, t_close
