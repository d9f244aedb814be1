"""Flights as samples: :class:`FlightPath`, the CCM replay :class:`Trajectory`, the metrics.

A :class:`FlightPath` is any flight as samples of position and velocity, with the region and
the turn-rate vector of each sample and the switches between regions; the optimal avoidance
trajectory (:mod:`ccm_opt.ocp`) is one. A :class:`Trajectory` is what
:func:`ccm_opt.simulate` flew (planar, geometric 3D or the thesis's 3D form, Chs. 4-5): a
flight path with the plan decided at detection, the integrator it ran with and its
closed-form reference. Heading, elevation, lateral acceleration and the figures of merit
(:class:`TrajectoryMetrics`) are derived from the samples, never from a plan, so that a form
that does not fly its plan (the thesis form, Sec. 5.1) is measured as it flew: clearance,
peak acceleration, energy, time to settle, deviation from a plane, rejoin errors.
"""

from __future__ import annotations

import dataclasses
import functools
import html
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pandas as pd

from .._casadi import scalar_call
from ..models.geometry import G0
from ..models.hermite import hermite_interpolant
from ..models.kinematics import angle_between, heading_elevation
from .guidance.base import TANGENT_TOL, Event, ManeuverPlan
from .guidance.planar import plane_frame, planned_path, reference_path
from .obstacles import Static, is_moving
from .scenario import Scenario
from .sensors import SensorModel, _closing

__all__ = [
    "CONTACT_TOL",
    "FORMS",
    "SETTLE_TOL",
    "STATUSES",
    "FlightPath",
    "Trajectory",
    "TrajectoryMetrics",
    "plane_deviation",
]

FORMS = ("geometric", "thesis")
"""Forms of the maneuver: the fixed-axis turn in the avoidance plane, or Eqs. 5.1-5.5."""

STATUSES = {
    "ok": "flown to the end, settled on the commanded line, every check passed",
    "Integrator_Failed": "the integrator stopped with an error; the samples end there",
    "Guidance_Stalled": "the replay stopped making progress (more integrator calls than its "
    "budget); the samples end there",
    "Collision": "the flown path passes within the obstacle's physical radius",
    "Avoidance_Infeasible": "an obstacle detected so late that no avoidance radius is feasible "
    "within a_max at its range: the vehicle turned away at a_max; the range that would have "
    "sufficed is in detail (clutter law)",
    "Cannot_Keep_Sphere": "a moving obstacle that no maneuver the law searched (the intruder "
    "law: three arcs of every planning radius and side within a_max; the cone law: the tracks "
    "its turn reaches) keeps clear of the avoidance sphere: the best one is flown; what it "
    "keeps, and for the intruder law the detection distance that would have sufficed, are "
    "in detail (and in the plan)",
    "Clutter_Infeasible": "in a field, no maneuver the clutter law can fly keeps every known "
    "avoidance sphere: the one planned to enter them least was flown (depth in detail)",
    "Sphere_Violated": "the flown path enters the avoidance sphere by more than CONTACT_TOL",
    "Sphere_Reduced": "an obstacle detected late was avoided on a radius re-sized at its range, "
    "below r_sphere (clutter law; the radius is in detail and in obstacle_metrics())",
    "Cannot_Avoid": "the guidance law gives no turn at this direction of flight",
    "Detection_Missed": "the flight came within dd of the obstacle, closing on it, but the law "
    "never detected it (a discrete guidance loop too slow to sample it); with a sensor, within "
    "its range, closing, but never in its footprint at an update",
    "No_Detection": "the flight never closed on the obstacle within dd (or the sensor's "
    "range) before t_final: it was out of reach, behind, abeam, receding or moving with it",
    "Simulation_Incomplete": "t_final came before the maneuver ended",
    "Not_Rejoined": "the maneuver ended off the commanded line or heading (beyond SETTLE_TOL)",
    "Plane_Left": "the path leaves the plane of the maneuver (thesis form)",
    "A_Max_Exceeded": "the commanded lateral acceleration exceeds the vehicle's a_max",
    "No_Maneuver": "detected, but the collision-cone test finds the path clear (or tangent)",
}
"""The status codes of a flight, in order of precedence: a flight's ``status`` is the first
code whose condition holds, its ``detail`` the text of every condition that holds."""

CONTACT_TOL = 1e-6
"""Relative tolerance of the contact tests, in units of ``r_sphere``: the avoidance sphere
counts as crossed when the closest sample is more than ``CONTACT_TOL * r_sphere`` inside it
(the integrator's error is far below that), the obstacle as hit when the flown path (its
samples joined by straight chords) comes within its radius plus ``CONTACT_TOL * r_sphere``."""

SETTLE_TOL = 1e-6
"""Tolerance of "settled": at the last sample the distance from the commanded line is at most
``SETTLE_TOL * detection_distance`` and the angle between the velocity and the commanded
direction at most ``SETTLE_TOL`` rad."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` of two arrays of 3-vectors (broadcast): the formula of
    :data:`~ccm_opt.models.kinematics.turn_acceleration` (``omega x v``) written out, without
    the per-call overhead of ``numpy.cross`` or of a mapped CasADi function on every sample."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _row_norms(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.norm(a, axis=1)`` of a real (N, 3) array, without its argument handling:
    the very operations it makes (``sqrt(add.reduce(a * a, axis=1))``), so the same bits."""
    return np.sqrt(np.add.reduce(a * a, axis=1))


def _norm(x: np.ndarray) -> float:
    """``float(numpy.linalg.norm(x))`` of a real 1-D array: ``sqrt(x . x)``, the same bits."""
    return math.sqrt(x.dot(x))


def plane_deviation(position, origin, tangent) -> float:
    """Largest distance of points from the plane through a line that fits them best [m].

    Parameters
    ----------
    position : array_like (N, 3)
        NED points [m].
    origin, tangent : array_like (3,)
        A point of the line (the start) and its unit direction (the commanded one).

    Returns
    -------
    float
        ``max |(p - o) . b|`` over the points, ``b`` the unit normal perpendicular to the line
        that minimizes the sum of squares of these distances (the smaller principal axis of
        the offsets from the line): 0 for a planar maneuver that starts on the line.

    Examples
    --------
    >>> from ccm_opt.sim.trajectory import plane_deviation
    >>> plane_deviation([[0, 0, 0], [1, 2, 0], [2, 3, 0], [3, 0, 0.5]], [0, 0, 0], [1, 0, 0])
    0.5
    """
    p = np.atleast_2d(np.asarray(position, dtype=float)) - np.asarray(origin, dtype=float)
    t = np.asarray(tangent, dtype=float)
    t = t / np.linalg.norm(t)
    e1 = _cross(t, np.array([1.0, 0.0, 0.0] if abs(t[0]) < 0.9 else [0.0, 1.0, 0.0]))
    e1 /= np.linalg.norm(e1)
    e2 = _cross(t, e1)
    q = np.stack([p @ e1, p @ e2], axis=1)
    if not np.any(q):
        return 0.0
    _, vecs = np.linalg.eigh(q.T @ q)
    return float(np.max(np.abs(q @ vecs[:, 0])))


