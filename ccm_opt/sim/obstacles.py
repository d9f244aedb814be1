"""The obstacle: a sphere and the motion model of its centre.

The guidance laws and the metrics read the obstacle's position through
:meth:`Obstacle.position` (and its velocity through :meth:`Obstacle.velocity`), never through
``center`` directly. Three models are built in: :class:`Static` (the thesis's obstacle,
Sec. 3.1: position known a priori, at rest, the default), :class:`ConstantVelocity` (an
intruder on a straight course, ``Obstacle(center, radius, velocity=...)``) and :class:`Track`
(an intruder that turns: positions at given times, linear between them). The thesis's
algorithm is developed for stationary obstacles and names moving ones as the next step
(Sec. 7.1). The metrics (closest approach, clearance) follow any motion sample by sample; the
CCM laws of Ch. 4-5 read the position where they decide (at detection and at each switch) and
hold it over a region, which is exact for a static obstacle; a law that follows a moving
obstacle within a region is a new :class:`~ccm_opt.sim.guidance.base.Guidance`.

Adding a motion model
---------------------
Write a frozen dataclass with the methods of :class:`ObstacleMotion`: ``displacement(t)``,
the centre's offset from ``center`` at the times ``t`` (shape ``t.shape + (3,)``, zero at
``t = 0``), and ``velocity(t)``. Pass it as ``Obstacle(center, radius, motion=...)``; the
tests plug a minimal one into a replay. Only the built-in models have a TOML form.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .._validation import check_hashable, implements, real_array, real_number, vector3
from ..errors import InvalidParameterError

__all__ = [
    "REVISION_PERIOD",
    "ConstantVelocity",
    "Obstacle",
    "ObstacleMotion",
    "Static",
    "Track",
    "is_moving",
    "next_prediction_change",
]

_CENTER_TOL = 1e-12  # relative to the track's extent: a centre this close is on the track


@runtime_checkable
class ObstacleMotion(Protocol):
    """Where the obstacle's centre is over time, relative to where it starts."""

    def displacement(self, t) -> np.ndarray:
        """Offset of the centre from its position at ``t = 0`` [m], shape ``t.shape + (3,)``."""

    def velocity(self, t) -> np.ndarray:
        """Velocity of the centre [m/s], shape ``t.shape + (3,)``."""


@dataclass(frozen=True)
class Static:
    """An obstacle at rest (Sec. 3.1): no displacement, no velocity.

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import Static
    >>> Static().displacement([0.0, 5.0]).tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    """

    def displacement(self, t) -> np.ndarray:
        """Zeros of shape ``t.shape + (3,)``."""
        return np.zeros((*np.shape(t), 3))

    def velocity(self, t) -> np.ndarray:
        """Zeros of shape ``t.shape + (3,)``."""
        return np.zeros((*np.shape(t), 3))


@dataclass(frozen=True)
class ConstantVelocity:
    """An obstacle on a straight course at constant velocity: displacement ``u t``.

    The moving obstacle the thesis leaves for further work (Sec. 7.1), in its simplest form:
    the centre at ``center + u t`` for every ``t`` (before ``t = 0`` too). A zero ``u`` is
    at rest, like :class:`Static` (and replays identically), but is kept as given.

    Parameters
    ----------
    vector : array_like, shape (3,)
        The NED velocity ``u`` of the centre [m/s]; finite.

    Raises
    ------
    InvalidParameterError
        Naming ``obstacle.velocity``, for anything but three finite numbers.

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import ConstantVelocity
    >>> intruder = ConstantVelocity([-20, 5, 0])
    >>> intruder.displacement([0.0, 2.0]).tolist()
    [[0.0, 0.0, 0.0], [-40.0, 10.0, 0.0]]
    >>> intruder.velocity(7.0).tolist()
    [-20.0, 5.0, 0.0]
    """

    vector: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "vector", vector3("obstacle.velocity", self.vector))

    def displacement(self, t) -> np.ndarray:
        """``u t`` [m], shape ``t.shape + (3,)``."""
        return np.asarray(t, dtype=float)[..., None] * np.asarray(self.vector) + 0.0

    def velocity(self, t) -> np.ndarray:
        """``u`` [m/s] at every time, shape ``t.shape + (3,)``."""
        return np.broadcast_to(np.asarray(self.vector), (*np.shape(t), 3)).copy()


