"""Kinematics of the 3-DOF point mass in the NED frame (thesis Ch. 3 and Sec. 4.2).

Frame and sign convention
-------------------------
Positions and velocities are in North-East-Down (NED). The heading ``chi`` is measured from
North towards East; the elevation ``gamma`` is positive nose-up. The body-to-NED matrix of
Eq. 3.7 maps the body velocity ``[V, 0, 0]`` to ``w = -V sin(gamma)``, so climbing flight has
a negative down-velocity. Eq. 3.4 as printed (``gamma = asin(w / |V|)``) has the opposite sign;
ccm_opt follows the matrix, and :data:`heading_elevation` inverts it exactly.

Each function is a :class:`~ccm_opt._casadi.SymbolicFunction`: call it with floats or numpy
arrays (they broadcast), or use ``.casadi`` inside CasADi expressions.
"""

from __future__ import annotations

import casadi as ca

from .._casadi import doctests, symbolic

__all__ = [
    "angle_between",
    "angle_state_rhs",
    "body_to_ned",
    "heading_elevation",
    "path_curvature",
    "point_mass_rhs",
    "range_rate",
    "rotate_about_axis",
    "rotation_elevation",
    "rotation_heading",
    "turn_acceleration",
    "turn_rate_vector",
    "velocity_ned",
]


@symbolic(["heading"], [("matrix", (3, 3))])
def rotation_heading(chi):
    """Rotation about the down axis by the heading, ``C(3, chi)`` (Eq. 4.9).

    Parameters
    ----------
    heading : float or array_like
        Heading angle chi [rad].

    Returns
    -------
    ndarray, shape (..., 3, 3)
        The rotation matrix; ``C @ v`` turns a horizontal vector by ``chi`` towards East.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.kinematics import rotation_heading
    >>> np.round(rotation_heading(np.pi / 2) @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    """
    c, s = ca.cos(chi), ca.sin(chi)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


@symbolic(["elevation"], [("matrix", (3, 3))])
def rotation_elevation(gamma):
    """Rotation about the body's lateral axis by the elevation, ``C(2, gamma)`` (Eq. 4.11).

    Parameters
    ----------
    elevation : float or array_like
        Elevation angle gamma [rad], positive nose-up.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        The rotation matrix; it maps North ``[1, 0, 0]`` to ``[cos g, 0, -sin g]`` (up is -z).

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.kinematics import rotation_elevation
    >>> np.round(rotation_elevation(np.pi / 2) @ [1.0, 0.0, 0.0], 12) + 0.0
    array([ 0.,  0., -1.])
    """
    c, s = ca.cos(gamma), ca.sin(gamma)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


@symbolic(["heading", "elevation"], [("matrix", (3, 3))])
def body_to_ned(chi, gamma):
    """Body-to-NED direction cosine matrix ``C(B, NED)`` (Eqs. 3.7 and 4.14).

    Parameters
    ----------
    heading : float or array_like
        Heading chi [rad].
    elevation : float or array_like
        Elevation gamma [rad], positive nose-up.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``C(3, chi) @ C(2, gamma)``, the matrix printed in Eqs. 3.7 and 4.14.

    Notes
    -----
    Eq. 4.13 writes the product as ``C(2, gamma) * C(3, chi)``, but the matrix the thesis
    prints (3.7, 4.14) is ``C(3, chi) @ C(2, gamma)``; ccm_opt uses the printed matrix.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.kinematics import body_to_ned
    >>> body_to_ned(0.3, 0.2).shape
    (3, 3)
    """
    return rotation_heading.casadi(chi) @ rotation_elevation.casadi(gamma)


@symbolic(["speed", "heading", "elevation"], [("velocity", (3, 1))])
def velocity_ned(speed, chi, gamma):
    """NED velocity of a vehicle flying at ``speed`` along ``(heading, elevation)`` (Eq. 3.8).

    Parameters
    ----------
    speed : float or array_like
        Speed V [m/s].
    heading, elevation : float or array_like
        Heading chi and elevation gamma [rad].

    Returns
    -------
    ndarray, shape (..., 3)
        ``C(B, NED) @ [V, 0, 0]`` = ``V [cos g cos chi, cos g sin chi, -sin g]`` [m/s].

    Examples
    --------
    >>> from ccm_opt.models.kinematics import velocity_ned
    >>> velocity_ned(30.0, 0.0, 0.0)
    array([30.,  0.,  0.])
    """
    return body_to_ned.casadi(chi, gamma) @ ca.vertcat(speed, 0, 0)