class _Checks(NamedTuple):
    """What judging a flight reads of its metrics (fields of :class:`TrajectoryMetrics`); a
    named tuple, made once per flight at a fraction of a dataclass's cost."""

    min_distance: float
    min_distance_time: float
    clearance: float
    sphere_crossed: bool
    collision: bool
    maneuver_complete: bool
    settled: bool
    final_offset: float
    final_heading_error: float


@dataclass(frozen=True)
class TrajectoryMetrics:
    """Figures of merit of a replayed maneuver.

    Attributes
    ----------
    min_distance : float
        Minimum distance to the obstacle center over the samples [m], against the obstacle
        where it is at each sample (``r_sphere`` for a CCM maneuver flown exactly).
    min_distance_time : float
        When it occurs [s].
    peak_a_lat : tuple of 5 float
        Peak ``|a_lat|`` in regions 0 (cruise), 1, 2, 3 and 4 (rejoined) [m/s^2]; NaN for a
        region not flown. Eq. 3.6: ``V**2 / radius`` on each arc.
    peak_a_lat_max : float
        Largest of them [m/s^2].
    energy : float
        ``integral of a_lat**2 dt`` over the flight [m^2/s^3] (Eq. 6.8); the sharp turn's heading
        jumps are impulses and are not in it (see ``Trajectory.events``).
    maneuver_duration : float
        Time from detection to the rejoin [s] (NaN without a complete maneuver).
    path_length : float
        Distance flown during the maneuver [m].
    time_lost : float
        Maneuver duration minus the time the straight flight needs between the same two
        points of the commanded trajectory [s].
    rejoin_offset : float
        Distance from the commanded trajectory at the rejoin [m].
    rejoin_heading_error : float
        Angle between the velocity after the rejoin and the commanded direction [rad].
    clearance : float
        ``min_distance - clearance_radius`` [m] (the avoidance sphere's radius for CCM, the
        obstacle's for the optimal path): negative when the path crosses that sphere.
    sphere_crossed : bool
        Whether it does, by more than :data:`CONTACT_TOL` of ``clearance_radius``
        (integrator tolerance is far below that).
    plane_deviation : float
        Largest distance of the samples from the plane through the commanded line that fits
        them best [m] (:func:`plane_deviation`): 0 for a planar maneuver.
    settled : bool
        Whether the flight ends settled on the commanded line: the maneuver ended (a switch
        into region 4) and at the last sample ``final_offset <= SETTLE_TOL *
        detection_distance`` and ``final_heading_error <= SETTLE_TOL`` (:data:`SETTLE_TOL`).
    maneuver_complete : bool
        Whether the maneuver ended (a switch into region 4), wherever the vehicle then is.
    final_offset : float
        Distance of the last sample from the commanded line [m].
    final_heading_error : float
        Angle between the last velocity and the commanded direction [rad].
    collision : bool
        Whether the flown path, its samples joined by chords (in the motion relative to the
        obstacle), comes within the obstacle's physical radius of its center, plus
        :data:`CONTACT_TOL` of ``r_sphere`` (at most half the gap between the two).
    separation : float
        Least distance from the path to the physical obstacle's surface [m], against the
        obstacle where it is, between samples too (the path interpolated by cubic Hermite
        from the samples' positions and velocities): at most ``min_distance -
        obstacle.radius``, and negative for a pass through it between two samples.
    detection_range : float
        Distance from the vehicle to the obstacle's centre, where it is, at detection [m]:
        ``dd`` with the perfect sensor, where it happens with a
        :class:`~ccm_opt.sim.sensors.Sensor` (NaN without a detection, or for a flight
        without a plan).
    potential_energy_peak : float
        ``G0 max(h - h_line)`` over the flight [m^2/s^2, J/kg]: the most potential energy the
        maneuver holds above the commanded line (``h = -down``; ``h_line`` the line's height
        abeam of the sample); 0 in the horizontal plane.
    kinetic_energy_lost : float
        ``(V_start**2 - min V**2) / 2`` [m^2/s^2, J/kg]: the most kinetic energy given up
        (0 for the constant-speed point mass; a climb's price for
        :class:`~ccm_opt.sim.dynamic_models.GravityPointMass`).
    """

    min_distance: float
    min_distance_time: float
    peak_a_lat: tuple[float, float, float, float, float]
    peak_a_lat_max: float
    energy: float
    maneuver_duration: float
    path_length: float
    time_lost: float
    rejoin_offset: float
    rejoin_heading_error: float
    clearance: float = math.nan
    sphere_crossed: bool = False
    plane_deviation: float = math.nan
    settled: bool = False
    maneuver_complete: bool = False
    final_offset: float = math.nan
    final_heading_error: float = math.nan
    collision: bool = False
    separation: float = math.nan
    detection_range: float = math.nan
    potential_energy_peak: float = 0.0
    kinetic_energy_lost: float = 0.0

    def to_series(self) -> pd.Series:
        """The metrics as a labeled pandas Series (one entry per region for the peaks)."""
        data = {k: v for k, v in self.__dict__.items() if k != "peak_a_lat"}
        for region, value in enumerate(self.peak_a_lat):
            data[f"peak_a_lat_region{region}"] = value
        return pd.Series(data, name="metrics")


