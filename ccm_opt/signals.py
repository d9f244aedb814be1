"""The turn kinematics and switching signals of the planar guidance law (Secs. 4.1-4.2).

The symbolic functions the simulator integrates and evaluates: the acceleration that turns the
velocity at a turn-rate vector (Eqs. 3.6, 4.7), the right-hand side it gives the point-mass
kinematics, the state functions whose zero crossings end the regions, and Rodrigues'
rotation. They are re-exported by :mod:`ccm_opt.guidance`, where the state machine that uses
them lives; import them from there.
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np

from ._symbolic import doctests, symbolic
from .kinematics import point_mass_rhs, range_rate

__all__ = [
    "SIGNALS",
    "guidance_signals",
    "planar_rhs",
    "rotate_about_axis",
    "turn_acceleration",
]

SIGNALS = ("detection", "range_rate", "path_offset", "heading_offset")
"""Names of the outputs of :data:`guidance_signals`, in order."""

_LOCAL = threading.local()  # per-thread CasADi buffers: a buffer is not re-entrant


def _scalar_call(fn, *args) -> list:
    """Evaluate a symbolic function at one point straight through its CasADi function.

    The broadcasting call of :class:`~ccm_opt._symbolic.SymbolicFunction` is built for arrays;
    the guidance law evaluates single points, once per switch, where converting arguments to
    CasADi matrices would dominate. This evaluates the same CasADi function through a
    preallocated buffer: same function, same formula. Vector outputs come back as arrays,
    scalars as floats.
    """
    cache = getattr(_LOCAL, "buffers", None)
    if cache is None:
        cache = _LOCAL.buffers = {}
    entry = cache.get(fn.name)
    if entry is None:
        f = fn.casadi
        ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        buf, run = f.buffer()
        for i, arr in enumerate(ins):
            buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate(outs):
            buf.set_res(i, memoryview(arr))
        entry = cache[fn.name] = (f, buf, run, ins, outs)
    _, _, run, ins, outs = entry
    for arr, value in zip(ins, args, strict=True):
        arr[:] = value
    run()
    return [o.copy() if o.size > 1 else float(o[0]) for o in outs]


@symbolic([("velocity", 3), ("turn_rate", 3)], [("acceleration", (3, 1))])
def turn_acceleration(vel, omega):
    """Acceleration that turns the velocity at the turn-rate vector ``omega`` (Eqs. 3.6, 4.7).

    Parameters
    ----------
    velocity : array_like, shape (..., 3)
        NED velocity [m/s].
    turn_rate : array_like, shape (..., 3)
        Turn-rate vector [rad/s]: the velocity rotates about ``omega`` at ``|omega|``.

    Returns
    -------
    ndarray, shape (..., 3)
        ``omega x v`` [m/s^2]; for ``omega`` normal to ``v`` its norm is
        ``|omega| V = V**2 / rho``, the lateral acceleration of Eq. 3.6 with
        ``rho = V / |omega|`` (Eq. 4.7). It keeps the speed constant.

    Examples
    --------
    >>> from ccm_opt.guidance import turn_acceleration
    >>> turn_acceleration([30.0, 0.0, 0.0], [0.0, 0.0, 0.6])
    array([ 0., 18.,  0.])
    """
    return ca.cross(omega, vel)


@symbolic([("state", 6), ("turn_rate", 3)], [("rate", (6, 1))])
def planar_rhs(x, omega):
    """Right-hand side of the kinematics under the guidance law's turn (Eqs. 3.1-3.3, 4.7).

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[position, velocity]`` in NED [m, m/s].
    turn_rate : array_like, shape (..., 3)
        Turn-rate vector of the current region (zero in cruise) [rad/s].

    Returns
    -------
    ndarray, shape (..., 6)
        ``[v, omega x v]``: :data:`~ccm_opt.kinematics.point_mass_rhs` with the acceleration of
        :data:`turn_acceleration`.

    Examples
    --------
    >>> from ccm_opt.guidance import planar_rhs
    >>> planar_rhs([0, 0, 0, 30, 0, 0], [0, 0, 0.6])
    array([30.,  0.,  0.,  0., 18.,  0.])
    """
    vel = x[3:6]
    return point_mass_rhs.casadi(x[0:3], vel, turn_acceleration.casadi(vel, omega))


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
        Obstacle centre [m].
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
        Rate of the distance to the centre [m/s] (Eq. 4.16): rises through 0 at the tangent
        point of region 1 (the closest point of an arc tangent to the avoidance circle).
    path_offset : float or ndarray
        Distance from the commanded path towards ``n`` minus ``ell`` [m]: falls through 0 when
        region 2 ends (Eq. 4.19).
    heading_offset : float or ndarray
        Sine of the angle between the velocity and the commanded direction, positive towards
        ``n``: rises through 0 when region 3 regains the commanded heading (or elevation).

    Examples
    --------
    >>> from ccm_opt.guidance import guidance_signals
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


@symbolic([("vector", 3), ("axis", 3), "angle"], [("rotated", (3, 1))])
def rotate_about_axis(vec, axis, angle):
    """Rotate a vector about a unit axis by an angle (Rodrigues' formula).

    Parameters
    ----------
    vector : array_like, shape (..., 3)
        Vector to rotate.
    axis : array_like, shape (..., 3)
        Unit rotation axis (the plane normal ``b``).
    angle : float or array_like
        Angle [rad], right-handed about ``axis``.

    Returns
    -------
    ndarray, shape (..., 3)
        ``v cos a + (k x v) sin a + k (k . v)(1 - cos a)``. About the down axis this is
        ``C(3, angle) @ v`` of Eq. 4.9; it is how the sharp turn jumps the heading by alpha.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.guidance import rotate_about_axis
    >>> np.round(rotate_about_axis([30.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2), 12) + 0.0
    array([ 0., 30.,  0.])
    """
    c, s = ca.cos(angle), ca.sin(angle)
    return vec * c + ca.cross(axis, vec) * s + axis * ca.dot(axis, vec) * (1 - c)


__test__ = doctests(globals())
