"""Sensor models: when the vehicle detects the obstacle (Sec. 3.2; Sec. 7.1's detection).

The thesis assumes a perfect sensor that reports the obstacle exactly when it comes within the
detection distance ``dd`` while closing, continuously: :class:`PerfectSensor`, the default of
:func:`~ccm_opt.sim.replay.simulate`, which leaves detection to the guidance law's own test
(the replay is then exactly the sensorless one). :class:`Sensor` is a sensor with a range, a
field of view, an update rate and noise: the obstacle is detected at the first update at which
its measured range is within the sensor's range, its measured bearing within the field of
view, and the vehicle closing on it; the law then plans from the state there, at whatever
distance that is.

Adding a sensor
---------------
Implement :class:`SensorModel`: the attributes ``ideal`` (True only for a sensor that *is*
the law's own detection test) and ``rate`` (updates per second, None for a continuous
sensor), and the methods ``generator()`` (a fresh random generator per replay, so that a
replay is reproducible) and ``detects(generator, relative_position, relative_velocity,
velocity, detection_distance)`` (vectorised over rows: which of the given states see the
obstacle). Pass it as ``simulate(scenario, sensor=...)``. The replay calls ``detects`` once per
update, in time order from ``t = 0``, for a sensor with a rate; for a continuous one it
evaluates ``detects`` on the output samples and bisects between the last sample that does not
see the obstacle and the first that does, so a continuous sensor's ``detects`` must not draw
random numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .._validation import real_number, whole_number
from ..errors import InvalidParameterError
from ..models.kinematics import angle_between

__all__ = ["PerfectSensor", "Sensor", "SensorModel", "bearing_angle"]


@runtime_checkable
class SensorModel(Protocol):
    """A sensor as the replay reads it: when is the obstacle detected.

    Attributes
    ----------
    ideal : bool
        True for the thesis's perfect sensor: the replay leaves detection to the guidance
        law's own test (its detection signal at ``dd``, located as an event).
    rate : float or None
        Updates per second [Hz] (updates at ``k / rate`` from ``t = 0``), None for continuous.
    """

    ideal: bool
    rate: float | None

    def generator(self) -> np.random.Generator:
        """A fresh random generator for one replay."""

    def detects(
        self, generator, relative_position, relative_velocity, velocity, detection_distance
    ) -> np.ndarray:
        """Whether each state (rows) sees the obstacle, closing on it."""


def bearing_angle(relative_position, velocity) -> np.ndarray:
    """Angle between the velocity and the line of sight to the obstacle [deg].

    Parameters
    ----------
    relative_position : array_like (..., 3)
        ``r = c - p``: the obstacle's centre relative to the vehicle [m].
    velocity : array_like (..., 3)
        The vehicle's velocity [m/s].

    Returns
    -------
    ndarray
        ``atan2(|v x r|, v . r)`` in degrees, in [0, 180]: 0 dead ahead.

    Examples
    --------
    >>> from ccm_opt.sim.sensors import bearing_angle
    >>> float(bearing_angle([100, 100, 0], [30, 0, 0]))
    45.0
    """
    r = np.asarray(relative_position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    return np.degrees(angle_between(v, r))


def _closing(relative_position, relative_velocity) -> np.ndarray:
    """Range rate below zero: ``d|r|/dt = -r . w / |r| < 0`` with ``w = v - u`` (Eq. 4.16)."""
    return np.einsum("...i,...i->...", relative_position, relative_velocity) > 0


@dataclass(frozen=True)
class PerfectSensor:
    """The thesis's sensor: the obstacle detected exactly within ``dd``, closing, continuously.

    With it :func:`~ccm_opt.sim.replay.simulate` is the sensorless replay (``ideal``): the
    guidance law's detection signal ``|R - R_obstacle| - dd`` is located as an event
    (Sec. 3.2, Eq. 4.16).

    Examples
    --------
    >>> from ccm_opt.sim.sensors import PerfectSensor
    >>> s = PerfectSensor()
    >>> s.detects(s.generator(), [[70, 0, 0], [80, 0, 0]], [[30, 0, 0]] * 2, [[30, 0, 0]] * 2,
    ...           75.0).tolist()
    [True, False]
    """

    ideal = True
    rate = None

    def generator(self) -> np.random.Generator:
        """A generator that the perfect sensor never draws from (seed 0)."""
        return np.random.default_rng(0)

    def detects(
        self, generator, relative_position, relative_velocity, velocity, detection_distance
    ) -> np.ndarray:
        """``|r| <= dd`` and closing (``r . w > 0``), for each row."""
        r = np.asarray(relative_position, dtype=float)
        near = np.linalg.norm(r, axis=-1) <= detection_distance
        return near & _closing(r, np.asarray(relative_velocity, dtype=float))


@dataclass(frozen=True)
class Sensor:
    """A sensor with a range, a field of view, an update rate and measurement noise.

    Parameters
    ----------
    range : float
        Detection range [m], > 0: the measured range at or below it detects.
    field_of_view : float
        Full angle of the field of view [deg], in (0, 360], centred on the vehicle's velocity:
        the measured bearing (:func:`bearing_angle`) at most half of it detects (360: all
        round).
    rate : float or None
        Updates per second [Hz], > 0, at ``t = k / rate`` from ``t = 0``; None: continuous
        (then without noise).
    range_noise : float, default 0
        Standard deviation of the range measurement [m], >= 0.
    bearing_noise : float, default 0
        Standard deviation of the bearing measurement [deg], >= 0.
    seed : int, default 0
        Seed of ``numpy.random.default_rng`` for one replay: the same seed, the same replay.

    Raises
    ------
    InvalidParameterError
        For a value out of its range, naming the field; for noise without a rate.

    Notes
    -----
    At an update the true range ``|r|`` (``r = c - p``, the obstacle's centre where it is) and
    the true bearing ``beta = atan2(|v x r|, v . r)`` are measured as
    ``|r| + sigma_r z_1`` and ``beta + sigma_b z_2``, with ``z_1, z_2`` the next two standard
    normal draws of the replay's generator (range first, then bearing, update after update in
    time order; :meth:`measure`). The obstacle is detected when the measured range is at most
    ``range``, the measured bearing's magnitude at most ``field_of_view / 2`` (always for 360
    deg) and the vehicle is closing on it (``r . (v - u) > 0``, Eq. 4.16, without noise).

    Examples
    --------
    >>> from ccm_opt.sim.sensors import Sensor
    >>> s = Sensor(range=120.0, field_of_view=60.0, rate=10.0)
    >>> s.detects(s.generator(), [[100, 0, 0], [100, 100, 0]], [[30, 0, 0]] * 2,
    ...           [[30, 0, 0]] * 2, 75.0).tolist()
    [True, False]
    """

    range: float
    field_of_view: float
    rate: float | None
    range_noise: float = 0.0
    bearing_noise: float = 0.0
    seed: int = 0

    ideal = False

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "range", real_number("range", self.range, positive=True))
        fov = real_number("field_of_view", self.field_of_view, positive=True)
        if fov > 360.0:
            raise InvalidParameterError("field_of_view", fov, "must be in (0, 360] degrees")
        put(self, "field_of_view", fov)
        put(self, "rate", real_number("rate", self.rate, positive=True, allow_none=True))
        put(self, "range_noise", real_number("range_noise", self.range_noise, nonneg=True))
        put(self, "bearing_noise", real_number("bearing_noise", self.bearing_noise, nonneg=True))
        put(self, "seed", whole_number("seed", self.seed, minimum=0))
        if self.rate is None and (self.range_noise or self.bearing_noise):
            raise InvalidParameterError(
                "rate", None, "a noisy sensor needs a rate: its noise is drawn per update"
            )

    def generator(self) -> np.random.Generator:
        """``numpy.random.default_rng(seed)``: the draws of one replay."""
        return np.random.default_rng(self.seed)

    def measure(self, generator, relative_position, velocity) -> tuple[np.ndarray, np.ndarray]:
        """Measured range [m] and bearing [deg] of each row, drawing two normals per row.

        Parameters
        ----------
        generator : numpy.random.Generator
            The replay's generator; ``2 N`` standard normal draws, row by row, range first.
        relative_position, velocity : array_like (N, 3)
            ``r = c - p`` [m] and the vehicle's velocity [m/s].

        Returns
        -------
        range, bearing : ndarray (N,)
            ``|r| + range_noise z_1`` and ``bearing_angle(r, v) + bearing_noise z_2``.

        Examples
        --------
        >>> import numpy as np
        >>> from ccm_opt.sim.sensors import Sensor
        >>> s = Sensor(150.0, 360.0, 10.0, range_noise=2.0, seed=3)
        >>> z = np.random.default_rng(3).standard_normal(2)
        >>> r, _ = s.measure(s.generator(), [[100.0, 0, 0]], [[30.0, 0, 0]])
        >>> bool(r[0] == 100.0 + 2.0 * z[0])
        True
        """
        r = np.atleast_2d(np.asarray(relative_position, dtype=float))
        v = np.atleast_2d(np.asarray(velocity, dtype=float))
        z = generator.standard_normal((len(r), 2))
        rng = np.linalg.norm(r, axis=1) + self.range_noise * z[:, 0]
        return rng, bearing_angle(r, v) + self.bearing_noise * z[:, 1]

    def detects(
        self, generator, relative_position, relative_velocity, velocity, detection_distance
    ) -> np.ndarray:
        """Measured range within ``range``, bearing within the field of view, and closing.

        ``detection_distance`` (the scenario's ``dd``) is not used: the sensor's own range is.
        """
        r = np.atleast_2d(np.asarray(relative_position, dtype=float))
        rng, bearing = self.measure(generator, r, velocity)
        seen = rng <= self.range
        if self.field_of_view < 360.0:
            seen &= np.abs(bearing) <= 0.5 * self.field_of_view
        return seen & _closing(r, np.atleast_2d(np.asarray(relative_velocity, dtype=float)))

    def describe(self) -> str:
        """One line: range, field of view, rate and noise."""
        rate = "continuous" if self.rate is None else f"{self.rate:g} Hz"
        noise = ""
        if self.range_noise or self.bearing_noise:
            noise = f", noise {self.range_noise:g} m / {self.bearing_noise:g} deg"
        return f"range {self.range:g} m, field of view {self.field_of_view:g} deg, {rate}{noise}"