@dataclass(frozen=True, eq=False, repr=False)
class FlightPath:
    """A flight as samples, however it was flown, and the figures of merit measured on them.

    The CCM replay (:class:`Trajectory`) and the optimal avoidance trajectory
    (:class:`~ccm_opt.ocp.driver.OptimalAvoidance`) are both flight paths: every method here
    works for both.

    Attributes
    ----------
    scenario : Scenario
        The encounter flown.
    t : ndarray (N,)
        Sample times [s], non-decreasing: a region switch appears twice, as the last sample of
        the region ending and the first of the region starting.
    position, velocity : ndarray (N, 3)
        NED position [m] and velocity [m/s].
    region : ndarray (N,) of int
        0 before the maneuver, 1, 2, 3 its parts, 4 back on the commanded line.
    turn_rate : ndarray (N, 3)
        Turn-rate vector at each sample [rad/s]: the lateral acceleration is ``omega x v``.
        For the ideal point mass the commanded one; for a vehicle whose model gives its
        actual acceleration (``dynamics.acceleration``, a lag or a bank-angle model) the one
        that acceleration makes, so that ``a_lat``, the peaks and the energy are what was
        flown.
    events : tuple of Event
        Time, name and regions of each switch.
    clearance_radius : float
        The radius the clearance is measured against [m]: the avoidance sphere for CCM, the
        physical obstacle for the optimal path.
    a_lat_peak : float
        Largest commanded lateral acceleration [m/s^2].
    exceeds_a_max : bool
        Whether it exceeds the vehicle's ``a_max`` (the maneuver is flown anyway, not clipped).
    status : str
        A short code of :data:`STATUSES`: ``"ok"``, ``"Integrator_Failed"``,
        ``"Guidance_Stalled"``, ``"Collision"``, ``"Cannot_Keep_Sphere"``,
        ``"Sphere_Violated"``, ``"Cannot_Avoid"``,
        ``"Detection_Missed"``, ``"No_Detection"``, ``"Simulation_Incomplete"``,
        ``"Not_Rejoined"``, ``"Plane_Left"``, ``"A_Max_Exceeded"`` or ``"No_Maneuver"`` (the
        first, in this order, whose condition holds).
    detail : str, default ""
        The per-case text of every condition that holds, joined by ``"; "`` (numbers,
        messages); ``""`` when there is nothing to add.
    """

    scenario: Scenario
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    region: np.ndarray
    turn_rate: np.ndarray
    events: tuple[Event, ...]
    clearance_radius: float
    a_lat_peak: float
    exceeds_a_max: bool
    status: str
    detail: str = field(default="", kw_only=True)

    def _summary(self) -> list[tuple[str, str]]:
        """(label, text) lines of the short representation."""
        s, m = self.scenario, self.metrics()
        name = s.name or "scenario"
        span = f"t = {self.t[0]:.6g} .. {self.t[-1]:.6g} s" if len(self.t) else "no samples"
        lines = [
            ("status", self.status + (f" ({self.detail})" if self.detail else "")),
            ("samples", f"{len(self.t)}, {span}, {len(self.events)} events"),
            (
                "scenario",
                f"{name}: {s.plane} plane, V {s.speed:.6g} m/s, dd "
                f"{s.detection_distance:.6g} m, clearance radius {self.clearance_radius:.6g} m",
            ),
            (
                "metrics",
                f"min distance {m.min_distance:.6g} m (clearance {m.clearance:.4g} m), "
                f"peak a_lat {self.a_lat_peak:.4g} m/s^2, settled {m.settled}",
            ),
        ]
        return lines

    def __repr__(self) -> str:
        """A few lines: status, samples, scenario, key metrics (the arrays are not shown)."""
        rows = "".join(f"\n  {label:<9}{text}" for label, text in self._summary())
        return f"<{type(self).__name__}{rows}>"

    def _repr_html_(self) -> str:
        """The short representation as an HTML table, for Jupyter."""
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(label)}</th>"
            f"<td style='text-align:left'>{html.escape(text)}</td></tr>"
            for label, text in self._summary()
        )
        return f"<b>{type(self).__name__}</b><table>{rows}</table>"

    @functools.cached_property
    def _angles(self) -> tuple[np.ndarray, np.ndarray]:
        # Eqs. 3.4-3.5 (heading_elevation), finite at +-90 deg
        heading, elevation = heading_elevation(self.velocity)
        return np.atleast_1d(heading), np.atleast_1d(elevation)

    @property
    def heading(self) -> np.ndarray:
        """Heading chi of the velocity at each sample [rad] (Eq. 3.5)."""
        return self._angles[0]

    @property
    def elevation(self) -> np.ndarray:
        """Elevation gamma at each sample, positive nose-up [rad] (Eq. 3.4, NED sign)."""
        return self._angles[1]

    @functools.cached_property
    def plane_angle(self) -> np.ndarray:
        """Flight direction within the plane of the maneuver, continuous [rad].

        The heading, unwrapped, in the horizontal plane; in the vertical plane the elevation
        measured from the commanded horizontal direction, ``atan2(-w, v_h)``, which keeps
        counting past +-90 deg where :attr:`elevation` (Eq. 3.4) folds back and the heading
        flips by 180 deg. In 3D, ``atan2(v . side, v . t)`` with ``t`` and ``side`` of
        :func:`~ccm_opt.sim.guidance.plane_frame` (the turn angle in the avoidance plane; for the
        thesis form, the part of its turn in that plane).
        """
        if self.scenario.plane == "3d":
            tangent, side = plane_frame(self.scenario)
            return np.unwrap(np.arctan2(self.velocity @ side, self.velocity @ tangent))
        if self.scenario.plane == "horizontal":
            return np.unwrap(self.heading)
        horizontal = np.asarray(self.scenario.velocity[:2], dtype=float)
        horizontal /= np.linalg.norm(horizontal)
        return np.unwrap(np.arctan2(-self.velocity[:, 2], self.velocity[:, :2] @ horizontal))

    @functools.cached_property
    def a_lat(self) -> np.ndarray:
        """Signed lateral acceleration at each sample [m/s^2] (Eq. 3.6).

        Its norm is ``|omega x v|``; it is positive towards the right of the heading
        (horizontal plane), the up side (vertical plane) or the ``side`` of
        :func:`~ccm_opt.sim.guidance.plane_frame` (3D) of the scenario's plane.
        """
        acc = _cross(self.turn_rate, self.velocity)  # Eq. 3.6 (turn_acceleration), per row
        tangent = np.asarray(self.scenario.velocity) / self.scenario.speed
        side = plane_frame(self.scenario)[1]
        toward = _cross(_cross(tangent, side), self.velocity)
        sign = np.where(np.einsum("ij,ij->i", acc, toward) < 0, -1.0, 1.0)
        return sign * np.linalg.norm(acc, axis=1)

    def to_dataframe(self) -> pd.DataFrame:
        """The samples as a DataFrame: t, position, velocity, angles [deg], a_lat, region.

        Returns
        -------
        DataFrame
            One row per sample: ``t, north, east, down, v_north, v_east, v_down,
            heading_deg, elevation_deg, a_lat, region``; with several obstacles, then
            ``distance_0, distance_1, ...``, the distance to each obstacle's centre where it
            is [m] (:attr:`obstacle_distances`).
        """
        extra = {}
        if self.scenario.obstacle is None:
            extra = {f"distance_{k}": d for k, d in enumerate(self.obstacle_distances.T)}
        return pd.DataFrame(
            {
                "t": self.t,
                "north": self.position[:, 0],
                "east": self.position[:, 1],
                "down": self.position[:, 2],
                "v_north": self.velocity[:, 0],
                "v_east": self.velocity[:, 1],
                "v_down": self.velocity[:, 2],
                "heading_deg": np.degrees(self.heading),
                "elevation_deg": np.degrees(self.elevation),
                "a_lat": self.a_lat,
                "region": self.region,
                **extra,
            }
        )

    def events_dataframe(self) -> pd.DataFrame:
        """The region switches as a DataFrame."""
        rows = [e.__dict__ for e in self.events]
        cols = ["time", "name", "region_from", "region_to", "heading_jump"]
        return pd.DataFrame(rows, columns=cols)

    def event_time(self, region_to: int) -> float:
        """Time of the switch into ``region_to`` (NaN when it did not happen)."""
        return next(
            (e.time for e in self.events if e.region_to == region_to != e.region_from), math.nan
        )

    @functools.cached_property
    def obstacle_distance(self) -> np.ndarray:
        """Distance from each sample to the obstacle's centre where it is then [m], (N,).

        With several obstacles, to the nearest one at that sample (the least of the columns of
        :attr:`obstacle_distances`).

        Examples
        --------
        >>> import ccm_opt
        >>> traj = ccm_opt.simulate(ccm_opt.thesis.scenario(1))
        >>> round(float(traj.obstacle_distance.min()), 6)
        50.0
        """
        if self.scenario.obstacle is not None:
            return self._norms[0]
        return self.obstacle_distances.min(axis=1)

    @functools.cached_property
    def _norms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``|p_k - c_k|`` (N, the single obstacle's centre), ``|p_{k+1} - p_k|`` (N - 1) and
        ``|v_k|`` (N): the row norms of the three, stacked, in one reduction (each row's
        sum of squares made as a reduction of its own row makes it)."""
        p, n = self.position, len(self.t)
        parts = [self._offsets] if self.scenario.obstacle is not None else []
        norms = _row_norms(np.concatenate([*parts, p[1:] - p[:-1], self.velocity]))
        if not parts:
            return None, norms[: n - 1], norms[n - 1 :]
        return norms[:n], norms[n : 2 * n - 1], norms[2 * n - 1 :]

    @functools.cached_property
    def _offsets(self) -> np.ndarray:
        """``position - centre`` of the single obstacle at every sample, (N, 3).

        A static obstacle's centre is the same at every sample (``center + 0``, what its
        :meth:`~ccm_opt.sim.obstacles.Obstacle.position` gives), subtracted by broadcasting:
        the same numbers without building the (N, 3) array of centres."""
        ob = self.scenario.obstacle
        if type(ob.motion) is Static:
            return self.position - (np.asarray(ob.center) + 0.0)
        return self.position - self._centers

    @functools.cached_property
    def obstacle_distances(self) -> np.ndarray:
        """Distance from each sample to each obstacle's centre where it is then [m], (N, M).

        Column ``k`` is ``scenario.obstacles[k]``.

        Examples
        --------
        >>> import ccm_opt
        >>> traj = ccm_opt.simulate(ccm_opt.thesis.scenario(1))
        >>> traj.obstacle_distances.shape == (len(traj.t), 1)
        True
        """
        if self.scenario.obstacle is not None:
            return self.obstacle_distance[:, None]
        gap = self.position[:, None, :] - self._all_centers
        return np.sqrt(np.einsum("nmk,nmk->nm", gap, gap))

    @functools.cached_property
    def _all_centers(self) -> np.ndarray:
        """Centres of every obstacle at every sample, (N, M, 3)."""
        out = np.empty((len(self.t), self.scenario.obstacle_count, 3))
        for j, ob in enumerate(self.scenario.obstacles):
            out[:, j] = ob.center if not is_moving(ob) else ob.position(self.t)
        return out

    @functools.cached_property
    def _centers(self) -> np.ndarray:
        """Centre of the obstacle (with several, the nearest) at every sample, (N, 3)."""
        if self.scenario.obstacle is not None:
            return self.scenario.obstacle.position(self.t)
        nearest = np.argmin(self.obstacle_distances, axis=1)
        return self._all_centers[np.arange(len(self.t)), nearest]

    def _last_rejoin(self) -> float:
        """Time of the last switch into region 4 (NaN when none): the end of the maneuvers."""
        times = [e.time for e in self.events if e.region_to == 4 != e.region_from]
        return times[-1] if times else math.nan

    @functools.cached_property
    def _checks(self) -> _Checks:
        """The figures judging a flight reads, without the rest of :meth:`metrics`: the
        closest sample, contact with the obstacle, and the end against the commanded line."""
        dist = self.obstacle_distance
        k = int(dist.argmin())
        clearance = float(dist[k]) - self.clearance_radius
        velocity = np.asarray(self.scenario.velocity)
        tangent = velocity / _norm(velocity)  # the scenario's speed, the same bits
        rel = self.position[-1] - np.asarray(self.scenario.start)
        final_offset = _norm(rel - (rel @ tangent) * tangent)
        v = self.velocity[-1]
        # atan2 of sine and cosine: arccos of the cosine cannot resolve below ~1.5e-8 rad
        final_heading = scalar_call(angle_between, v, tangent)["angle"]
        complete = bool(math.isfinite(self._last_rejoin()))
        dd = self.scenario.detection_distance
        return _Checks(
            min_distance=float(dist[k]),
            min_distance_time=float(self.t[k]),
            clearance=clearance,
            sphere_crossed=bool(clearance < -CONTACT_TOL * self.clearance_radius),
            collision=self._collides(),
            maneuver_complete=complete,
            settled=complete and final_offset <= SETTLE_TOL * dd and final_heading <= SETTLE_TOL,
            final_offset=final_offset,
            final_heading_error=final_heading,
        )

    @functools.cached_property
    def _metrics(self) -> TrajectoryMetrics:
        c = self._checks
        a = np.abs(self.a_lat)
        peaks = tuple(
            float(a[self.region == r].max()) if np.any(self.region == r) else math.nan
            for r in range(5)
        )
        energy = float(np.trapezoid(a**2, self.t)) if len(self.t) > 1 else 0.0
        t_det, t_rej = self.event_time(1), self._last_rejoin()
        nan = math.nan
        duration = length = lost = offset = heading_error = nan
        if math.isfinite(t_det) and math.isfinite(t_rej):
            # the maneuvers up to the last rejoin (a field's flight may start another after it)
            inside = (self.region >= 1) & (self.region <= 3) & (self.t <= t_rej)
            speed = np.linalg.norm(self.velocity[inside], axis=1)
            length = float(np.trapezoid(speed, self.t[inside]))
            duration = t_rej - t_det
            tangent = np.asarray(self.scenario.velocity) / self.scenario.speed
            first, last = np.flatnonzero(inside)[[0, -1]]
            gained = float((self.position[last] - self.position[first]) @ tangent)
            lost = duration - gained / self.scenario.speed
            rel = self.position[last] - np.asarray(self.scenario.start)
            offset = float(np.linalg.norm(rel - (rel @ tangent) * tangent))
            after = np.flatnonzero((self.region == 4) & (self.t >= t_rej))[0]
            v = self.velocity[after]
            heading_error = scalar_call(angle_between, v, tangent)["angle"]
        speed2 = np.einsum("ij,ij->i", self.velocity, self.velocity)
        return TrajectoryMetrics(
            clearance=c.clearance,
            sphere_crossed=c.sphere_crossed,
            plane_deviation=plane_deviation(
                self.position, self.scenario.start, np.asarray(self.scenario.velocity)
            ),
            settled=c.settled,
            maneuver_complete=c.maneuver_complete,
            final_offset=c.final_offset,
            final_heading_error=c.final_heading_error,
            collision=c.collision,
            separation=self._separation(),
            min_distance=c.min_distance,
            min_distance_time=c.min_distance_time,
            peak_a_lat=peaks,
            peak_a_lat_max=float(np.nanmax(peaks)) if np.any(np.isfinite(peaks)) else nan,
            energy=energy,
            maneuver_duration=duration,
            path_length=length,
            time_lost=lost,
            rejoin_offset=offset,
            rejoin_heading_error=heading_error,
            potential_energy_peak=G0 * self._height_above_line(),
            kinetic_energy_lost=0.5 * float(speed2[0] - speed2.min()),
        )

    def _height_above_line(self) -> float:
        """The most height above the commanded line, at the same distance along it [m]."""
        tangent = np.asarray(self.scenario.velocity) / self.scenario.speed
        rel = self.position - np.asarray(self.scenario.start)
        on_line = np.outer(rel @ tangent, tangent)  # the line's point abeam of each sample
        return float(np.max(on_line[:, 2] - rel[:, 2], initial=0.0))

    def _contact_limit(self, radius: float) -> float:
        """The distance from an obstacle's centre within which the path touches it [m].

        Its physical radius plus ``CONTACT_TOL * r_sphere``, the allowance capped at half the
        gap between the avoidance sphere and the obstacle: a gap narrower than the
        allowance (``r_sphere`` 50.0000001 m around an obstacle of 50 m) would otherwise
        judge a flight on the sphere a collision. Where the path keeps the obstacle itself
        (no gap, the optimal path's clearance), the allowance is the plain one.
        """
        r_sphere = self.scenario.r_sphere
        scale = r_sphere if isinstance(r_sphere, float) else self.clearance_radius
        allowance = CONTACT_TOL * scale
        if scale > radius:
            allowance = min(allowance, 0.5 * (scale - radius))
        return radius + allowance

    def _collides(self) -> bool:
        """Whether the path, between samples too, comes within any obstacle's contact limit
        (:meth:`_contact_limit`, :meth:`_passes_within`)."""
        if self.scenario.obstacle is not None:
            ob = self.scenario.obstacle
            limit = self._contact_limit(ob.radius)
            return self._passes_within(ob, None, self.obstacle_distance, limit, self._offsets)
        centers, dist = self._all_centers, self.obstacle_distances
        return any(
            self._passes_within(ob, centers[:, j], dist[:, j], self._contact_limit(ob.radius))
            for j, ob in enumerate(self.scenario.obstacles)
        )

    def _separation(self) -> float:
        """Least distance from the path, between samples too, to any obstacle's surface [m].

        Each obstacle's least distance is refined between samples (:meth:`_least_distance`);
        an obstacle whose least sample lies farther than the longest relative step beyond
        the best refined separation cannot hold the least, and is not refined.
        """
        obstacles = self.scenario.obstacles
        radii = np.array([ob.radius for ob in obstacles])
        dist = self.obstacle_distances
        sampled = dist.min(axis=0) - radii
        if len(self.t) < 2:
            return float(sampled.min())
        if self.scenario.obstacle is not None:
            steps = np.diff(self.position - self._centers, axis=0)
            reach = np.sqrt(np.max(np.einsum("ij,ij->i", steps, steps)))[None]
        else:
            steps = np.diff(self.position[:, None, :] - self._all_centers, axis=0)
            reach = np.sqrt(np.max(np.einsum("nmk,nmk->nm", steps, steps), axis=0))
        best = math.inf
        for k in np.argsort(sampled):
            if sampled[k] - reach[k] >= best:
                continue
            best = min(best, self._least_distance(obstacles[k], dist[:, k])[0] - radii[k])
        return float(best)

    def _between(self, position, steps) -> tuple[np.ndarray, np.ndarray]:
        """The least distance to a moving point on each of the given steps, and where.

        Parameters
        ----------
        position : callable
            The point's position at times of any shape, ``t.shape + (3,)`` [m] (an
            obstacle's :meth:`~ccm_opt.sim.obstacles.Obstacle.position`).
        steps : ndarray of int, shape (K,)
            Steps ``k`` (from sample ``k`` to ``k + 1``) to search, each of positive length.

        Returns
        -------
        least, time : ndarray, shape (K,)
            ``min |p(t) - c(t)|`` on each step [m], and its time [s].

        Notes
        -----
        On the step from ``t_k`` to ``t_{k+1}`` (``h`` its length) the vehicle's position is
        the cubic Hermite interpolant of the samples' positions and velocities,
        ``p(s) = h00 p_k + h10 h v_k + h01 p_{k+1} + h11 h v_{k+1}``, ``s`` in [0, 1]
        (:func:`~ccm_opt.models.hermite.hermite_interpolant`; its error is ``O(h^4)``: an
        arc of radius 50 m sampled every 0.3 m is followed to about 1e-12 m, where its chord
        cuts 2e-4 m inside); the point is where its own model puts it, ``c(t_k + s h)``. Over
        one step the distance has a single minimum in every case the replay meets (the relative
        motion is nearly straight, and the distance of a straight relative motion is
        convex), searched on every step at once by zooming eight times on a grid of 33
        points (to ``32^-8`` of the step, the grid's best point and its two neighbours kept
        each time).
        """
        k = np.asarray(steps, dtype=int)
        t0, h = self.t[k], self.t[k + 1] - self.t[k]
        p0, p1 = self.position[k], self.position[k + 1]
        v0, v1 = self.velocity[k][:, None], self.velocity[k + 1][:, None]
        lo, hi = np.zeros(len(k)), np.ones(len(k))
        rows = np.arange(len(k))
        least, when = np.full(len(k), math.inf), t0.copy()
        for _ in range(8):
            s = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, 33)
            p = hermite_interpolant(
                p0[:, None], v0, p1[:, None], v1, h[:, None, None], s[..., None]
            )
            times = t0[:, None] + s * h[:, None]
            gap = p - np.asarray(position(times), dtype=float)
            d = np.sqrt(np.einsum("kij,kij->ki", gap, gap))
            i = np.argmin(d, axis=1)
            better = d[rows, i] < least
            least = np.where(better, d[rows, i], least)
            when = np.where(better, times[rows, i], when)
            step = (hi - lo) / 32
            lo, hi = np.maximum(lo, s[rows, i] - step), np.minimum(hi, s[rows, i] + step)
        return least, when

    def _least_distance(self, obstacle, distance) -> tuple[float, float]:
        """The least distance to ``obstacle``'s centre between samples too, and its time.

        The least sample ``j`` of ``distance`` (the samples' distances to the obstacle, a
        column of :attr:`obstacle_distances`), refined on the two steps beside it
        (:meth:`_between`): the least sample alone is within ``O(h^2)`` of the least
        distance.
        """
        j = int(np.argmin(distance))
        least, when = float(distance[j]), float(self.t[j])
        steps = [a for a in (j - 1, j) if 0 <= a < len(self.t) - 1 and self.t[a + 1] > self.t[a]]
        if steps:
            d, t = self._between(obstacle.position, np.array(steps))
            i = int(np.argmin(d))
            if d[i] < least:
                least, when = float(d[i]), float(t[i])
        return least, when

    def _passes_within(self, obstacle, center, distance, limit: float, rel=None) -> bool:
        """Whether the path, between samples too, comes within ``limit`` of the obstacle.

        ``center`` and ``distance`` are the obstacle's centre and its distance at each sample
        (or ``rel``, the samples' offsets ``p_k - c_k`` from it, given instead of ``center``).
        A step is searched (:meth:`_between`) only if it can come that close: the chord of
        the relative motion, from ``p_k - c_k`` to ``p_{k+1} - c_{k+1}``, has its exact least
        distance ``|r_0 + s* (r_1 - r_0)|`` at ``s* = clip(-r_0 . (r_1 - r_0) / |r_1 -
        r_0|^2, 0, 1)``, and the Hermite path departs from the vehicle's chord by at most
        ``0.0963 |p_{k+1} - p_k| + (4/27) (|m_k| + |m_{k+1}|)`` (the largest values of
        ``|h01(s) - s|`` and of ``|h10|``, ``|h11|`` on [0, 1]). A chord that starts farther
        than ``limit`` plus its length and that bound cannot come within ``limit`` and is not
        measured at all. So a pass through an obstacle between two samples is found (a fast
        intruder that crosses the path, the relative chord through its centre), and an arc
        that keeps a sphere is not taken for one that cuts it (its chords do).
        """
        if rel is None:
            rel = self.position - center
        if len(rel) < 2:
            return bool(float(_row_norms(rel).min()) < limit)
        # np.diff and np.linalg.norm written as the operations they make (the same bits)
        r0, seg = rel[:-1], rel[1:] - rel[:-1]
        length2 = np.einsum("ij,ij->i", seg, seg)
        reach = np.sqrt(length2)
        t = self.t
        h = t[1:] - t[:-1]
        _, own, speed = self._norms
        bend = 0.0963 * own + (4.0 / 27.0) * h * (speed[:-1] + speed[1:])
        d0 = distance[:-1]
        near = (d0 - reach - bend <= limit + 1e-9 * (d0 + reach)).nonzero()[0]
        if not near.size:
            return False
        r0, seg, length2 = r0[near], seg[near], length2[near]
        with np.errstate(invalid="ignore", divide="ignore"):
            u = -np.einsum("ij,ij->i", r0, seg) / length2
        u = np.clip(np.nan_to_num(u, nan=0.0), 0.0, 1.0)
        gap = r0 + u[:, None] * seg
        chord = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        ends = np.minimum(d0[near], distance[1:][near])
        if float(ends.min()) < limit:
            return True
        steps = near[(chord - bend[near] < limit) & (h[near] > 0)]
        if not steps.size:
            return False
        return bool(float(self._between(obstacle.position, steps)[0].min()) < limit)

    def metrics(self) -> TrajectoryMetrics:
        """Clearance, peaks, energy, time to settle, plane deviation, rejoin errors."""
        return self._metrics

    def plot(self, path=None):
        """The flight and its time histories (:func:`~ccm_opt.plots.replay_figures.plot_replay`).

        A flight through several obstacles (``scenario.obstacle is None``) draws the field
        instead: :func:`~ccm_opt.plots.field_figures.plot_field`.

        Parameters
        ----------
        path : str or Path, optional
            Also save the figure there.

        Returns
        -------
        matplotlib.figure.Figure
        """
        # the plots layer is drawn on request only
        if self.scenario.obstacle is None:
            from ..plots.field_figures import plot_field

            return plot_field(self, path)
        from ..plots.replay_figures import plot_replay

        return plot_replay(self, path)


@dataclass(frozen=True, eq=False, repr=False)
class Trajectory(FlightPath):
    """A CCM replay: the flight's samples, the plan decided at detection and its switches.

    Attributes
    ----------
    scenario, t, position, velocity, region, turn_rate, events, clearance_radius
        As in :class:`FlightPath`; the clearance is measured against ``r_sphere``.
    a_lat_peak, exceeds_a_max, status, detail
        As in :class:`FlightPath`: ``status`` a code of :data:`STATUSES`, judged on the
        samples flown (the clearance, a collision, the rejoin and a detection a discrete
        guidance loop missed, whatever the guidance rate), ``detail`` the text.
    maneuver : str
        ``"curvature"`` or ``"sharp"``.
    plan : ManeuverPlan or None
        The maneuver decided at detection (None without detection).
    radius_source : str
        Why that radius: ``"given"`` or the ``optimize_radius`` call that chose it.
    method : str
        The ``casadi.integrator`` plugin.
    integrator_options : dict
        The options it ran with.
    guidance_rate : float or None
        Rate of the discrete guidance loop [Hz], None for continuous guidance.
    form : str, default "geometric"
        ``"geometric"`` (the velocity turns about the normal of the avoidance plane) or
        ``"thesis"`` (Eqs. 5.1-5.5, :class:`~ccm_opt.sim.guidance.thesis_form.ThesisGuidance`).
    integrator_calls : int, default 0
        How many times the replay called its integrator (its cost; bounded, see
        :func:`~ccm_opt.sim.replay.simulate`).
    transition : str, default "heading"
        The rule that ended region 3 (Sec. 5.1, :data:`~ccm_opt.sim.guidance.base.TRANSITIONS`):
        ``"heading"`` or ``"distance"``.
    sensor : SensorModel or None, default None
        What detected the obstacle (:mod:`~ccm_opt.sim.sensors`; the replay records
        :class:`~ccm_opt.sim.sensors.PerfectSensor` when none was given). The detection is
        the first event, with its time; ``metrics().detection_range`` is the distance there.
    maneuvers : tuple of ClutterManeuver, default ()
        A flight through several obstacles
        (:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`): every maneuver decided, in
        order (avoidances, escapes, returns to the commanded line); empty for a
        single-obstacle law, whose maneuver is ``plan``.
    encounters : tuple of ObstacleEncounter, default ()
        Such a flight's record of each obstacle: its detection and what avoided it (read with
        :meth:`obstacle_metrics`); empty for a single-obstacle law.

    Examples
    --------
    >>> import ccm_opt
    >>> traj = ccm_opt.simulate(ccm_opt.thesis.scenario(1))
    >>> traj.r_sphere, round(traj.metrics().clearance, 6) + 0.0
    (50.0, 0.0)
    >>> traj.status, traj.detail
    ('ok', '')
    """

    maneuver: str
    plan: ManeuverPlan | None
    radius_source: str
    method: str
    integrator_options: dict
    guidance_rate: float | None
    form: str = "geometric"
    integrator_calls: int = field(default=0, kw_only=True)
    transition: str = field(default="heading", kw_only=True)
    sensor: SensorModel | None = field(default=None, kw_only=True)
    maneuvers: tuple = field(default=(), kw_only=True)
    encounters: tuple = field(default=(), kw_only=True)

    def judged(self, guidance, failed: bool, t_final: float, trouble=()) -> Trajectory:
        """The flight with its status judged: what the samples show and what the law says.

        Parameters
        ----------
        guidance : Guidance
            The law flown: its ``status`` and ``review`` add what only it knows; a law that
            ``watches`` several obstacles is judged obstacle by obstacle.
        failed : bool
            Whether the integrator failed or the replay stalled before ``t_final``.
        t_final : float
            The end time the replay flew to [s].
        trouble : sequence of (str, str), optional
            What the replay itself met (``Integrator_Failed``, ``Guidance_Stalled``).

        Returns
        -------
        Trajectory
            ``self`` when nothing is found; otherwise a copy with ``status`` the most severe
            code found (the order of :data:`STATUSES`) and ``detail`` every finding's text,
            the measures already computed on the same samples kept.

        Notes
        -----
        The single-obstacle judge: the path within the obstacle's radius (``Collision``,
        between samples too), the closest sample within ``r_sphere`` (``Sphere_Violated``),
        no plan (``No_Detection`` or ``Detection_Missed``: a sample that could have been a
        detection, within ``dd`` and closing), a plan not needed (``No_Maneuver``), the law's
        status and review, the rejoin (``Not_Rejoined``, :data:`SETTLE_TOL`) and the peak
        lateral acceleration (``A_Max_Exceeded``). The field judge reads every obstacle's
        sphere (:meth:`obstacle_metrics`, :data:`CONTACT_TOL`), the re-sized radii
        (``Sphere_Reduced``) and the maneuvers.
        """
        judge = _field_verdicts if guidance.watches else _verdicts
        found = list(trouble) + judge(self, guidance, failed, t_final)
        if not found:
            return self
        rank = {code: k for k, code in enumerate(STATUSES)}
        found.sort(key=lambda item: rank.get(item[0], len(rank)))
        judged = dataclasses.replace(
            self, status=found[0][0], detail="; ".join(text for _, text in found)
        )
        for name in _SAMPLE_CACHES:  # the same samples: what was measured on them stands
            if name in self.__dict__:
                judged.__dict__[name] = self.__dict__[name]
        return judged

    @functools.cached_property
    def _metrics(self) -> TrajectoryMetrics:
        metrics = FlightPath._metrics.func(self)
        if self.plan is None:
            return metrics
        return dataclasses.replace(metrics, detection_range=float(self.plan.detection_distance))

    def obstacle_metrics(self) -> pd.DataFrame:
        """Per obstacle: its detection, how close the flight came, and what avoided it.

        Returns
        -------
        pandas.DataFrame
            One row per obstacle of ``scenario.obstacles`` (index ``obstacle``):
            ``moving``, ``pop_up_time`` [s], ``detected``, ``detection_time`` [s],
            ``detection_range`` [m] (from the vehicle to its centre where it was),
            ``min_distance`` [m] and ``min_distance_time`` [s] (to its centre where it is,
            between samples too: :meth:`_least_distance`),
            ``radius`` [m] (the avoidance radius in force: ``r_sphere``, or a late
            detection's re-sized one), ``clearance`` (``min_distance - radius``),
            ``separation`` (``min_distance`` minus its physical radius) and
            ``avoided_by`` (the indices of the maneuvers that had it among their threats,
            :attr:`maneuvers`; for a single-obstacle law, ``(0,)`` when it maneuvered).

        Examples
        --------
        >>> import ccm_opt
        >>> row = ccm_opt.simulate(ccm_opt.thesis.scenario(1)).obstacle_metrics().iloc[0]
        >>> float(round(row.detection_range, 6)), float(round(row.clearance, 6)) + 0.0
        (75.0, 0.0)
        >>> row.avoided_by
        (0,)
        """
        dist = self.obstacle_distances
        rows = []
        for k, ob in enumerate(self.scenario.obstacles):
            least, when = self._least_distance(ob, dist[:, k])
            if self.encounters:
                e = self.encounters[k]
                seen, t_det, r_det = e.detected, e.detection_time, e.detection_range
                radius, by = e.radius, e.avoided_by
            else:
                plan = self.plan
                seen = plan is not None
                t_det = plan.detection_time if seen else math.nan
                r_det = plan.detection_distance if seen else math.nan
                radius = self.clearance_radius
                by = (0,) if seen and plan.needed else ()
            rows.append(
                {
                    "obstacle": k,
                    "moving": is_moving(ob),
                    "pop_up_time": ob.pop_up_time,
                    "detected": bool(seen),
                    "detection_time": float(t_det),
                    "detection_range": float(r_det),
                    "min_distance": least,
                    "min_distance_time": when,
                    "radius": float(radius),
                    "clearance": least - float(radius),
                    "separation": least - ob.radius,
                    "avoided_by": tuple(by),
                }
            )
        return pd.DataFrame(rows).set_index("obstacle")

    def _summary(self) -> list[tuple[str, str]]:
        lines = super()._summary()
        rate = "continuous" if self.guidance_rate is None else f"{self.guidance_rate:g} Hz"
        rule = "" if self.transition == "heading" else f", {self.transition} transition"
        flown = (
            f"{self.maneuver} maneuver, {self.form} form{rule}, {rate} guidance, "
            f"{self.method} ({self.integrator_calls} calls)"
        )
        extra = []
        if self.sensor is not None and not self.sensor.ideal:
            seen = self.metrics().detection_range
            text = getattr(self.sensor, "describe", lambda: repr(self.sensor))()
            extra = [("sensor", f"{text}; detection at {seen:.6g} m")]
        return [lines[0], ("flown", flown), *extra, *lines[1:]]

    @property
    def r_sphere(self) -> float:
        """The avoidance radius flown [m] (the :attr:`clearance_radius` of a CCM replay)."""
        return self.clearance_radius

    def reference_position(self) -> np.ndarray:
        """Closed-form position at the sample times (:func:`~.guidance.planar.reference_path`;
        against a moving obstacle, the plan's path, :func:`~.guidance.planar.planned_path`)."""
        if self.plan is not None and math.isfinite(self.plan.planning_radius):
            return planned_path(self.scenario, self.plan, self.t, self.maneuver)[0]
        return reference_path(self.scenario, self.t, self.maneuver)[0]

    def geometry_error(self) -> float:
        """Largest distance between the replayed and the closed-form positions [m]."""
        return float(np.max(np.linalg.norm(self.position - self.reference_position(), axis=1)))


_SAMPLE_CACHES = (
    "_checks",
    "_metrics",
    "_angles",
    "a_lat",
    "plane_angle",
    "obstacle_distance",
    "_centers",
    "_offsets",
    "_norms",
)
"""The measures a :class:`Trajectory` caches on its samples (:meth:`~Trajectory.judged` keeps
them)."""


def _verdicts(traj: Trajectory, guidance, failed: bool, t_final: float) -> list:
    """What the samples flown show, and what the law reports: ``(code, detail)`` pairs."""
    m, scenario, plan = traj._checks, traj.scenario, traj.plan  # not every metric: cheaper
    found = []
    if m.collision:
        found.append(
            (
                "Collision",
                f"the path comes within the obstacle's radius "
                f"{scenario.obstacle.radius:g} m of its center, between samples too (closest "
                f"sample {m.min_distance:.6g} m)",
            )
        )
    if m.sphere_crossed:
        found.append(
            (
                "Sphere_Violated",
                f"avoidance sphere crossed: min distance {m.min_distance:.6g} "
                f"m < r_sphere {scenario.r_sphere:g} m at t={m.min_distance_time:.6g} s",
            )
        )
    if plan is None:
        found.append(_no_detection(traj, t_final))
    elif plan.needed and not plan.feasible and not plan.laws:  # detected inside r_sphere
        found.extend(guidance.status(t_final, failed))
    elif not plan.needed:
        found.append(("No_Maneuver", _path_clear(plan, scenario)))
    else:
        found.extend(guidance.status(t_final, failed))
        found.extend(guidance.review(traj))
        if m.maneuver_complete and not m.settled:
            found.append(_not_rejoined(m))
    if traj.exceeds_a_max:
        found.append(_a_max_exceeded(traj))
    return found


def _field_verdicts(traj: Trajectory, guidance, failed: bool, t_final: float) -> list:
    """What the samples of a flight through a field show, obstacle by obstacle, and what the
    law reports (:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`)."""
    m, scenario = traj.metrics(), traj.scenario
    found = []
    if m.collision:
        found.append(
            (
                "Collision",
                f"the path comes within an obstacle's physical radius (least "
                f"separation from a surface {m.separation:.6g} m)",
            )
        )
    found.extend(guidance.status(t_final, failed))
    found.extend(guidance.review(traj))
    table = traj.obstacle_metrics()
    for row in table.itertuples():
        if row.min_distance < row.radius * (1.0 - CONTACT_TOL):
            found.append(
                (
                    "Sphere_Violated",
                    f"avoidance sphere of obstacle {row.Index} crossed: min "
                    f"distance {row.min_distance:.6g} m < {row.radius:g} m at "
                    f"t={row.min_distance_time:.6g} s",
                )
            )
    for man in traj.maneuvers:
        if man.resized:
            names = "+".join(str(k) for k in man.threats)
            found.append(
                (
                    "Sphere_Reduced",
                    f"obstacle {names} detected at {man.range:.6g} m: avoided "
                    f"on a radius re-sized to {man.radius:.6g} m (r_sphere {scenario.r_sphere:g})",
                )
            )
    avoided = [man for man in traj.maneuvers if man.kind != "return"]
    if not any(e.detected for e in traj.encounters):
        found.append(("No_Detection", f"no obstacle detected before t_final={t_final:g} s"))
    elif not avoided:
        found.append(("No_Maneuver", "obstacles detected, none on a collision course"))
    elif not failed and not m.settled and not any(c == "Simulation_Incomplete" for c, _ in found):
        found.append(_not_rejoined(m))
    if traj.exceeds_a_max:
        found.append(_a_max_exceeded(traj))
    return found


def _not_rejoined(m) -> tuple[str, str]:
    """The verdict of a flight that ends off its commanded line (metrics ``m``)."""
    return (
        "Not_Rejoined",
        f"ends {m.final_offset:.3g} m off the commanded line, heading error "
        f"{m.final_heading_error:.3g} rad (settled within {SETTLE_TOL:g} dd and "
        f"{SETTLE_TOL:g} rad)",
    )


def _a_max_exceeded(traj) -> tuple[str, str]:
    """The verdict of a flight whose peak lateral acceleration exceeds the vehicle's a_max."""
    return (
        "A_Max_Exceeded",
        f"a_max exceeded: peak a_lat {traj.a_lat_peak:.6g} m/s^2 > "
        f"a_max {traj.scenario.vehicle.a_max:.6g} m/s^2",
    )


def _no_detection(traj, t_final) -> tuple[str, str]:
    """No detection: missed by the law, or never detectable.

    A detection was missed only where a sample could have been one: within ``dd`` (with a
    rated sensor, its range: a field of view too narrow to see it is a miss) and closing on
    the obstacle (Eq. 4.16, the sensors' own closing test). An obstacle the flight came near
    without ever closing on it (behind, abeam, receding, or moving with the vehicle) is no
    failure of detection: no sensor is meant to report it.
    """
    s, rate, sensor = traj.scenario, traj.guidance_rate, traj.sensor
    rel = s.obstacle.position(traj.t) - traj.position
    closing = _closing(rel, traj.velocity - s.obstacle.velocity(traj.t))
    dist = np.linalg.norm(rel, axis=1)
    reach = s.detection_distance if sensor.ideal else getattr(sensor, "range", None)
    if reach is None:  # a sensor model of the user's: the law's own account is all there is
        return ("No_Detection", f"no detection before t_final={t_final:g} s")
    near = dist <= reach
    could = near & closing
    if np.any(could):
        closest = float(dist[could].min())
        if not sensor.ideal:
            return (
                "Detection_Missed",
                f"closed on the obstacle within the sensor's range {reach:g} m (closest such "
                f"sample {closest:.6g} m) but never had it in its footprint at an update "
                f"({sensor.describe() if hasattr(sensor, 'describe') else sensor})",
            )
        loop = f" (the {rate:g} Hz guidance loop never sampled it there)" if rate else ""
        return (
            "Detection_Missed",
            f"closed on the obstacle within dd={reach:g} m (closest such sample "
            f"{closest:.6g} m) but never detected it{loop}",
        )
    if np.any(near):
        return (
            "No_Detection",
            f"within {reach:g} m of the obstacle (closest sample {float(dist.min()):.6g} m) "
            f"but never closing on it there: no threat to detect before t_final={t_final:g} s",
        )
    return ("No_Detection", f"no detection before t_final={t_final:g} s")


def _path_clear(plan, scenario) -> str:
    """Why no maneuver: the path clears the zone, or only touches it (tangency)."""
    r_sphere, miss = scenario.r_sphere, plan.miss_distance
    if miss < r_sphere:
        return (
            f"the commanded path is tangent to the avoidance zone (miss distance {miss:.9g} m, "
            f"within {TANGENT_TOL:g} r_sphere of {r_sphere:g} m): flown straight"
        )
    return "the commanded path clears the avoidance zone"
