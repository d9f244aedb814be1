"""WGS-84 geodetic coordinates and a local NED frame about a reference point, through ECEF.

Encounter files give aircraft positions as latitude, longitude and altitude; ccm_opt flies in
a local North-East-Down frame in metres. The conversion goes through Earth-centred,
Earth-fixed (ECEF) coordinates on the WGS-84 ellipsoid and is written once, here, with its
inverse. Degrees appear at this edge only, with the unit in the name (``latitude_deg``);
altitudes are heights above the ellipsoid in metres.

Each function is a :class:`~ccm_opt._casadi.SymbolicFunction`, like every formula of the
package: the numeric call broadcasts over numpy arrays (a whole file of waypoints in one
call) and validates its inputs, and the same expression is available to CasADi (``.casadi``),
so an optimal trajectory or a sensor model written in geodetic coordinates differentiates
the very conversion the files were read with. Nothing in it is iterative (the inverse is
Heikkinen's closed form), so the symbolic form costs nothing a numpy version would save.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .._casadi import doctests, symbolic
from .._validation import real_array, within_interval
from ..errors import InvalidParameterError

__all__ = [
    "ALTITUDE_RANGE",
    "LOCAL_RANGE",
    "WGS84_A",
    "WGS84_F",
    "ecef_to_geodetic",
    "ecef_to_ned_rotation",
    "geodetic_to_ecef",
    "geodetic_to_ned",
    "ned_to_geodetic",
]

WGS84_A = 6378137.0
"""The WGS-84 semi-major axis (equatorial radius) [m]."""
WGS84_F = 1.0 / 298.257223563
"""The WGS-84 flattening."""

_B = WGS84_A * (1.0 - WGS84_F)  # semi-minor axis [m]
_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
_EP2 = _E2 / (1.0 - _E2)  # second eccentricity squared
_DEG = math.pi / 180.0

ALTITUDE_RANGE = (-1.0e5, 1.0e8)
"""Heights above the ellipsoid the conversions take [m]: from 100 km below it (the closed
form of the inverse fails only within about 50 km of the Earth's centre) to far beyond
geostationary orbit."""

LOCAL_RANGE = 1.0e6
"""The largest component of a local NED position :data:`ned_to_geodetic` takes [m]: a frame
tangent to the Earth 1000 km away from its origin is no longer local."""

_ECEF_NEAREST = 1.0e6  # [m] from the Earth's centre: where the closed-form inverse holds


def _latitude(name: str, value) -> None:
    within_interval(name, value, (-90.0, 90.0), unit="degrees")


def _longitude(name: str, value) -> None:
    within_interval(name, value, (-180.0, 180.0), unit="degrees")


def _altitude(name: str, value) -> None:
    within_interval(name, value, ALTITUDE_RANGE, unit="m")


def _local(name: str, value) -> None:
    within_interval(name, value, (-LOCAL_RANGE, LOCAL_RANGE), unit="m (LOCAL_RANGE)")


def _ecef(name: str, value) -> None:
    arr = real_array(name, value)
    within_interval(name, arr, (-math.inf, math.inf))
    far = np.linalg.norm(arr, axis=-1)
    if np.any(far < _ECEF_NEAREST):
        raise InvalidParameterError(
            name,
            arr.reshape(-1, 3)[np.argmin(far.ravel())].tolist(),
            f"must lie at least {_ECEF_NEAREST:g} m from the Earth's centre",
        )


_REFERENCE = [
    ("reference_latitude_deg", _latitude),
    ("reference_longitude_deg", _longitude),
    ("reference_altitude", _altitude),
]
_GEODETIC = {"latitude_deg": _latitude, "longitude_deg": _longitude, "altitude": _altitude}


def _ecef_of(lat, lon, h):
    """ECEF of a geodetic point, angles in radians (the builder shared by the functions)."""
    sl, cl = ca.sin(lat), ca.cos(lat)
    n = WGS84_A / ca.sqrt(1 - _E2 * sl**2)  # the prime vertical's radius of curvature
    return ca.vertcat(
        (n + h) * cl * ca.cos(lon), (n + h) * cl * ca.sin(lon), (n * (1 - _E2) + h) * sl
    )


def _rotation_of(lat, lon):
    """The ECEF-to-NED rotation at a point, angles in radians."""
    sl, cl, so, co = ca.sin(lat), ca.cos(lat), ca.sin(lon), ca.cos(lon)
    return ca.vertcat(
        ca.horzcat(-sl * co, -sl * so, cl),
        ca.horzcat(-so, co, 0),
        ca.horzcat(-cl * co, -cl * so, -sl),
    )


def _geodetic_of(p):
    """Latitude and longitude [rad] and height [m] of an ECEF point (Heikkinen 1982)."""
    x, y, z = p[0], p[1], p[2]
    a, b, e2 = WGS84_A, _B, _E2
    rho2 = x**2 + y**2
    rho = ca.sqrt(rho2)
    f = 54 * b**2 * z**2
    g = rho2 + (1 - e2) * z**2 - e2 * (a**2 - b**2)
    c = e2**2 * f * rho2 / g**3
    s = ca.power(1 + c + ca.sqrt(c**2 + 2 * c), 1.0 / 3.0)
    k = s + 1 + 1 / s
    pp = f / (3 * k**2 * g**2)
    q = ca.sqrt(1 + 2 * e2**2 * pp)
    r0 = -pp * e2 * rho / (1 + q) + ca.sqrt(
        ca.fmax(a**2 / 2 * (1 + 1 / q) - pp * (1 - e2) * z**2 / (q * (1 + q)) - pp * rho2 / 2, 0)
    )
    u = ca.sqrt((rho - e2 * r0) ** 2 + z**2)
    v = ca.sqrt((rho - e2 * r0) ** 2 + (1 - e2) * z**2)
    z0 = b**2 * z / (a * v)
    h = u * (1 - b**2 / (a * v))
    return ca.atan2(z + _EP2 * z0, rho), ca.atan2(y, x), h


@symbolic(["latitude_deg", "longitude_deg", "altitude"], [("ecef", (3, 1))], checks=_GEODETIC)
def geodetic_to_ecef(lat_deg, lon_deg, h):
    """Earth-centred, Earth-fixed coordinates of a WGS-84 geodetic point.

    Parameters
    ----------
    latitude_deg : float or array_like
        Geodetic latitude, within +-90 [deg].
    longitude_deg : float or array_like
        Longitude, within +-180 [deg], positive east.
    altitude : float or array_like
        Height above the ellipsoid [m], within :data:`ALTITUDE_RANGE`.

    Returns
    -------
    ndarray, shape (..., 3)
        ``[X, Y, Z]`` [m]: X towards (0, 0), Z towards the north pole.

    Notes
    -----
    With the prime vertical's radius of curvature ``N = a / sqrt(1 - e**2 sin(phi)**2)``
    (``a`` = :data:`WGS84_A`, ``e**2 = f (2 - f)``, ``f`` = :data:`WGS84_F`):
    ``X = (N + h) cos(phi) cos(lambda)``, ``Y = (N + h) cos(phi) sin(lambda)``,
    ``Z = (N (1 - e**2) + h) sin(phi)``. The normal to the ellipsoid at the point is the
    direction ``(cos(phi) cos(lambda), cos(phi) sin(lambda), sin(phi))``, and it meets the
    polar axis ``N`` from the surface; the ``(1 - e**2)`` is where it meets the equatorial
    plane instead (``N e**2`` from the centre).

    Examples
    --------
    >>> from ccm_opt.models.geodesy import geodetic_to_ecef
    >>> geodetic_to_ecef(0.0, 0.0, 0.0).tolist()
    [6378137.0, 0.0, 0.0]
    >>> round(float(geodetic_to_ecef(90.0, 0.0, 0.0)[2]), 4)  # the semi-minor axis
    6356752.3142
    """
    return _ecef_of(lat_deg * _DEG, lon_deg * _DEG, h)


@symbolic([("ecef", 3)], ["latitude_deg", "longitude_deg", "altitude"], checks={"ecef": _ecef})
def ecef_to_geodetic(p):
    """The WGS-84 latitude, longitude and height of an ECEF point (closed form).

    Parameters
    ----------
    ecef : array_like, shape (..., 3)
        ``[X, Y, Z]`` [m], at least 1000 km from the Earth's centre.

    Returns
    -------
    latitude_deg : float or ndarray
        Geodetic latitude [deg].
    longitude_deg : float or ndarray
        Longitude, in (-180, 180] [deg].
    altitude : float or ndarray
        Height above the ellipsoid [m].

    Notes
    -----
    Heikkinen's exact solution (1982, in the form of Zhu 1993): with ``rho = sqrt(X**2 +
    Y**2)`` the latitude solves a quartic, reduced to one cube root and square roots:
    ``F = 54 b**2 Z**2``, ``G = rho**2 + (1 - e**2) Z**2 - e**2 (a**2 - b**2)``,
    ``c = e**4 F rho**2 / G**3``, ``s = (1 + c + sqrt(c**2 + 2 c))**(1/3)``,
    ``P = F / (3 (s + 1 + 1/s)**2 G**2)``, ``Q = sqrt(1 + 2 e**4 P)``,
    ``r0 = -P e**2 rho / (1 + Q) + sqrt(a**2 (1 + 1/Q) / 2 - P (1 - e**2) Z**2 / (Q (1 + Q))
    - P rho**2 / 2)``, ``U = sqrt((rho - e**2 r0)**2 + Z**2)``,
    ``V = sqrt((rho - e**2 r0)**2 + (1 - e**2) Z**2)``, ``z0 = b**2 Z / (a V)``; then
    ``h = U (1 - b**2 / (a V))``, ``phi = atan2(Z + e'**2 z0, rho)`` and
    ``lambda = atan2(Y, X)``. It holds wherever ``G > 0``, i.e. outside about 50 km of the
    centre; the tests check it against :data:`geodetic_to_ecef` to 1e-9 deg and 1e-6 m.

    Examples
    --------
    >>> from ccm_opt.models.geodesy import ecef_to_geodetic
    >>> [round(float(x), 9) for x in ecef_to_geodetic([0.0, 6378137.0 + 100.0, 0.0])]
    [0.0, 90.0, 100.0]
    """
    lat, lon, h = _geodetic_of(p)
    return lat / _DEG, lon / _DEG, h


@symbolic(
    ["reference_latitude_deg", "reference_longitude_deg"],
    [("matrix", (3, 3))],
    checks=dict(_REFERENCE[:2]),
)
def ecef_to_ned_rotation(lat_deg, lon_deg):
    """The rotation from ECEF axes to the local North-East-Down axes at a point.

    Parameters
    ----------
    reference_latitude_deg : float or array_like
        Geodetic latitude of the frame's origin [deg].
    reference_longitude_deg : float or array_like
        Its longitude [deg].

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``C`` with ``ned = C @ (ecef - ecef_origin)``; its rows are the north, east and down
        unit vectors in ECEF. It also turns an ECEF velocity into NED.

    Notes
    -----
    At latitude ``phi`` and longitude ``lambda`` the up direction (the ellipsoid's normal)
    is ``(cos(phi) cos(lambda), cos(phi) sin(lambda), sin(phi))``, east is
    ``(-sin(lambda), cos(lambda), 0)`` (the derivative along the parallel, normalised) and
    north is their cross product ``up x east``,
    ``(-sin(phi) cos(lambda), -sin(phi) sin(lambda), cos(phi))``; down is ``-up``. It is the
    product of a rotation by ``lambda`` about Z and by ``-(phi + 90 deg)`` about the new Y.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.geodesy import ecef_to_ned_rotation
    >>> np.round(ecef_to_ned_rotation(0.0, 0.0), 12) + 0.0
    array([[ 0.,  0.,  1.],
           [ 0.,  1.,  0.],
           [-1.,  0.,  0.]])
    """
    return _rotation_of(lat_deg * _DEG, lon_deg * _DEG)


@symbolic(
    ["latitude_deg", "longitude_deg", "altitude", *(n for n, _ in _REFERENCE)],
    [("ned", (3, 1))],
    checks={**_GEODETIC, **dict(_REFERENCE)},
)
def geodetic_to_ned(lat_deg, lon_deg, h, lat0_deg, lon0_deg, h0):
    """A WGS-84 geodetic point in the local NED frame of a reference point.

    Parameters
    ----------
    latitude_deg : float or array_like
        Geodetic latitude of the point [deg].
    longitude_deg : float or array_like
        Its longitude [deg].
    altitude : float or array_like
        Its height above the ellipsoid [m].
    reference_latitude_deg : float or array_like
        Latitude of the frame's origin [deg].
    reference_longitude_deg : float or array_like
        Longitude of the frame's origin [deg].
    reference_altitude : float or array_like
        Height of the frame's origin [m].

    Returns
    -------
    ndarray, shape (..., 3)
        ``[north, east, down]`` [m]: the frame is tangent to the ellipsoid's normal at the
        origin (down along the normal), not a map projection.

    Notes
    -----
    ``ned = C(phi0, lambda0) (ECEF(phi, lambda, h) - ECEF(phi0, lambda0, h0))`` with ``C``
    of :data:`ecef_to_ned_rotation` and ECEF of :data:`geodetic_to_ecef`. The difference of
    two ECEF vectors of about 6.4e6 m loses nothing that matters: their spacing is 1e-9 m.
    Over tens of kilometres the down axis departs from the local vertical (a point 50 km
    north on the ellipsoid is about 196 m "below" the origin's horizontal plane):
    the frame is Cartesian, as the flight's equations need.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.geodesy import geodetic_to_ned
    >>> ned = geodetic_to_ned(45.001, 7.0, 300.0, 45.0, 7.0, 100.0)
    >>> (np.round(ned, 3) + 0.0).tolist()  # 0.001 deg north, 200 m up
    [111.137, 0.0, -199.999]
    """
    d = _ecef_of(lat_deg * _DEG, lon_deg * _DEG, h) - _ecef_of(
        lat0_deg * _DEG, lon0_deg * _DEG, h0
    )
    return _rotation_of(lat0_deg * _DEG, lon0_deg * _DEG) @ d


@symbolic(
    [("ned", 3), *(n for n, _ in _REFERENCE)],
    ["latitude_deg", "longitude_deg", "altitude"],
    checks={"ned": _local, **dict(_REFERENCE)},
)
def ned_to_geodetic(ned, lat0_deg, lon0_deg, h0):
    """The WGS-84 latitude, longitude and height of a point of a local NED frame.

    Parameters
    ----------
    ned : array_like, shape (..., 3)
        ``[north, east, down]`` [m], each within :data:`LOCAL_RANGE`.
    reference_latitude_deg : float or array_like
        Latitude of the frame's origin [deg].
    reference_longitude_deg : float or array_like
        Longitude of the frame's origin [deg].
    reference_altitude : float or array_like
        Height of the frame's origin [m].

    Returns
    -------
    latitude_deg : float or ndarray
        Geodetic latitude [deg].
    longitude_deg : float or ndarray
        Longitude, in (-180, 180] [deg].
    altitude : float or ndarray
        Height above the ellipsoid [m].

    Notes
    -----
    The inverse of :data:`geodetic_to_ned`: ``ECEF = ECEF(phi0, lambda0, h0) + C**T ned``
    (``C`` is a rotation, so its inverse is its transpose), then
    :data:`ecef_to_geodetic`.

    Examples
    --------
    >>> from ccm_opt.models.geodesy import geodetic_to_ned, ned_to_geodetic
    >>> ned = geodetic_to_ned(45.001, 7.0, 300.0, 45.0, 7.0, 100.0)
    >>> lat, lon, h = ned_to_geodetic(ned, 45.0, 7.0, 100.0)
    >>> round(lat, 12), round(lon, 12), round(h, 6)
    (45.001, 7.0, 300.0)
    """
    lat0, lon0 = lat0_deg * _DEG, lon0_deg * _DEG
    p = _ecef_of(lat0, lon0, h0) + _rotation_of(lat0, lon0).T @ ned
    lat, lon, h = _geodetic_of(p)
    return lat / _DEG, lon / _DEG, h


__test__ = doctests(globals())
