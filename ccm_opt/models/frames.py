"""Directions of flight and avoidance in 3D, and the thesis's coupled angle rates (Ch. 5).

Two things live here, both below the guidance law in the data flow:

* The **flight frame** of a velocity: the commanded direction ``t``, the right of the heading
  and the up side of the elevation (the sides of the horizontal and vertical planes of
  Tables 1 and 2), defined for every direction of flight. For vertical flight the heading is
  undefined; it is taken as ``atan2(v_E, v_N)`` of the components as they are (0, North, when
  both vanish), so that "right" is then East.
* The **avoidance direction** ``n`` of the geometric 3D maneuver: a unit vector perpendicular
  to the velocity, which with it spans the plane of the three arcs. It is named by the
  scenario's ``avoidance`` (see :data:`AVOIDANCE`): ``"horizontal"`` (right of the heading),
  ``"vertical"`` (up side of the elevation), an angle about the velocity vector, a NED
  vector, or ``"away"``: away from the obstacle's offset from the commanded line, and, for an
  obstacle exactly on the path, the thesis's own choice (:func:`thesis_turn_direction`).
* :data:`thesis_rates`, Eqs. 5.1-5.3 with the thesis's two fixes, the one formula that both
  the thesis form of the simulator and the ``"away"`` choice evaluate.

Angle about the velocity vector
-------------------------------
An angle ``theta`` [rad] names ``n = cos(theta) up + sin(theta) right``: a bank angle of the
avoidance plane. ``theta = 0`` is the vertical plane turning up (Table 2), ``pi/2`` the
horizontal plane turning right (Table 1), ``-pi/2`` left, ``pi`` down.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .._casadi import doctests, scalar_call, symbolic
from .._validation import vector_norm
from ..errors import InvalidParameterError
from .kinematics import angle_state_rhs, body_to_ned, heading_elevation

__all__ = [
    "AVOIDANCE",
    "ZERO_ANGLE_TOL",
    "avoidance_direction",
    "away_angle",
    "flight_angles",
    "flight_frame",
    "parse_avoidance",
    "plane_angle",
    "thesis_rates",
    "thesis_rhs",
    "thesis_turn_direction",
    "zero_angles",
]

AVOIDANCE = ("horizontal", "vertical", "away", "optimal")
"""Named avoidance directions; a float (angle about the velocity, rad) or a NED 3-vector also
name one. ``"optimal"`` is the plane angle of least lateral energy, chosen by Ipopt for the
encounter (:func:`ccm_opt.optimize.direction.optimal_direction`, resolved by the geometric
law's plane of motion, not by :func:`avoidance_direction`)."""

ZERO_ANGLE_TOL = 1e-9
"""Angles [rad] within this of 0 count as the thesis's "0 deg" (its fix for tan(phi), Sec. 5.1)."""

_ON_PATH_TOL = 1e-9  # relative offset below which the obstacle is on the commanded path
_NO_TURN_TOL = 1e-9  # relative turn rate below which Eqs. 5.2-5.3 give no direction


def parse_avoidance(value):
    """Check and normalize an avoidance specification (the scenario's ``avoidance`` field).

    Parameters
    ----------
    value : str, float or array_like (3,)
        A name of :data:`AVOIDANCE`, an angle about the velocity vector [rad] (see the
        module notes), or a NED direction (projected perpendicular to the velocity by
        :func:`avoidance_direction`).

    Returns
    -------
    str, float or tuple of 3 float
        The same specification, as a plain str, float or tuple.

    Raises
    ------
    InvalidParameterError
        For an unknown name, a NaN or infinite angle, a vector that is not three finite
        numbers, or a zero-length vector (all naming ``avoidance``).

    Examples
    --------
    >>> from ccm_opt.models.frames import parse_avoidance
    >>> parse_avoidance("away"), parse_avoidance(0.5), parse_avoidance([0, 1, 0])
    ('away', 0.5, (0.0, 1.0, 0.0))
    """
    if isinstance(value, str):
        if value not in AVOIDANCE:
            raise InvalidParameterError(
                "avoidance", value, f"must be one of {list(AVOIDANCE)}, an angle or a vector"
            )
        return value
    if isinstance(value, bool):
        raise InvalidParameterError("avoidance", value, "must be a name, an angle or a vector")
    if isinstance(value, int | float | np.integer | np.floating):
        angle = float(value)
        if not math.isfinite(angle):
            raise InvalidParameterError("avoidance", value, "an angle must be finite")
        return angle
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            "avoidance", value, "must be a name, an angle [rad] or a NED vector"
        ) from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidParameterError("avoidance", value, "a vector must be three finite numbers")
    if not np.any(arr):
        raise InvalidParameterError("avoidance", value, "a zero-length avoidance direction")
    return tuple(float(x) + 0.0 for x in arr)


