"""WGS-84 geodetic to local NED and back: against pyproj (where installed), against a second
formulation written here (the ellipsoid point by its reduced latitude, ENU by composed
elementary rotations, an iterative inverse), round trips, derivatives against the radii of
curvature, and the inputs refused."""

import math

import casadi as ca
import numpy as np
import pytest

from ccm_opt import InvalidParameterError
from ccm_opt.models.geodesy import (
    WGS84_A,
    WGS84_F,
    ecef_to_geodetic,
    ecef_to_ned_rotation,
    geodetic_to_ecef,
    geodetic_to_ned,
    ned_to_geodetic,
)

B = WGS84_A * (1 - WGS84_F)
E2 = WGS84_F * (2 - WGS84_F)


def ecef_reduced(lat_deg, lon_deg, h):
    """ECEF by another construction: the surface point by its reduced latitude beta,
    ``tan(beta) = (1 - f) tan(phi)``, on ``(a cos(beta), b sin(beta))``, then ``h`` along
    the geodetic normal."""
    phi, lam = np.radians(lat_deg), np.radians(lon_deg)
    beta = np.arctan2((1 - WGS84_F) * np.sin(phi), np.cos(phi))
    normal = np.stack([np.cos(phi) * np.cos(lam), np.cos(phi) * np.sin(lam), np.sin(phi)], -1)
    surface = np.stack(
        [
            WGS84_A * np.cos(beta) * np.cos(lam),
            WGS84_A * np.cos(beta) * np.sin(lam),
            B * np.sin(beta),
        ],
        -1,
    )
    return surface + np.asarray(h)[..., None] * normal


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def ned_composed(lat, lon, h, lat0, lon0, h0):
    """NED by ENU = R_x(90 - phi0) R_z(90 + lambda0) (ECEF - ECEF0), then (N, E, D) =
    (ENU_y, ENU_x, -ENU_z)."""
    enu_rot = rot_x(math.radians(90 - lat0)) @ rot_z(math.radians(90 + lon0))
    enu = (ecef_reduced(lat, lon, h) - ecef_reduced(lat0, lon0, h0)) @ enu_rot.T
    return np.stack([enu[..., 1], enu[..., 0], -enu[..., 2]], -1)