@dataclass(frozen=True, repr=False)
class Track:
    """An intruder's track: NED positions at increasing times, flown in straight segments.

    Parameters
    ----------
    times : array_like, shape (n,)
        Times of the waypoints [s], ``n >= 2``, finite and strictly increasing; they may start
        before or after ``t = 0``.
    waypoints : array_like, shape (n, 3)
        NED positions of the obstacle's centre at those times [m]: places, not offsets. The
        obstacle flying the track is at ``position(0)`` at ``t = 0``, which is its ``center``.

    Raises
    ------
    InvalidParameterError
        Naming ``obstacle.track.times`` or ``obstacle.track.waypoints``: fewer than two
        waypoints, times that do not strictly increase, non-finite values, wrong shapes, or
        times so close that a segment's velocity overflows.

    Notes
    -----
    Between ``times[k]`` and ``times[k+1]`` the centre moves at the constant velocity
    ``(waypoints[k+1] - waypoints[k]) / (times[k+1] - times[k])``:
    ``p(t) = w_k + s (w_{k+1} - w_k)`` with ``s = (t - t_k) / (t_{k+1} - t_k)``, evaluated
    from the nearer waypoint (``w_{k+1} - (1 - s) (w_{k+1} - w_k)`` for ``s > 1/2``) so that
    it gives the waypoints exactly at their times and a segment at rest exactly. Before the
    first time and after the last, the intruder keeps the velocity of the first and the last
    segment (dead reckoning, as a track predictor does): an aircraft does not stop where its
    known track ends, and holding the position would make it brake instantly and turn a
    moving intruder into a static one. The velocity is piecewise constant and
    right-continuous: at ``times[k]`` it is the velocity of the segment that starts there.
    :meth:`displacement` is ``p(t) - p(0)``, zero at ``t = 0`` as :class:`ObstacleMotion`
    requires.

    Waypoints are absolute positions because a track is a list of places and times (what a
    surveillance feed reports), so ``Obstacle(center, motion=Track(...))`` checks that
    ``center`` is the track's position at ``t = 0``; ``Obstacle(None, motion=Track(...))``
    (or no ``center`` in TOML) takes it from the track.

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import Track
    >>> turn = Track([0, 10, 20], [[1000, 0, 0], [800, 0, 0], [800, 200, 0]])
    >>> turn.position([5.0, 15.0, 30.0]).tolist()
    [[900.0, 0.0, 0.0], [800.0, 100.0, 0.0], [800.0, 400.0, 0.0]]
    >>> turn.velocity([0.0, 10.0]).tolist()
    [[-20.0, 0.0, 0.0], [0.0, 20.0, 0.0]]
    >>> turn
    Track(3 waypoints, t = 0..20 s, (1000, 0, 0) -> (800, 200, 0))
    """

    times: tuple[float, ...]
    waypoints: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        times = real_array("obstacle.track.times", self.times, "a list of times [s]")
        if times.ndim != 1 or times.size < 2:
            raise InvalidParameterError(
                "obstacle.track.times", self.times, "must be a list of at least two times [s]"
            )
        if not np.all(np.isfinite(times)):
            raise InvalidParameterError(
                "obstacle.track.times", self.times, "must be finite (not NaN or inf)"
            )
        steps = np.diff(times)
        if not np.all(steps > 0):
            k = int(np.argmin(steps > 0))
            raise InvalidParameterError(
                "obstacle.track.times",
                self.times,
                f"must strictly increase (times[{k + 1}]={times[k + 1]:g} follows "
                f"times[{k}]={times[k]:g})",
            )
        points = real_array("obstacle.track.waypoints", self.waypoints, "a list of NED points")
        if points.shape != (times.size, 3):
            raise InvalidParameterError(
                "obstacle.track.waypoints",
                self.waypoints,
                f"must be {times.size} points [north, east, down], one per time "
                f"(got shape {points.shape})",
            )
        if not np.all(np.isfinite(points)):
            raise InvalidParameterError(
                "obstacle.track.waypoints", self.waypoints, "must be finite (not NaN or inf)"
            )
        with np.errstate(over="ignore"):
            velocities = np.diff(points, axis=0) / steps[:, None]
        if not np.all(np.isfinite(velocities)):
            raise InvalidParameterError(
                "obstacle.track.times", self.times, "are so close that a velocity overflows"
            )
        object.__setattr__(self, "times", tuple(float(x) + 0.0 for x in times))
        waypoints = tuple(tuple(float(x) + 0.0 for x in p) for p in points)
        object.__setattr__(self, "waypoints", waypoints)

    def __repr__(self) -> str:
        first, last = (", ".join(f"{x:g}" for x in p) for p in self.waypoints[:: len(self) - 1])
        return (
            f"Track({len(self)} waypoints, t = {self.times[0]:g}..{self.times[-1]:g} s, "
            f"({first}) -> ({last}))"
        )

    def __len__(self) -> int:
        return len(self.times)

    @functools.cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        times, points = np.asarray(self.times), np.asarray(self.waypoints)
        return times, points, np.diff(points, axis=0) / np.diff(times)[:, None]

    def _segment(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment flown at ``t``: the first or last one outside the track."""
        times = self._arrays[0]
        return np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)

    def position(self, t) -> np.ndarray:
        """NED position on the track at the times ``t`` [m], shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=float)
        times, points, _ = self._arrays
        k = self._segment(t)
        s = ((t - times[k]) / (times[k + 1] - times[k]))[..., None]
        step = points[k + 1] - points[k]
        # from the nearer waypoint: exact at both waypoints and on a segment at rest
        near = np.where(s <= 0.5, points[k] + s * step, points[k + 1] - (1.0 - s) * step)
        return near + 0.0  # + 0.0: no -0.0

    def displacement(self, t) -> np.ndarray:
        """``position(t) - position(0)`` [m], shape ``t.shape + (3,)``."""
        return self.position(t) - self.position(0.0)

    def velocity(self, t) -> np.ndarray:
        """Velocity of the segment flown at ``t`` [m/s], shape ``t.shape + (3,)``."""
        return self._arrays[2][self._segment(np.asarray(t, dtype=float))]