def flight_angles(velocity) -> tuple[float, float]:
    """Heading and elevation of a velocity, defined for every direction (Eqs. 3.4-3.5).

    Parameters
    ----------
    velocity : array_like (3,)
        NED velocity [m/s] (non-zero).

    Returns
    -------
    heading, elevation : float
        :data:`~ccm_opt.models.kinematics.heading_elevation` at one velocity, as floats
        [rad]: the heading is 0 when the flight is exactly vertical.

    Examples
    --------
    >>> from ccm_opt.models.frames import flight_angles
    >>> [round(a, 12) for a in flight_angles([0.0, 0.0, -30.0])]
    [0.0, 1.570796326795]
    """
    angles = scalar_call(heading_elevation, velocity)
    return angles["heading"], angles["elevation"]


def flight_frame(velocity) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Commanded direction, right of the heading and up side of the elevation (Eq. 3.8).

    Parameters
    ----------
    velocity : array_like (3,)
        NED velocity [m/s] (non-zero).

    Returns
    -------
    tangent : ndarray (3,)
        Unit velocity ``t``.
    right : ndarray (3,)
        :data:`~.kinematics.velocity_ned` at (heading + 90 deg, 0): horizontal, to the
        right of the heading; East for vertical flight (heading 0).
    up : ndarray (3,)
        :data:`~.kinematics.velocity_ned` of (heading, elevation + 90 deg): the up side
        of the vertical plane of the velocity, ``right x t``.

    Examples
    --------
    >>> from ccm_opt.models.frames import flight_frame
    >>> t, right, up = flight_frame([30.0, 0.0, 0.0])
    >>> right.tolist(), up.round(12).tolist()
    ([0.0, 1.0, 0.0], [0.0, 0.0, -1.0])
    """
    vel = np.asarray(velocity, dtype=float)
    dcm = np.reshape(scalar_call(body_to_ned, *flight_angles(vel))["matrix"], (3, 3), "F")
    tangent = vel / np.linalg.norm(vel)
    right, up = dcm[:, 1], -dcm[:, 2]  # the body y axis, and minus the body z axis
    return tangent, right + 0.0, up + 0.0  # + 0.0 turns -0.0 into 0.0


@symbolic(
    ["elevation", "heading", "speed", "curvature", "elevation_band", "unit_tan"],
    ["elevation_rate", "heading_rate"],
)
def thesis_rates(phi, mu, v, k, band, fix):
    """Elevation and heading rates of the thesis's 3D maneuver (Eqs. 5.2-5.3, Sec. 5.1).

    Parameters
    ----------
    elevation : float or array_like
        The thesis's vertical angle phi, positive nose-up [rad].
    heading : float or array_like
        The thesis's horizontal angle mu [rad].
    speed : float or array_like
        Speed V [m/s].
    curvature : float or array_like
        ``+-1 / R`` [1/m]: R the radius of the region (R2 in regions 1 and 3, R_sphere in
        region 2, Eq. 4.8), signed +1 in regions 1 and 3 and -1 in region 2; 0 in cruise.
    elevation_band : float or array_like
        Half-width of the band around +-90 deg [rad] (the thesis's second fix): inside it
        (``|cos(phi)| < sin(band)``), ``tan`` and ``cos`` of phi are evaluated at the edge of
        the band on phi's side (90 deg - band below 90 deg, 90 deg + band above it, and
        likewise at -90 deg); outside it, at phi. 0 disables it.
    unit_tan : float or array_like
        1 to feed 1 in place of ``tan(phi)`` (the thesis's first fix, for heading and
        elevation both 0 deg), 0 for Eq. 5.3 as written.

    Returns
    -------
    elevation_rate : float or ndarray
        ``phi_dot = V_N tan(phi) / R`` (Eq. 5.3) [rad/s].
    heading_rate : float or ndarray
        ``mu_dot = V_E / (R cos(phi))`` (Eq. 5.2) [rad/s].

    Notes
    -----
    Reading of the thesis: phi and mu are the elevation and heading of the velocity (Eq. 5.4
    integrates them), ``V_N`` and ``V_E`` its North and East components, rebuilt from the
    angles by the DCM of Eq. 4.14 (Eq. 5.5): ``V_N = V cos(phi) cos(mu)``,
    ``V_E = V cos(phi) sin(mu)``. Eq. 5.1 is the latitude rate of navigation on a sphere of
    radius R; Eq. 5.3 is the thesis's Cartesian replacement, with R read as the radius of the
    region's arc, the R of Eq. 4.7. Without the band these are ``V sin(phi) cos(mu) / R`` and
    ``V sin(mu) / R``: the velocity turns at ``(V/R) sqrt(sin^2 phi cos^2 mu +
    cos^2 phi sin^2 mu)``, at most V / R, and not at all when heading and elevation are both
    0 (hence the first fix) or at heading 180 deg in level flight (which the thesis does not
    fix).

    Examples
    --------
    >>> import math
    >>> from ccm_opt.models.frames import thesis_rates
    >>> rates = thesis_rates(math.radians(30), math.radians(60), 30.0, 1 / 75, 0.0, 0.0)
    >>> [round(r, 6) for r in rates]
    [0.1, 0.34641]
    """
    cos_phi, sin_phi = ca.cos(phi), ca.sin(phi)
    vn = v * cos_phi * ca.cos(mu)
    ve = v * cos_phi * ca.sin(mu)
    inside = ca.fabs(cos_phi) < ca.sin(band)
    cos_b = ca.if_else(inside, ca.if_else(cos_phi < 0, -1, 1) * ca.sin(band), cos_phi)
    sin_b = ca.if_else(inside, ca.if_else(sin_phi < 0, -1, 1) * ca.cos(band), sin_phi)
    tan_phi = ca.if_else(fix > 0.5, 1.0, sin_b / cos_b)
    return k * vn * tan_phi, k * ve / cos_b


@symbolic([("state", 6), ("parameters", 3)], [("rate", (6, 1))])
def thesis_rhs(x, par):
    """Right-hand side of the thesis form: position, then the angles of Eq. 5.4 (Ch. 5).

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[north, east, down, phi, mu, V]``: position [m], elevation and heading [rad] and
        speed [m/s].
    parameters : array_like, shape (..., 3)
        ``[curvature, elevation_band, unit_tan]`` as in :data:`thesis_rates`.

    Returns
    -------
    ndarray, shape (..., 6)
        ``[C(B, NED) [V 0 0], phi_dot, mu_dot, 0]``: the velocity of Eq. 5.5 (the DCM of
        Eq. 4.14 applied to the body velocity) and the rates of Eqs. 5.2-5.3.

    Examples
    --------
    >>> from ccm_opt.models.frames import thesis_rhs
    >>> thesis_rhs([0, 0, 0, 0, 0, 30.0], [1 / 75, 0.0, 1.0]).round(6).tolist()
    [30.0, 0.0, 0.0, 0.4, 0.0, 0.0]
    """
    phidot, mudot = thesis_rates.casadi(x[3], x[4], x[5], par[0], par[1], par[2])
    return angle_state_rhs.casadi(x, ca.vertcat(phidot, mudot))


def thesis_turn_direction(velocity, elevation_band: float = 0.0, unit_tan=None) -> np.ndarray:
    """Direction in which Eqs. 5.2-5.3 first turn the velocity (region 1), or zeros.

    Parameters
    ----------
    velocity : array_like (3,)
        NED velocity at detection [m/s].
    elevation_band : float, default 0
        As in :data:`thesis_rates`.
    unit_tan : bool, optional
        The thesis's first fix; default: on when heading and elevation are both 0 deg (within
        :data:`ZERO_ANGLE_TOL`).

    Returns
    -------
    ndarray (3,)
        Unit vector perpendicular to the velocity, ``phi_dot up + mu_dot cos(phi) right``
        normalized; zeros when the equations give no turn (relative rate below 1e-9: level
        flight heading South, or vertical flight inside the elevation band).

    Examples
    --------
    >>> import math
    >>> from ccm_opt.models.frames import thesis_turn_direction
    >>> from ccm_opt.models.kinematics import velocity_ned
    >>> n = thesis_turn_direction(velocity_ned(30.0, math.radians(60), math.radians(30)))
    >>> n.round(6).tolist()
    [-0.900641, 0.337411, -0.273861]
    >>> thesis_turn_direction([30.0, 0.0, 0.0]).tolist()  # the first fix: turn up
    [0.0, 0.0, -1.0]
    """
    vel = np.asarray(velocity, dtype=float)
    speed = float(np.linalg.norm(vel))
    chi, gamma = flight_angles(vel)
    if unit_tan is None:
        unit_tan = zero_angles(chi, gamma)
    phidot, mudot = thesis_rates(gamma, chi, speed, 1.0, elevation_band, float(unit_tan))
    _, right, up = flight_frame(vel)
    turn = phidot * up + mudot * math.cos(gamma) * right
    size = float(np.linalg.norm(turn))
    if not size > _NO_TURN_TOL * speed:
        return np.zeros(3)
    return turn / size + 0.0


def zero_angles(chi: float, gamma: float) -> bool:
    """Whether heading and elevation are both the thesis's "0 deg" (Sec. 5.1).

    Parameters
    ----------
    chi, gamma : float
        Heading and elevation [rad].

    Returns
    -------
    bool
        Both within :data:`ZERO_ANGLE_TOL` of 0 (the heading modulo 2 pi): where the thesis's
        first fix, 1 in place of tan(phi), applies.

    Examples
    --------
    >>> from ccm_opt.models.frames import zero_angles
    >>> zero_angles(0.0, 1e-12), zero_angles(0.1, 0.0)
    (True, False)
    """
    return abs(math.remainder(chi, 2 * math.pi)) <= ZERO_ANGLE_TOL and abs(gamma) <= ZERO_ANGLE_TOL


def avoidance_direction(velocity, avoidance, start=None, center=None) -> np.ndarray:
    """Unit avoidance direction ``n`` perpendicular to the velocity (the on-path side).

    Parameters
    ----------
    velocity : array_like (3,)
        Commanded NED velocity [m/s].
    avoidance : str, float or array_like (3,)
        As in :func:`parse_avoidance`.
    start, center : array_like (3,), optional
        A point of the commanded line and the obstacle center; needed by ``"away"``.

    Returns
    -------
    ndarray (3,)
        ``"horizontal"``: the right of the heading; ``"vertical"``: the up side; an angle
        ``theta``: ``cos(theta) up + sin(theta) right``; a vector: its part perpendicular to
        the velocity, normalized; ``"away"``: away from the obstacle's offset from the
        commanded line or, for an obstacle on the line (offset below 1e-9 of its distance),
        :func:`thesis_turn_direction` (up when that vanishes: the thesis's own fallback, "let
        the vehicle avoid the obstacle in elevation plane").

    Raises
    ------
    InvalidParameterError
        For a vector parallel to the velocity (no perpendicular part).

    Examples
    --------
    >>> import math
    >>> from ccm_opt.models.frames import avoidance_direction
    >>> (avoidance_direction([30.0, 0, 0], math.pi / 2).round(12) + 0.0).tolist()
    [0.0, 1.0, 0.0]
    >>> avoidance_direction([30.0, 0, 0], "away", [0, 0, 0], [100.0, -5.0, 0]).tolist()
    [0.0, 1.0, 0.0]
    """
    tangent, right, up = flight_frame(velocity)
    spec = parse_avoidance(avoidance)
    if spec == "horizontal":
        return right
    if spec == "vertical":
        return up
    if isinstance(spec, float):
        return math.cos(spec) * up + math.sin(spec) * right + 0.0
    if spec == "away":
        rel = np.asarray(center, dtype=float) - np.asarray(start, dtype=float)
        lateral = rel - (rel @ tangent) * tangent
        size = float(np.linalg.norm(lateral))
        if size > _ON_PATH_TOL * float(np.linalg.norm(rel)):
            return -lateral / size + 0.0
        n = thesis_turn_direction(velocity)
        return n if np.any(n) else up
    vec = np.asarray(spec, dtype=float)
    vec = vec / max(float(np.max(np.abs(vec))), np.finfo(float).tiny)  # scaled: no over/underflow
    perp = vec - (vec @ tangent) * tangent
    size = vector_norm(perp)
    if not size > 1e-9 * vector_norm(vec):
        raise InvalidParameterError(
            "avoidance", spec, "is parallel to the velocity: no avoidance direction"
        )
    return perp / size


def plane_angle(direction, right, up) -> float:
    """The angle about the velocity that names an avoidance direction (see the module notes).

    Parameters
    ----------
    direction : array_like (3,)
        Avoidance direction ``n``, perpendicular to the velocity.
    right, up : array_like (3,)
        The right and up sides of the flight frame (:func:`flight_frame`).

    Returns
    -------
    float
        ``theta = atan2(n . right, n . up)`` [rad], in ``[-pi, pi]``: the inverse of
        ``n = cos(theta) up + sin(theta) right`` (:func:`avoidance_direction` of an angle) for
        a unit ``n``; 0 turns up, ``pi/2`` right.

    Examples
    --------
    >>> import math
    >>> from ccm_opt.models.frames import flight_frame, plane_angle
    >>> _, right, up = flight_frame([30.0, 0.0, 0.0])
    >>> round(math.degrees(plane_angle([0.0, 1.0, 0.0], right, up)), 12)
    90.0
    """
    n = np.asarray(direction, dtype=float)
    return math.atan2(float(n @ right), float(n @ up))


def away_angle(offset, right, up) -> float:
    """The angle about the velocity of the ``"away"`` plane: away from the obstacle's offset.

    Parameters
    ----------
    offset : array_like (3,)
        The obstacle center's offset ``q`` from the commanded line (its part perpendicular to
        the velocity) [m], nonzero.
    right, up : array_like (3,)
        The right and up sides of the flight frame (:func:`flight_frame`).

    Returns
    -------
    float
        ``atan2(-q . right, -q . up)`` [rad]: the :func:`plane_angle` of ``-q``, the
        direction :func:`avoidance_direction` names ``"away"`` for an obstacle off the path.
        The middle of the half circle of planes that turn away from the obstacle.

    Examples
    --------
    >>> import math
    >>> from ccm_opt.models.frames import away_angle, flight_frame
    >>> _, right, up = flight_frame([30.0, 0.0, 0.0])
    >>> round(math.degrees(away_angle([0.0, -5.0, 0.0], right, up)), 12)  # obstacle on the left
    90.0
    """
    q = np.asarray(offset, dtype=float)
    return math.atan2(-float(q @ right), -float(q @ up))


__test__ = doctests(globals())