def geodetic_iterative(p):
    """Latitude, longitude [deg] and height of ECEF points by fixed-point iteration on the
    latitude (``tan(phi) = (Z + e**2 N sin(phi)) / rho``) to convergence."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    rho = np.hypot(x, y)
    phi = np.arctan2(z, rho * (1 - E2))
    for _ in range(50):
        n = WGS84_A / np.sqrt(1 - E2 * np.sin(phi) ** 2)
        phi = np.arctan2(z + E2 * n * np.sin(phi), rho)
    n = WGS84_A / np.sqrt(1 - E2 * np.sin(phi) ** 2)
    # the height along the normal, well conditioned at every latitude
    h = rho * np.cos(phi) + z * np.sin(phi) - WGS84_A**2 / n
    return np.degrees(phi), np.degrees(np.arctan2(y, x)), h


def points_within(n, seed, radius=50_000.0, polar=False):
    """``n`` reference points and points within about ``radius`` m of them, 0-15 km high."""
    rng = np.random.default_rng(seed)
    lat0 = rng.uniform(80.0, 89.0, n) if polar else rng.uniform(-80.0, 80.0, n)
    lon0 = rng.uniform(-180.0, 180.0, n)
    h0 = rng.uniform(0.0, 3000.0, n)
    deg = radius / 111_320.0
    lat = np.clip(lat0 + rng.uniform(-deg, deg, n), -90.0, 90.0)
    dlon = rng.uniform(-deg, deg, n) / np.cos(np.radians(lat0))
    lon = (lon0 + dlon + 180.0) % 360.0 - 180.0
    return lat, lon, rng.uniform(0.0, 15_000.0, n), lat0, lon0, h0


def lon_difference(a, b):
    return (np.asarray(a) - b + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("polar", [False, True])
def test_ned_matches_a_second_formulation_to_a_millimetre_over_50_km(polar):
    args = points_within(2000, seed=1 + polar, polar=polar)
    ours = geodetic_to_ned(*args)
    ref = np.array([ned_composed(*a) for a in zip(*args, strict=True)])
    assert np.max(np.linalg.norm(ours[:, :2], axis=1)) > 40_000.0
    err = np.max(np.abs(ours - ref))
    assert err < 1e-6, err  # 1e-3 m asked; the two agree to rounding


def test_ecef_matches_the_reduced_latitude_construction():
    rng = np.random.default_rng(3)
    lat, lon = rng.uniform(-90, 90, 5000), rng.uniform(-180, 180, 5000)
    h = rng.uniform(-500.0, 40_000.0, 5000)
    np.testing.assert_allclose(
        geodetic_to_ecef(lat, lon, h), ecef_reduced(lat, lon, h), rtol=0, atol=1e-7
    )


def test_the_rotation_is_the_composed_one_and_orthonormal():
    rng = np.random.default_rng(4)
    for lat0, lon0 in zip(rng.uniform(-90, 90, 50), rng.uniform(-180, 180, 50), strict=True):
        c = ecef_to_ned_rotation(lat0, lon0)
        enu = rot_x(math.radians(90 - lat0)) @ rot_z(math.radians(90 + lon0))
        np.testing.assert_allclose(c, enu[[1, 0, 2]] * [[1], [1], [-1]], atol=1e-15)
        np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(c) == pytest.approx(1.0)


def test_the_inverse_matches_an_iterative_solution():
    rng = np.random.default_rng(5)
    lat, lon = rng.uniform(-90, 90, 5000), rng.uniform(-180, 180, 5000)
    h = rng.uniform(-1000.0, 1e6, 5000)
    p = ecef_reduced(lat, lon, h)
    ours = ecef_to_geodetic(p)
    ref = geodetic_iterative(p)
    assert np.max(np.abs(ours[0] - ref[0])) < 1e-10
    assert np.max(np.abs(lon_difference(ours[1], ref[1]))) < 1e-10
    assert np.max(np.abs(ours[2] - ref[2])) < 1e-6
    assert np.max(np.abs(ours[0] - lat)) < 1e-10 and np.max(np.abs(ours[2] - h)) < 1e-6


@pytest.mark.parametrize("polar", [False, True])
def test_round_trips(polar):
    lat, lon, h, lat0, lon0, h0 = points_within(2000, seed=6 + polar, polar=polar)
    ned = geodetic_to_ned(lat, lon, h, lat0, lon0, h0)
    back = ned_to_geodetic(ned, lat0, lon0, h0)
    assert np.max(np.abs(back[0] - lat)) < 1e-9
    assert np.max(np.abs(lon_difference(back[1], lon) * np.cos(np.radians(lat)))) < 1e-9
    assert np.max(np.abs(back[2] - h)) < 1e-6
    again = geodetic_to_ned(*back, lat0, lon0, h0)
    assert np.max(np.abs(again - ned)) < 1e-6


def test_pyproj_agrees_to_a_millimetre_over_50_km():
    pyproj = pytest.importorskip(
        "pyproj", reason="pyproj is not installed: the second formulation stands in for it"
    )
    lat, lon, h, lat0, lon0, h0 = points_within(200, seed=8)
    worst = 0.0
    for k in range(len(lat)):
        topocentric = pyproj.Transformer.from_pipeline(
            "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert "
            "+xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0[k]} +lon_0={lon0[k]} "
            f"+h_0={h0[k]}"
        )
        east, north, up = topocentric.transform(lat[k], lon[k], h[k])
        ours = geodetic_to_ned(lat[k], lon[k], h[k], lat0[k], lon0[k], h0[k])
        worst = max(worst, float(np.max(np.abs(ours - [north, east, -up]))))
    assert worst < 1e-3, worst


def test_the_local_scale_is_the_radii_of_curvature():
    # d north / d latitude = (M + h0) at the origin, d east / d longitude = (N + h0) cos(phi0)
    lat, lon, h = (ca.SX.sym(n) for n in ("lat", "lon", "h"))
    lat0, lon0, h0 = 52.0, 4.5, 1200.0
    ned = geodetic_to_ned.casadi(lat, lon, h, lat0, lon0, h0)
    jac = ca.Function("j", [lat, lon, h], [ca.jacobian(ned, ca.vertcat(lat, lon, h))])
    j = np.asarray(jac(lat0, lon0, h0))
    s = math.sin(math.radians(lat0))
    m = WGS84_A * (1 - E2) / (1 - E2 * s**2) ** 1.5
    n = WGS84_A / math.sqrt(1 - E2 * s**2)
    expected = np.diag([(m + h0), (n + h0) * math.cos(math.radians(lat0)), 0.0])
    expected[:2] *= math.pi / 180
    expected[2, 2] = -1.0  # up is minus down
    np.testing.assert_allclose(j, expected, rtol=1e-12, atol=1e-9)


def test_broadcasting_over_a_track():
    lat = np.linspace(45.0, 45.3, 31)
    ned = geodetic_to_ned(lat, 7.0, 1000.0, 45.0, 7.0, 1000.0)
    assert ned.shape == (31, 3)
    assert np.all(np.diff(ned[:, 0]) > 0) and ned[0].tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("call", "name", "value"),
    [
        (lambda: geodetic_to_ned(91.0, 0.0, 0.0, 45.0, 0.0, 0.0), "latitude_deg", 91.0),
        (lambda: geodetic_to_ned(45.0, -181.0, 0.0, 45.0, 0, 0), "longitude_deg", -181.0),
        (lambda: geodetic_to_ned(45.0, 0.0, math.nan, 45.0, 0, 0), "altitude", None),
        (
            lambda: geodetic_to_ned(45.0, 0.0, 0.0, [0, -95.0], 0, 0),
            "reference_latitude_deg",
            -95.0,
        ),
        (lambda: geodetic_to_ecef(0.0, 0.0, -2e5), "altitude", -2e5),
        (lambda: ned_to_geodetic([0.0, 2e6, 0.0], 45.0, 7.0, 0.0), "ned", 2e6),
        (
            lambda: ned_to_geodetic([0.0, 0.0, 0.0], 45.0, 200.0, 0.0),
            "reference_longitude_deg",
            200.0,
        ),
        (lambda: ecef_to_geodetic([1000.0, 0.0, 0.0]), "ecef", [1000.0, 0.0, 0.0]),
        (lambda: ecef_to_geodetic([math.inf, 0.0, 0.0]), "ecef", math.inf),
        (lambda: ecef_to_ned_rotation("45", 0.0), "reference_latitude_deg", "45"),
    ],
)
def test_bad_coordinates_are_refused_naming_them(call, name, value):
    with pytest.raises(InvalidParameterError) as err:
        call()
    assert err.value.parameter == name
    if value is not None:
        assert err.value.value == value
