"""Intruder encounters by class: head-on, crossing at any angle, overtaking, a faster intruder.

An encounter is set up as a collision: the vehicle flies its commanded line at speed V, the
intruder flies a straight line at speed U, and both would reach the same point at the same
time (the collision point, ``lead_time`` after the start) unless the vehicle avoids. The
*crossing angle* is the angle between the intruder's velocity and the vehicle's: 0 for an
intruder ahead on the same course (the vehicle overtakes it, or it overtakes the vehicle when
faster), pi/2 for one crossing from the right, pi for head-on. A lateral ``miss`` displaces the
intruder's line perpendicular to the relative velocity, so that the straight flights miss by
that distance: a non-colliding course.

Notes
-----
With the vehicle at the origin flying north at V, ``v = (V, 0, 0)``, the intruder's velocity is
``u = U (cos theta, sin theta, 0)`` and the collision point ``P = v t_c``. The intruder starts
at ``c0 = P - u t_c + m n``, with ``n`` the horizontal unit vector perpendicular to the
relative velocity ``w = v - u`` and ``m`` the miss. The relative position is then
``c(t) - p(t) = c0 - w t`` and its closest approach is ``|m|`` at ``t_c``, with range
``t_c |w|`` at the start. The lead time defaults to the time the range closes by
``1.25 dd`` (the start is outside the detection range: the encounter begins in cruise).
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import real_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..sim.obstacles import Obstacle
from ..sim.scenario import Scenario
from ..sim.vehicles import Vehicle

__all__ = ["ENCOUNTER_CLASSES", "intruder_scenario"]

ENCOUNTER_CLASSES = {
    "head-on": math.pi,
    "crossing": math.pi / 2,
    "oblique": math.pi / 4,
    "overtaking": 0.0,
}
"""Crossing angles [rad] of the named encounter classes (a faster intruder is any class with
``intruder_speed > speed``)."""


def intruder_scenario(
    crossing_angle: float | str,
    intruder_speed: float,
    *,
    speed: float = 75.0,
    detection_distance: float = 600.0,
    r_sphere: float = 150.0,
    obstacle_radius: float = 50.0,
    a_max: float = 5 * G0,
    miss: float = 0.0,
    lead_time: float | None = None,
) -> Scenario:
    """A level encounter with an intruder on a collision (or given-miss) course.

    Parameters
    ----------
    crossing_angle : float or str
        Angle between the intruder's velocity and the vehicle's [rad], or a name of
        :data:`ENCOUNTER_CLASSES`.
    intruder_speed : float
        Intruder speed U [m/s] (0 gives the thesis's static obstacle on the path).
    speed : float, default 75
        Vehicle speed V [m/s].
    detection_distance : float, default 600
        Detection distance dd [m].
    r_sphere : float, default 150
        Avoidance radius to keep from the intruder's centre [m].
    obstacle_radius : float, default 50
        The intruder's physical radius [m].
    a_max : float, default 5 g
        The vehicle's lateral-acceleration limit [m/s^2].
    miss : float, default 0
        Miss distance of the straight flights [m] (0: a collision course).
    lead_time : float, optional
        Time from the start to the collision point [s]; default ``1.25 dd / |v - u|``.

    Returns
    -------
    Scenario
        Horizontal plane, the vehicle at the origin flying north, the intruder a
        :class:`~ccm_opt.sim.obstacles.ConstantVelocity` obstacle, named after the class.

    Raises
    ------
    InvalidParameterError
        For an unknown class name, non-finite or negative numbers, an intruder with the
        vehicle's own velocity (the range never closes), or a lead time that starts the
        vehicle inside the detection range.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> s = intruder_scenario("head-on", 25.0)
    >>> s.obstacle.velocity(0.0).round(6).tolist(), round(s.obstacle.center[0], 3)
    ([-25.0, 0.0, 0.0], 750.0)
    """
    if isinstance(crossing_angle, str):
        if crossing_angle not in ENCOUNTER_CLASSES:
            raise InvalidParameterError(
                "crossing_angle",
                crossing_angle,
                f"must be an angle or one of {list(ENCOUNTER_CLASSES)}",
            )
        name, theta = crossing_angle, ENCOUNTER_CLASSES[crossing_angle]
    else:
        theta = real_number("crossing_angle", crossing_angle)
        name = f"crossing {math.degrees(theta):g} deg"
    u_speed = real_number("intruder_speed", intruder_speed, nonneg=True)
    v_speed = real_number("speed", speed, positive=True)
    dd = real_number("detection_distance", detection_distance, positive=True)
    miss = real_number("miss", miss)
    v = np.array([v_speed, 0.0, 0.0])
    u = u_speed * np.array([math.cos(theta), math.sin(theta), 0.0])
    w = v - u
    closing = float(np.linalg.norm(w))
    if closing <= 1e-12 * v_speed:
        raise InvalidParameterError(
            "intruder_speed",
            intruder_speed,
            "with the vehicle's own velocity the range never closes",
        )
    t_c = real_number("lead_time", lead_time, positive=True, allow_none=True)
    if t_c is None:
        t_c = 1.25 * dd / closing
    start_range = math.hypot(t_c * closing, miss)
    if start_range <= dd:
        raise InvalidParameterError(
            "lead_time",
            t_c,
            f"starts the vehicle {start_range:g} m from the intruder, inside dd={dd:g} m",
        )
    n = np.array([-w[1], w[0], 0.0]) / closing  # horizontal, perpendicular to w
    c0 = v * t_c - u * t_c + miss * n
    intruder = Obstacle(c0, obstacle_radius, velocity=u)
    return Scenario(
        (0.0, 0.0, 0.0),
        tuple(v),
        intruder,
        r_sphere,
        dd,
        vehicle=Vehicle(a_max=a_max),
        name=f"intruder {name}, U {u_speed:g} m/s",
    )