@symbolic([("velocity", 3)], ["heading", "elevation"])
def heading_elevation(vel):
    """Heading and elevation of a NED velocity vector (Eqs. 3.4-3.5).

    Parameters
    ----------
    velocity : array_like, shape (..., 3)
        NED velocity ``[u, v, w]`` [m/s].

    Returns
    -------
    heading : float or ndarray
        ``chi = atan2(v, u)`` [rad] (Eq. 3.5 with the quadrant resolved); 0 for vertical
        flight, where the heading is undefined.
    elevation : float or ndarray
        ``gamma = atan2(-w, hypot(u, v))`` [rad], positive nose-up: the ``asin(-w / |V|)``
        that inverts Eq. 3.8, written so that it stays finite at +-90 deg, where
        ``|w| / |V|`` may exceed 1 by an ulp. Eq. 3.4 prints ``asin(w / |V|)``; see the module
        notes for the sign.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.kinematics import heading_elevation
    >>> chi, gamma = heading_elevation([30.0, 30.0, 0.0])
    >>> round(float(np.degrees(chi)), 9), round(float(np.degrees(gamma)), 9)
    (45.0, 0.0)
    """
    u, v, w = vel[0], vel[1], vel[2]
    return ca.atan2(v, u), ca.atan2(-w, ca.sqrt(u**2 + v**2))


@symbolic([("position", 3), ("velocity", 3), ("acceleration", 3)], [("rate", (6, 1))])
def point_mass_rhs(pos, vel, acc):
    """Right-hand side of the 3-DOF point-mass kinematics (Eqs. 3.1-3.3).

    Parameters
    ----------
    position : array_like, shape (..., 3)
        NED position R [m] (Eq. 3.1); it does not enter the rates but is part of the state.
    velocity : array_like, shape (..., 3)
        NED velocity V [m/s].
    acceleration : array_like, shape (..., 3)
        Commanded NED acceleration a [m/s^2].

    Returns
    -------
    ndarray, shape (..., 6)
        ``[dR/dt, dV/dt] = [V, a]`` (Eqs. 3.2-3.3).

    Examples
    --------
    >>> from ccm_opt.models.kinematics import point_mass_rhs
    >>> point_mass_rhs([0, 0, 0], [1, 2, 3], [0, 0, 9.8])
    array([1. , 2. , 3. , 0. , 0. , 9.8])
    """
    del pos  # part of the state, absent from the rates
    return ca.vertcat(vel, acc)


@symbolic([("first", 3), ("second", 3)], ["angle"])
def angle_between(a, b):
    """Angle between two vectors, from its sine and cosine.

    Parameters
    ----------
    first, second : array_like, shape (..., 3)
        The two vectors (any lengths; a velocity and a direction, say).

    Returns
    -------
    float or ndarray
        ``atan2(|a x b|, a . b)`` [rad], in ``[0, pi]``: 0 for parallel vectors, pi for
        opposite ones, and 0 when either is zero.

    Notes
    -----
    ``|a x b| = |a| |b| sin(angle)`` and ``a . b = |a| |b| cos(angle)``: the atan2 of the two
    keeps full precision at every angle, where ``acos`` of the cosine cannot resolve an angle
    below about 1.5e-8 rad (nor one near pi). It measures a heading error against the
    commanded direction (Sec. 5.1's settling, the metrics) and the bearing of the line of
    sight (Eq. 4.16's geometry, the sensor's field of view).

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.kinematics import angle_between
    >>> round(float(np.degrees(angle_between([30.0, 0.0, 0.0], [100.0, 100.0, 0.0]))), 12)
    45.0
    """
    return ca.atan2(ca.norm_2(ca.cross(a, b)), ca.dot(a, b))


@symbolic([("position", 3), ("velocity", 3), ("obstacle_center", 3)], ["range_rate"])
def range_rate(pos, vel, obstacle):
    """Rate of change of the distance to the obstacle center: the closing test of Eq. 4.16.

    Parameters
    ----------
    position, velocity : array_like, shape (..., 3)
        Vehicle NED position [m] and velocity [m/s].
    obstacle_center : array_like, shape (..., 3)
        Obstacle center [m].

    Returns
    -------
    float or ndarray
        ``(R - R_obstacle) . V / |R - R_obstacle|`` [m/s]. The vehicle is closing on the
        obstacle when it is negative: Eq. 4.16's condition that the relative position and the
        velocity point against each other.

    Examples
    --------
    >>> from ccm_opt.models.kinematics import range_rate
    >>> range_rate([0, 0, 0], [30, 0, 0], [100, 0, 0])
    -30.0
    """
    rel = pos - obstacle
    return ca.dot(rel, vel) / ca.norm_2(rel)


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
    >>> from ccm_opt.models.kinematics import turn_acceleration
    >>> turn_acceleration([30.0, 0.0, 0.0], [0.0, 0.0, 0.6])
    array([ 0., 18.,  0.])
    """
    return ca.cross(omega, vel)


@symbolic([("velocity", 3), ("acceleration", 3), "speed_squared"], [("turn_rate", (3, 1))])
def turn_rate_vector(vel, acc, v2):
    """Turn-rate vector of an acceleration: the inverse of :data:`turn_acceleration` (Eq. 3.6).

    Parameters
    ----------
    velocity : array_like, shape (..., 3)
        NED velocity v [m/s].
    acceleration : array_like, shape (..., 3)
        NED acceleration a [m/s^2].
    speed_squared : float or array_like
        ``V**2`` [m^2/s^2]: ``|v|**2``, or the square of the commanded speed the path is
        flown at.

    Returns
    -------
    ndarray, shape (..., 3)
        ``omega = v x a / V**2`` [rad/s]. For ``a`` perpendicular to ``v`` and
        ``V = |v|``, ``omega x v = a``: the velocity turns about ``omega`` at
        ``|omega| = |a| / V = V / rho`` (Eqs. 3.6, 4.7); a part of ``a`` along ``v`` (a
        speed change) gives no turn.

    Examples
    --------
    >>> from ccm_opt.models.kinematics import turn_rate_vector
    >>> turn_rate_vector([30.0, 0.0, 0.0], [0.0, 18.0, 0.0], 900.0)
    array([0. , 0. , 0.6])
    """
    return ca.cross(vel, acc) / v2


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
    >>> from ccm_opt.models.kinematics import rotate_about_axis
    >>> np.round(rotate_about_axis([30.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2), 12) + 0.0
    array([ 0., 30.,  0.])
    """
    c, s = ca.cos(angle), ca.sin(angle)
    return vec * c + ca.cross(axis, vec) * s + axis * ca.dot(axis, vec) * (1 - c)


