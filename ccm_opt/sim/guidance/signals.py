"""The switching signals of the planar guidance law (Sec. 4.2).

The state functions whose zero crossings end the regions of the maneuver; the simulator
evaluates them, with their time derivatives, inside the same CasADi function as the
integrator (:mod:`ccm_opt.sim.replay`).
"""

from __future__ import annotations

import casadi as ca

from ..._casadi import doctests, symbolic
from ...models.kinematics import range_rate

__all__ = ["SIGNALS", "guidance_signals"]

SIGNALS = ("detection", "range_rate", "path_offset", "heading_offset")
"""Names of the outputs of :data:`guidance_signals`, in order."""


_SIGNAL_IN = [
    ("position", 3),
    ("velocity", 3),
    ("obstacle_center", 3),
    "detection_distance",
    ("path_origin", 3),
    ("avoid_direction", 3),
    "ell",
]


@symbolic(_SIGNAL_IN, list(SIGNALS))
def guidance_signals(pos, vel, obstacle, dd, origin, n, ell):
    """The state functions whose zero crossings switch the guidance regions (Sec. 4.2).

    Parameters
    ----------
    position, velocity : array_like, shape (..., 3)
        Vehicle NED position [m] and velocity [m/s].
    obstacle_center : array_like, shape (..., 3)
        Obstacle center [m].
    detection_distance : float or array_like
        Detection distance dd [m].
    path_origin : array_like, shape (..., 3)
        A point of the commanded trajectory (the start) [m].
    avoid_direction : array_like, shape (..., 3)
        Unit avoidance direction ``n``, perpendicular to the commanded path in the plane of
        the maneuver.
    ell : float or array_like
        Threshold distance from the path (Eq. 4.19) [m].

    Returns
    -------
    detection : float or ndarray
        ``|R - R_obstacle| - dd`` [m]: falls through 0 at detection (Sec. 3.2).
    range_rate : float or ndarray
        Rate of the distance to the center [m/s] (Eq. 4.16): rises through 0 at the tangent
        point of region 1 (the closest point of an arc tangent to the avoidance circle).
    path_offset : float or ndarray
        Distance from the commanded path towards ``n`` minus ``ell`` [m]: falls through 0 when
        region 2 ends (Eq. 4.19).
    heading_offset : float or ndarray
        Sine of the angle between the velocity and the commanded direction, positive towards
        ``n``: rises through 0 when region 3 regains the commanded heading (or elevation).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.signals import guidance_signals
    >>> origin, n = [0, 0, 0], [0, 1, 0]
    >>> sig = guidance_signals([0, 10, 0], [30, 0, 0], [100, 0, 0], 75.0, origin, n, 4.0)
    >>> [round(float(s), 4) for s in sig]
    [25.4988, -29.8511, 6.0, 0.0]
    """
    rel = pos - obstacle
    return (
        ca.norm_2(rel) - dd,
        range_rate.casadi(pos, vel, obstacle),
        ca.dot(pos - origin, n) - ell,
        ca.dot(vel, n) / ca.norm_2(vel),
    )


__test__ = doctests(globals())
