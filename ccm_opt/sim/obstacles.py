"""The obstacle: a sphere and the motion model of its centre.

The guidance laws and the metrics read the obstacle's position through
:meth:`Obstacle.position` (and its velocity through :meth:`Obstacle.velocity`), never through
``center`` directly. :class:`Static` (the thesis's obstacle, Sec. 3.1: position known a priori,
at rest) is the only model so far. The metrics (closest approach, clearance) follow any motion
sample by sample; the CCM laws of Ch. 4-5 read the position where they decide (at detection
and at each switch) and hold it over a region, which is exact for a static obstacle; a law
that follows a moving obstacle within a region is a new :class:`~ccm_opt.sim.guidance.base.
Guidance`.

Adding a motion model
---------------------
Write a frozen dataclass with the methods of :class:`ObstacleMotion`: ``displacement(t)``,
the centre's offset from ``center`` at the times ``t`` (shape ``t.shape + (3,)``, zero at
``t = 0``), and ``velocity(t)``. Pass it as ``Obstacle(center, radius, motion=...)``; the
tests plug a minimal one into a replay.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .._validation import real_number, vector3
from ..errors import InvalidParameterError

__all__ = ["Obstacle", "ObstacleMotion", "Static"]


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
class Obstacle:
    """A spherical obstacle: its centre at ``t = 0``, its physical radius and its motion.

    Parameters
    ----------
    center : array_like, shape (3,)
        NED position of the centre at ``t = 0`` [m].
    radius : float, default 0
        Physical radius r_obstacle [m]; the avoidance zone ``r_sphere`` must exceed it.
    motion : ObstacleMotion, default Static()
        How the centre moves (the module notes say how to add a model).

    Examples
    --------
    >>> from ccm_opt.sim.obstacles import Obstacle
    >>> rock = Obstacle([150, 150, 10])
    >>> rock.center, rock.position(2.0).tolist()
    ((150.0, 150.0, 10.0), [150.0, 150.0, 10.0])
    """

    center: tuple[float, float, float]
    radius: float = 0.0
    motion: ObstacleMotion = field(default_factory=Static)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", vector3("obstacle.center", self.center))
        radius = real_number("obstacle.radius", self.radius, nonneg=True)
        object.__setattr__(self, "radius", radius)
        if not isinstance(self.motion, ObstacleMotion):
            raise InvalidParameterError(
                "obstacle.motion", self.motion, "must be an obstacle motion model (ObstacleMotion)"
            )
        try:  # scenarios are hashable (their sized radii are cached)
            hash(self.motion)
        except TypeError:
            raise InvalidParameterError(
                "obstacle.motion", self.motion, "must be hashable (a frozen dataclass)"
            ) from None

    def position(self, t) -> np.ndarray:
        """NED position of the centre at the times ``t`` [m], shape ``t.shape + (3,)``."""
        return np.asarray(self.center) + self.motion.displacement(np.asarray(t, dtype=float))

    def velocity(self, t) -> np.ndarray:
        """Velocity of the centre at the times ``t`` [m/s], shape ``t.shape + (3,)``."""
        return self.motion.velocity(np.asarray(t, dtype=float))
