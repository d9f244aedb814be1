"""The encounter the optimal trajectory is planned for: the local frame, the detection and
rejoin points, and a moving obstacle's motion in that frame (:func:`~ccm_opt.optimal_avoidance`,
Notes); and whether a CCM replay belongs to the encounter."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidParameterError
from ..sim.guidance import plane_frame
from ..sim.obstacles import ConstantVelocity, Static, Track, is_moving
from ..sim.scenario import Scenario
from ..sim.trajectory import Trajectory
from .transcription import MAX_SLOPE

__all__ = ["ENCOUNTER_RTOL", "Encounter"]

ENCOUNTER_RTOL = 1e-9
"""How closely a given CCM replay's scenario must match the encounter (start, velocity,
obstacle, detection distance, vehicle), relative to the detection distance for lengths and to
the speed for velocities."""


@dataclass(frozen=True, eq=False)
class Encounter:
    """The point mass's encounter in the local frame.

    Origin at detection, first axis along the commanded direction.

    Attributes
    ----------
    t_det : float
        Time of detection [s].
    t_rej : float
        Time of the CCM replay's rejoin [s]; NaN for a moving obstacle (the scenario fixes it).
    frame : np.ndarray
        Rows: commanded direction, avoidance direction, their normal (3, 3).
    origin : np.ndarray
        The detection point [m] (3,).
    length : float
        Along-track distance from detection to rejoin, L [m].
    obstacle : np.ndarray
        Obstacle center in the local frame [m] (3,), at detection for a moving one.
    motion : tuple | None
        A moving obstacle's velocity at detection and later turns in the local frame
        (:func:`~ccm_opt.ocp.transcription.solve_local`'s ``motion``); None at rest.
    ratios : tuple
        The moving obstacle's ``obstacle_speed_ratio`` and ``turn_ratio``
        (:func:`~ccm_opt.ocp.margin.clearance_margin`); zeros at rest.
    at_cpa : np.ndarray
        Where the cold guess dodges: the obstacle in the local frame where the straight flight
        passes it closest (its center at rest) [m] (3,).
    """

    t_det: float
    t_rej: float
    frame: np.ndarray
    origin: np.ndarray
    length: float
    obstacle: np.ndarray
    motion: tuple | None
    ratios: tuple
    at_cpa: np.ndarray

    @property
    def moving(self) -> bool:
        """Whether the obstacle moves."""
        return self.motion is not None


def encounter_of(scenario: Scenario, ccm: Trajectory) -> Encounter:
    """The point mass's :class:`Encounter` of ``scenario``: from the CCM replay ``ccm`` for an
    obstacle at rest, from the scenario alone for a moving one.

    Raises
    ------
    InvalidParameterError
        For an obstacle motion the transcription cannot follow, a CCM replay without a
        complete maneuver, or a moving obstacle the straight flight never comes close to.
    """
    _turn_times(scenario.obstacle)  # refuses a motion the transcription cannot follow
    if is_moving(scenario.obstacle):  # a zero velocity is at rest: the static problem
        enc = _moving_encounter(scenario, MAX_SLOPE)
        return Encounter(t_rej=math.nan, **enc)
    t_det, t_rej = ccm.event_time(1), ccm.event_time(4)
    if ccm.plan is None or not ccm.plan.needed or not math.isfinite(t_rej):
        raise InvalidParameterError(
            "scenario", scenario.name or scenario, "its CCM replay has no complete maneuver"
        )
    frame, origin = _frame(ccm.plan), np.asarray(ccm.plan.detection_point, dtype=float)
    end = ccm.position[np.searchsorted(ccm.t, t_rej)]
    length = float((end - origin) @ frame[0])
    center = np.asarray(scenario.obstacle.center, dtype=float)
    obstacle = frame @ (center - origin)
    return Encounter(
        t_det=t_det,
        t_rej=t_rej,
        frame=frame,
        origin=origin,
        length=length,
        obstacle=obstacle,
        motion=None,
        ratios=(0.0, 0.0),
        at_cpa=obstacle,
    )


def _frame(plan) -> np.ndarray:
    """Rows: commanded direction, avoidance direction, plane normal (the CCM plan's frame)."""
    return np.vstack([plan.tangent, plan.avoid_direction, plan.normal])


def _same_encounter(scenario: Scenario, other: Scenario) -> str | None:
    """The first field of the encounter in which ``other`` differs from ``scenario`` (None
    when they agree to :data:`ENCOUNTER_RTOL`): start, velocity, obstacle, detection
    distance, vehicle. The radius, objective, plane and turn of a CCM replay may differ: they
    choose the maneuver, not the encounter."""
    length = ENCOUNTER_RTOL * scenario.detection_distance
    speed = ENCOUNTER_RTOL * scenario.speed
    a_max = scenario.vehicle.a_max

    def close(a, b, tol) -> bool:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        with np.errstate(invalid="ignore"):  # inf - inf: equal infinities pass by a == b
            return bool(np.all((a == b) | (np.abs(a - b) <= tol)))

    a, b = scenario, other
    checks = {
        "start": close(a.start, b.start, length),
        "velocity": close(a.velocity, b.velocity, speed),
        "obstacle.center": close(a.obstacle.center, b.obstacle.center, length),
        "obstacle.radius": close(a.obstacle.radius, b.obstacle.radius, length),
        "obstacle.motion": a.obstacle.motion == b.obstacle.motion,
        "detection_distance": close(a.detection_distance, b.detection_distance, length),
        "vehicle.a_max": close(a.vehicle.a_max, b.vehicle.a_max, ENCOUNTER_RTOL * a_max),
        "vehicle.speed_min": close(a.vehicle.speed_min, b.vehicle.speed_min, speed),
        "vehicle.speed_max": close(a.vehicle.speed_max, b.vehicle.speed_max, speed),
        "vehicle.dynamics": a.vehicle.dynamics == b.vehicle.dynamics,
    }
    return next((name for name, ok in checks.items() if not ok), None)


def _field(scenario: Scenario, dotted: str):
    value = scenario
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def _turn_times(obstacle) -> tuple[float, ...]:
    """Times at which the obstacle's velocity changes [s] (a track's inner waypoints)."""
    motion = obstacle.motion
    if isinstance(motion, Static | ConstantVelocity):
        return ()
    if isinstance(motion, Track):
        return tuple(motion.times[1:-1])
    raise InvalidParameterError(
        "obstacle.motion",
        motion,
        "the optimal trajectory knows the Static, ConstantVelocity "
        "and Track motions (a centre piecewise affine in time)",
    )


def _relative_pieces(obstacle, p0, v, t0, t1) -> list:
    """The obstacle relative to a vehicle at ``p0 + v t``, over ``[t0, t1]``, in straight
    pieces ``(a, b, P, W)``: ``c(t) - p0 - v t = P + W (t - a)`` for ``a <= t <= b``."""
    cuts = [t for t in _turn_times(obstacle) if t0 < t < t1]
    edges = [t0, *cuts, t1]
    out = []
    for a, b in itertools.pairwise(edges):
        rel = obstacle.position(a) - (np.asarray(p0) + np.asarray(v) * a)
        out.append((a, b, rel, obstacle.velocity(a) - np.asarray(v)))
    return out


def _closest(pieces) -> tuple[float, float]:
    """Least distance and its (earliest) time over straight relative pieces (closed form)."""
    best = (math.inf, math.nan)
    for a, b, rel, w in pieces:
        ww = float(w @ w)
        s = 0.0 if ww == 0.0 else min(max(-float(rel @ w) / ww, 0.0), b - a)
        d = float(np.linalg.norm(rel + w * s))
        if d < best[0]:
            best = (d, a + s)
    return best


def _first_within(pieces, distance) -> float:
    """Earliest time the relative distance is at most ``distance`` (NaN if never): on each
    piece the smallest root of ``|P + W s|**2 = distance**2`` in ``[0, b - a]``."""
    for a, b, rel, w in pieces:
        c = float(rel @ rel) - distance**2
        if c <= 0.0:
            return a
        ww, pw = float(w @ w), float(rel @ w)
        disc = pw**2 - ww * c
        if ww > 0.0 and pw < 0.0 and disc >= 0.0:
            s = c / (-pw + math.sqrt(disc))  # the smaller root, without cancellation
            if s <= b - a:
                return a + s
    return math.nan


def _moving_encounter(scenario: Scenario, max_slope: float) -> dict:
    """Detection, rejoin, frame and the obstacle's motion in the local frame, for a moving
    obstacle, from the scenario alone (:func:`optimal_avoidance`, Notes)."""
    obstacle, start = scenario.obstacle, np.asarray(scenario.start, dtype=float)
    v, speed = np.asarray(scenario.velocity, dtype=float), scenario.speed
    pieces = _relative_pieces(obstacle, start, v, 0.0, math.inf)
    t_det = _first_within(pieces, scenario.detection_distance)
    nothing = "its straight flight never comes within the detection distance: nothing to avoid"
    if math.isfinite(t_det):
        miss, t_cpa = _closest(_relative_pieces(obstacle, start, v, t_det, math.inf))
        nothing = (
            f"its straight flight passes {miss:.6g} m from the moving obstacle, outside "
            f"the avoidance sphere {scenario.r_sphere:.6g} m: nothing to avoid"
        )
    if not math.isfinite(t_det) or miss >= scenario.r_sphere:
        raise InvalidParameterError("scenario", scenario.name or scenario, nothing)
    origin = start + v * t_det
    tangent, side = plane_frame(scenario)
    rel_cpa = obstacle.position(t_cpa) - (start + v * t_cpa)
    lateral, drift = float(rel_cpa @ side), float(obstacle.velocity(t_cpa) @ side)
    if abs(lateral) > 1e-9 * scenario.detection_distance:
        n = -math.copysign(1.0, lateral) * side  # away from where it passes
    elif abs(drift) > 1e-9 * speed:
        n = -math.copysign(1.0, drift) * side  # against its drift: behind a crossing one
    else:
        n = -side if scenario.turn in ("left", "down") else side
    frame = np.vstack([tangent, n, np.cross(tangent, n)])
    # the symmetric maneuver about the straight flight's closest approach, lengthened until
    # that flight, continued from the rejoin point on schedule, keeps out of the sphere
    length = 2.0 * speed * (t_cpa - t_det)
    for _ in range(len(_turn_times(obstacle)) + 1):
        later = _relative_pieces(obstacle, start, v, t_det + length / speed, math.inf)
        d_later, t_later = _closest(later)
        if d_later >= scenario.r_sphere:
            break
        length = 2.0 * speed * (t_later - t_det)
    horizon = length * math.sqrt(1.0 + max_slope**2) / speed  # the longest maneuver allowed
    turns, jumps = [], []
    times = (-math.inf, *_turn_times(obstacle), math.inf)
    for k in range(1, len(times) - 1):
        if t_det < times[k] < t_det + horizon:
            before = times[k] - 0.5 * (times[k] - times[k - 1]) if k > 1 else times[k] - 1.0
            turns.append(times[k] - t_det)  # the velocity is right-continuous at a turn
            jumps.append(frame @ (obstacle.velocity(times[k]) - obstacle.velocity(before)))
    speeds = np.linalg.norm(
        obstacle.velocity(np.array([t_det, *(t + t_det for t in turns)])), axis=1
    )
    return {
        "t_det": t_det,
        "origin": origin,
        "frame": frame,
        "length": length,
        "obstacle": frame @ (obstacle.position(t_det) - origin),
        "at_cpa": frame @ (obstacle.position(t_cpa) - origin),
        "motion": (frame @ obstacle.velocity(t_det), list(zip(turns, jumps, strict=True))),
        "ratios": (
            float(speeds.max()) / speed,
            float(sum(np.linalg.norm(j) for j in jumps)) / speed,
        ),
    }