@dataclass(frozen=True, init=False)
class Obstacle:
    """A spherical obstacle: its centre at ``t = 0``, its physical radius and its motion.

    Parameters
    ----------
    center : array_like, shape (3,), or None
        NED position of the centre at ``t = 0`` [m]. None only with a :class:`Track`, whose
        position at ``t = 0`` it then is.
    radius : float, default 0
        Physical radius r_obstacle [m]; the avoidance zone ``r_sphere`` must exceed it.
    motion : ObstacleMotion, default Static()
        How the centre moves (the module notes say how to add a model).
    velocity : array_like, shape (3,), optional
        Keyword only: a constant NED velocity [m/s], short for
        ``motion=ConstantVelocity(velocity)``; not together with ``motion``.
    pop_up_time : float, optional
        Keyword only: the time [s] from the start at which a pop-up obstacle appears to the
        sensor (a building behind a ridge, an intruder out of cloud); finite, >= 0. None or
        0 (kept as None): there from the start. The obstacle is physically there (and moves)
        at all times, so the metrics measure it throughout; only its detection waits
        (:func:`~ccm_opt.sim.replay.simulate`).

    Raises
    ------
    InvalidParameterError
        Naming the field: a centre or velocity that is not three finite numbers, a negative
        radius, a motion that is not a hashable :class:`ObstacleMotion`, ``velocity`` with
        ``motion``, a negative or non-finite ``pop_up_time``, a missing ``center`` without a
        track, or a ``center`` off the track at ``t = 0``.

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import Obstacle, Track
    >>> rock = Obstacle([150, 150, 10])
    >>> rock.center, rock.position(2.0).tolist()
    ((150.0, 150.0, 10.0), [150.0, 150.0, 10.0])
    >>> intruder = Obstacle([1100, 0, 0], 20.0, velocity=[-25, 0, 0])
    >>> intruder.position(4.0).tolist()
    [1000.0, 0.0, 0.0]
    >>> Obstacle(None, motion=Track([-10, 30], [[0, 0, 0], [400, 0, 0]])).center
    (100.0, 0.0, 0.0)
    >>> Obstacle([500, 0, 0], 10.0, pop_up_time=4).pop_up_time
    4.0
    """

    center: tuple[float, float, float]
    radius: float = 0.0
    motion: ObstacleMotion = field(default_factory=Static)
    pop_up_time: float | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        pop = "" if self.pop_up_time is None else f", pop_up_time={self.pop_up_time!r}"
        return (
            f"Obstacle(center={self.center!r}, radius={self.radius!r}, "
            f"motion={self.motion!r}{pop})"
        )

    def __init__(
        self, center=None, radius=0.0, motion=None, *, velocity=None, pop_up_time=None
    ) -> None:
        if velocity is not None:
            if motion is not None:
                raise InvalidParameterError(
                    "obstacle.velocity", velocity, "give either velocity or motion, not both"
                )
            motion = ConstantVelocity(velocity)
        motion = Static() if motion is None else motion
        if not implements(motion, ObstacleMotion) or isinstance(motion, type):
            raise InvalidParameterError(
                "obstacle.motion", motion, "must be an obstacle motion model (ObstacleMotion)"
            )
        check_hashable("obstacle.motion", motion)  # scenarios are hashable (sized radii cached)
        if center is None:
            if not isinstance(motion, Track):
                raise InvalidParameterError(
                    "obstacle.center", None, "is required (it may be left out only with a Track)"
                )
            center = motion.position(0.0)
        center = vector3("obstacle.center", center)
        if isinstance(motion, Track):
            _check_on_track(center, motion)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", real_number("obstacle.radius", radius, nonneg=True))
        object.__setattr__(self, "motion", motion)
        pop = real_number("obstacle.pop_up_time", pop_up_time, nonneg=True, allow_none=True)
        object.__setattr__(self, "pop_up_time", pop or None)  # 0: there from the start

    def position(self, t) -> np.ndarray:
        """NED position of the centre at the times ``t`` [m], shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=float)
        if not t.ndim and type(self.motion) is Static:  # the law asks this at every region
            return np.array(self.center, dtype=float) + 0.0  # as + zeros: -0.0 becomes 0.0
        return np.asarray(self.center) + self.motion.displacement(t)

    def velocity(self, t) -> np.ndarray:
        """Velocity of the centre at the times ``t`` [m/s], shape ``t.shape + (3,)``."""
        return self.motion.velocity(np.asarray(t, dtype=float))


def _check_on_track(center: tuple[float, float, float], track: Track) -> None:
    """A centre given with a track is the track's position at ``t = 0`` (up to rounding)."""
    start = track.position(0.0)
    scale = max(1.0, float(np.abs(track.waypoints).max()), float(np.abs(center).max()))
    if np.abs(np.subtract(center, start)).max() > _CENTER_TOL * scale:
        shown = ", ".join(f"{x:.12g}" for x in start)
        raise InvalidParameterError(
            "obstacle.center",
            center,
            f"must be the track's position at t = 0, [{shown}] (or None to take it from the "
            "track)",
        )