@symbolic(
    [("slope", 2), ("second_derivative", 2)],
    [("curvature", (3, 1)), "curvature_squared", "arc_rate"],
)
def path_curvature(p, u):
    """Curvature of a path written as cross-track offsets along a straight line.

    Parameters
    ----------
    slope : array_like, shape (..., 2)
        ``y'(x)``: the derivatives of the two cross-track offsets along the track.
    second_derivative : array_like, shape (..., 2)
        ``y''(x)``. A planar path has zeros in its second components.

    Returns
    -------
    curvature : ndarray, shape (..., 3)
        The curvature vector ``kappa n`` in the line's frame (along-track first) [1/m]; the
        lateral acceleration at speed V is ``V**2`` times it (Eq. 3.6 with ``rho = 1/kappa``).
    curvature_squared : float or ndarray
        ``kappa**2`` [1/m^2].
    arc_rate : float or ndarray
        ``|r'| = ds/dx``, arc length per unit of track.

    Notes
    -----
    With ``r(x) = (x, y(x))``, ``r' = (1, y')`` and ``r'' = (0, y'')``, the unit tangent is
    ``t = r' / |r'|`` and the curvature vector is the part of ``r''`` normal to it, divided by
    ``|r'|**2``: ``kappa n = (r'' - (r''.t) t) / |r'|**2``, whose square norm is
    ``(|r'|**2 |r''|**2 - (r'.r'')**2) / |r'|**6``. The optimal avoidance trajectory
    (:mod:`ccm_opt.ocp`) is transcribed in this form.

    Examples
    --------
    >>> from ccm_opt.models.kinematics import path_curvature
    >>> k, k2, rate = path_curvature([0.0, 0.0], [0.01, 0.0])  # at the top of y = x**2 / 200
    >>> k.tolist(), round(k2, 8), rate
    ([0.0, 0.01, 0.0], 0.0001, 1.0)
    """
    d1 = ca.vertcat(1, p)
    d2 = ca.vertcat(0, u)
    rate_sq = ca.sumsqr(d1)
    kappa = (d2 - d1 * ca.dot(d2, d1) / rate_sq) / rate_sq
    squared = (rate_sq * ca.sumsqr(u) - ca.dot(p, u) ** 2) / rate_sq**3
    return kappa, squared, ca.sqrt(rate_sq)


@symbolic([("state", 6), ("angle_rates", 2)], [("rate", (6, 1))])
def angle_state_rhs(x, rates):
    """Right-hand side of the point mass in the angle state of the thesis's 3D form (Eqs. 5.4-5.5).

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[north, east, down, phi, mu, V]``: position [m], elevation and heading [rad], speed
        [m/s].
    angle_rates : array_like, shape (..., 2)
        ``[phi_dot, mu_dot]`` [rad/s].

    Returns
    -------
    ndarray, shape (..., 6)
        ``[C(B, NED) [V 0 0], phi_dot, mu_dot, 0]``: the position moves with the velocity of
        Eq. 5.5 (:data:`velocity_ned`), the angles at the given rates (Eq. 5.4), the speed is
        constant.

    Examples
    --------
    >>> from ccm_opt.models.kinematics import angle_state_rhs
    >>> (angle_state_rhs([0, 0, 0, 0, 0, 30.0], [0.4, 0.0]) + 0.0).tolist()
    [30.0, 0.0, 0.0, 0.4, 0.0, 0.0]
    """
    phi, mu, v = x[3], x[4], x[5]
    return ca.vertcat(velocity_ned.casadi(v, mu, phi), rates[0], rates[1], 0)


__test__ = doctests(globals())