_DECADES = np.logspace(-3.0, 6.0, 181)
_PROBE_TIMES = np.unique(np.concatenate([np.linspace(0.0, 3600.0, 36_001), _DECADES, -_DECADES]))
"""Where a user-defined motion model is asked whether it moves [s]: every 0.1 s of the first
hour, and at 20 times a decade from 1 ms to 10^6 s on either side of ``t = 0``."""


def is_moving(obstacle) -> bool:
    """Whether an obstacle's centre moves: False only for a motion known to be at rest.

    Parameters
    ----------
    obstacle : Obstacle
        The obstacle.

    Returns
    -------
    bool
        True for a :class:`~ccm_opt.sim.obstacles.ConstantVelocity` with a non-zero velocity,
        a :class:`~ccm_opt.sim.obstacles.Track` with a moving segment, and a user-defined
        motion model that reports a non-zero displacement or velocity at any of the probe
        times :data:`_PROBE_TIMES`; False for :class:`Static` and those models at rest, which
        replay as a static obstacle, exactly.

    Notes
    -----
    Every consumer of this answer (the sensing of a field, the per-obstacle metrics, the
    choice between the static and the intruder law) reads a moving obstacle through its
    motion model at each time it needs, so the seam holds for every implementation of
    :class:`ObstacleMotion`: a user's model of a moving obstacle is sensed, measured and
    avoided where it is, as the built-in ones are. The built-in models answer from their
    parameters. A user's model is known only by what it returns, so it is asked at the probe
    times, vectorised in one call of each method: one that is zero at all of them is at rest
    (a model that moves only between the probes, or only after 10^6 s, is not told apart).
    The answer is remembered per model when the model is hashable.

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import Obstacle
    >>> from ccm_opt.sim.obstacles import is_moving
    >>> is_moving(Obstacle([0, 0, 0], velocity=[0, 0, 0])), is_moving(Obstacle([0, 0, 0],
    ...     velocity=[-20, 0, 0]))
    (False, True)
    """
    motion = obstacle.motion
    if isinstance(motion, Static):
        return False
    if isinstance(motion, ConstantVelocity):
        return bool(np.any(np.asarray(motion.vector) != 0.0))
    if isinstance(motion, Track):
        return bool(np.any(motion._arrays[2] != 0.0))
    try:
        return _probed_moving(motion)
    except TypeError:  # not hashable: asked again each time
        return _probed_moving.__wrapped__(motion)


REVISION_PERIOD = 1.0
"""How often [s] a law looks again at an obstacle under a motion model whose changes it cannot
know in advance (a user's :class:`ObstacleMotion`); a :class:`Track` is looked at again at each
of its waypoint times, where its velocity changes, and a constant velocity (or rest) never
needs it."""


def next_prediction_change(motion, time: float, t_end: float) -> float:
    """The next time after ``time`` that a straight prediction under ``motion`` can change.

    At most ``t_end`` [s].

    Parameters
    ----------
    motion : ObstacleMotion
        The obstacle's motion model.
    time, t_end : float
        Now and the end of the flight [s].

    Returns
    -------
    float
        ``t_end`` for :class:`Static` and :class:`ConstantVelocity` (never); the next
        waypoint time of a :class:`Track` (its velocity is right-continuous, so the new
        segment's velocity is read there); the next multiple of :data:`REVISION_PERIOD`
        for any other model.

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import Track, next_prediction_change
    >>> next_prediction_change(Track([0, 10, 30], [[0, 0, 0], [50, 0, 0], [50, 80, 0]]), 12, 60)
    30.0
    """
    if isinstance(motion, Static | ConstantVelocity):
        return t_end
    if isinstance(motion, Track):
        times = motion._arrays[0]
        later = times[times > time * (1 + 1e-12) + 1e-12]
        return float(min(t_end, later.min())) if later.size else t_end
    return min(t_end, (math.floor(time / REVISION_PERIOD + 1e-9) + 1) * REVISION_PERIOD)


@functools.lru_cache(maxsize=256)
def _probed_moving(motion) -> bool:
    """Whether a user-defined motion model reports any motion at :data:`_PROBE_TIMES`."""
    shifts = np.asarray(motion.displacement(_PROBE_TIMES), dtype=float)
    speeds = np.asarray(motion.velocity(_PROBE_TIMES), dtype=float)
    return bool(np.any(shifts != 0.0) or np.any(speeds != 0.0))
    if isinstance(motion, ConstantVelocity):
        return bool(np.any(np.asarray(motion.vector) != 0.0))
    if isinstance(motion, Track):
        return bool(np.any(motion._arrays[2] != 0.0))
    return False
