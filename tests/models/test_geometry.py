"""The three-arc geometry (thesis Ch. 4 and 6) against closed forms written out in this file.

Every expected value is computed here from circle geometry with numpy/math: the maneuver frame
has its origin at the detection point, its x axis along the commanded path and its y axis
towards the turn; the obstacle center is at ``(d, -h)`` (along-path distance ``d``, offset
``h`` on the far side of the turn, ``dd**2 = d**2 + h**2``), the region-1 circle is centered at
``(0, R2)`` so that it touches the path at the detection point.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from ccm_opt import G0
from ccm_opt._casadi import scalar_call
from ccm_opt.models.geometry import (
    arc_centers,
    effective_detection_distance,
    energy_integral,
    intersection_distance,
    lateral_acceleration,
    maneuver,
    pointwise_cost,
    r2,
    radius_bounds,
    sharp_turn_angle,
    tangent_angles,
    turn_rate,
)

SETTINGS = settings(max_examples=50, deadline=None)

# The formulas are a handful of flops on numbers of similar size, and R_sphere / dd stays
# within [0.02, 0.98]: the relative rounding error is a few hundred ulps at worst.
RTOL = 1e-11
# Angles from acos (the code) against atan2 (here): acos(u) amplifies the rounding of u by
# 1 / sin(chi1), up to ~25 for the smallest R_sphere / dd drawn.
RTOL_ANGLE = 1e-10


@st.composite
def on_path(draw):
    """(dd, R_sphere) with the obstacle on the path, R_sphere in (0, dd)."""
    dd = draw(st.floats(50.0, 2000.0))
    rs = dd * draw(st.floats(0.02, 0.98))
    return dd, rs


@st.composite
def off_path(draw):
    """(d, h, R_sphere): along-path distance, offset 0 <= h < R_sphere, and dd > R_sphere."""
    dd, rs = draw(on_path())
    h = rs * draw(st.floats(0.0, 0.9))
    d = math.sqrt(dd**2 - h**2)
    return d, h, rs


speeds = st.floats(10.0, 150.0)


def region1_radius(d, h, rs):
    """Tangency of the region-1 circle, center (0, R2), with the avoidance circle around
    (d, -h): d**2 + (R2 + h)**2 = (R2 + Rs)**2, solved for R2 (linear in R2)."""
    return (d**2 + h**2 - rs**2) / (2 * (rs - h))


def tangent_point(d, h, rs):
    """Where the region-1 circle touches the avoidance circle: on the line of centers, R2 from
    the region-1 center."""
    rr = region1_radius(d, h, rs)
    c1, c2 = np.array([0.0, rr]), np.array([d, -h])
    return c1 + rr * (c2 - c1) / np.linalg.norm(c2 - c1)


def region1_angle(d, h, rs):
    """Turn of region 1: the angle at the region-1 center from the detection point (straight
    below it) to the tangent point (towards the obstacle center)."""
    rr = region1_radius(d, h, rs)
    return math.atan2(d, rr + h)


def arc(start, heading, turn, radius, sense):
    """End point and heading of a circular arc: turn angle ``turn`` >= 0, ``sense`` +1 to the
    left (towards +y), -1 to the right."""
    end_heading = heading + sense * turn
    dx = sense * radius * (math.sin(end_heading) - math.sin(heading))
    dy = -sense * radius * (math.cos(end_heading) - math.cos(heading))
    return start + np.array([dx, dy]), end_heading


# ---------------------------------------------------------------------------------------------
# Eq. 4.8 and its off-path form


@SETTINGS
@given(case=on_path())
def test_eq_4_8_identity(case):
    dd, rs = case
    rr = r2(dd, rs)
    assert rr > 0
    assert dd**2 + rr**2 == pytest.approx((rs + rr) ** 2, rel=RTOL)


@SETTINGS
@given(case=off_path())
def test_off_path_region1_circle_is_tangent_to_the_avoidance_circle(case):
    d, h, rs = case
    dd = math.hypot(d, h)
    rr = r2(dd, rs, h)
    # center of region 1 at distance R2 from the detection point, perpendicular to the path
    # on the turn side; external tangency: the centers are R2 + Rs apart
    center_distance = math.hypot(d - 0.0, -h - rr)
    assert center_distance == pytest.approx(rr + rs, rel=RTOL)
    assert rr == pytest.approx(region1_radius(d, h, rs), rel=RTOL)


def test_off_path_reduces_to_eq_4_8():
    assert r2(300.0, 157.0, 0.0) == pytest.approx((300.0**2 - 157.0**2) / (2 * 157.0), rel=1e-15)


# ---------------------------------------------------------------------------------------------
# Eqs. 4.17-4.19


@SETTINGS
@given(case=off_path())
def test_chi1_and_delta_are_complementary_and_match_the_circle_geometry(case):
    d, h, rs = case
    rr = region1_radius(d, h, rs)
    chi1, delta = tangent_angles(rr, rs, h)
    assert chi1 + delta == pytest.approx(math.pi / 2, rel=RTOL)
    assert chi1 == pytest.approx(region1_angle(d, h, rs), rel=RTOL_ANGLE)


@SETTINGS
@given(case=on_path())
def test_chi1_on_the_path_is_twice_atan_rs_over_dd(case):
    # cos chi1 = R2 / (R2 + Rs) = (dd^2 - Rs^2) / (dd^2 + Rs^2) = (1 - x^2) / (1 + x^2) with
    # x = Rs / dd, which is cos(2 atan x)
    dd, rs = case
    chi1, _ = tangent_angles((dd**2 - rs**2) / (2 * rs), rs)
    # acos is ill-conditioned for small chi1 (d acos / d u = -1 / sin chi1): one ulp of u is
    # ~1e-16 / chi1 rad, chi1 >= 0.04 here
    assert chi1 == pytest.approx(2 * math.atan(rs / dd), abs=1e-13)


@SETTINGS
@given(case=off_path())
def test_ell_is_the_tangent_points_distance_from_the_path(case):
    d, h, rs = case
    rr = region1_radius(d, h, rs)
    _, delta = tangent_angles(rr, rs, h)
    # the path is the x axis, so the distance from it is the y coordinate
    assert intersection_distance(rs, delta, h) == pytest.approx(
        tangent_point(d, h, rs)[1], rel=RTOL_ANGLE
    )


@SETTINGS
@given(case=on_path())
def test_sharp_turn_heading_is_tangent_to_the_avoidance_circle(case):
    dd, rs = case
    alpha = sharp_turn_angle(rs, dd)
    # distance from the obstacle center (dd, 0) to the line through the origin along alpha
    # (2D cross product of the unit direction with the center)
    assert abs(dd * math.sin(alpha)) == pytest.approx(rs, rel=RTOL)
    # the tangent point lies ahead, at the tangent length sqrt(dd^2 - Rs^2)
    assert dd * math.cos(alpha) == pytest.approx(math.sqrt(dd**2 - rs**2), rel=RTOL)


@SETTINGS
@given(v=speeds, rho=st.floats(1.0, 5000.0))
def test_lateral_acceleration_and_turn_rate(v, rho):
    assert lateral_acceleration(v, rho) == pytest.approx(v**2 / rho, rel=1e-15)
    assert turn_rate(v, rho) == pytest.approx(v / rho, rel=1e-15)
    # centripetal acceleration is speed times turn rate
    assert lateral_acceleration(v, rho) == pytest.approx(v * turn_rate(v, rho), rel=1e-15)


# ---------------------------------------------------------------------------------------------
# the maneuver


@SETTINGS
@given(v=speeds, case=off_path())
def test_maneuver_arcs(v, case):
    d, h, rs = case
    dd = math.hypot(d, h)
    rr = region1_radius(d, h, rs)
    chi1 = region1_angle(d, h, rs)
    radius, angle, length, duration, a_lat, r2_, chi1_, delta, ell, total_l, total_t = maneuver(
        v, dd, rs, h
    )
    np.testing.assert_allclose(radius, [rr, rs, rr], rtol=RTOL)
    np.testing.assert_allclose(angle, [chi1, 2 * chi1, chi1], rtol=RTOL_ANGLE)
    lengths = np.array([rr * chi1, 2 * rs * chi1, rr * chi1])
    np.testing.assert_allclose(length, lengths, rtol=RTOL_ANGLE)
    np.testing.assert_allclose(duration, lengths / v, rtol=RTOL_ANGLE)
    np.testing.assert_allclose(a_lat, [v**2 / rr, v**2 / rs, v**2 / rr], rtol=RTOL)
    assert r2_ == pytest.approx(rr, rel=RTOL)
    assert chi1_ == pytest.approx(chi1, rel=RTOL_ANGLE)
    assert delta == pytest.approx(math.pi / 2 - chi1, rel=RTOL_ANGLE)
    assert ell == pytest.approx(tangent_point(d, h, rs)[1], rel=RTOL_ANGLE)
    assert total_l == pytest.approx(lengths.sum(), rel=RTOL_ANGLE)
    assert total_t == pytest.approx(lengths.sum() / v, rel=RTOL_ANGLE)


@SETTINGS
@given(v=speeds, case=off_path())
def test_three_arcs_end_back_on_the_path_at_twice_the_along_path_distance(v, case):
    d, h, rs = case
    dd = math.hypot(d, h)
    radius, angle = maneuver(v, dd, rs, h)[:2]
    # chain the arcs: left on region 1, right on region 2, left on region 3
    p, heading = np.zeros(2), 0.0
    ends = []
    for rho, turn, sense in zip(radius, angle, (1, -1, 1), strict=True):
        p, heading = arc(p, heading, turn, rho, sense)
        ends.append(p)
    scale = 1e-10 * dd
    t = tangent_point(d, h, rs)
    # region 1 ends at the tangent point, region 2 at its mirror image about x = d
    np.testing.assert_allclose(ends[0], t, atol=scale)
    np.testing.assert_allclose(ends[1], [2 * d - t[0], t[1]], atol=scale)
    # region 3 ends on the path, 2 d along it, with the commanded heading
    np.testing.assert_allclose(ends[2], [2 * d, 0.0], atol=scale)
    assert heading == pytest.approx(0.0, abs=1e-12)
    # along-path projection of region 2 is the chord 2 Rs sin(chi1): the rest are the two
    # region-1/3 projections R2 sin(chi1)
    chi1 = angle[0]
    assert 2 * (radius[0] + radius[1]) * math.sin(chi1) == pytest.approx(2 * d, rel=1e-10)


@SETTINGS
@given(v=speeds, case=off_path())
def test_pointwise_cost_closed_form(v, case):
    d, h, rs = case
    rr = region1_radius(d, h, rs)
    expected = (v**2 / rs) ** 2 + (v**2 / rr) ** 2
    assert pointwise_cost(v, math.hypot(d, h), rs, h) == pytest.approx(expected, rel=RTOL)


@SETTINGS
@given(v=speeds, case=on_path())
def test_energy_integral_closed_form_on_the_path(v, case):
    dd, rs = case
    rr = (dd**2 - rs**2) / (2 * rs)
    chi1 = 2 * math.atan(rs / dd)
    expected = 2 * v**3 * chi1 * (1 / rr + 1 / rs)
    assert energy_integral(v, dd, rs) == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize(
    ("v", "d", "h", "rs"),
    [(30.0, 75.0, 0.0, 50.0), (75.0, 300.0, 0.0, 157.0), (40.0, 280.0, 30.0, 90.0)],
)
def test_energy_integral_equals_quadrature_of_a_lat_squared(v, d, h, rs):
    rr = region1_radius(d, h, rs)
    chi1 = region1_angle(d, h, rs)
    t1 = rr * chi1 / v  # region 1
    t2 = t1 + 2 * rs * chi1 / v  # region 2
    t3 = t2 + rr * chi1 / v  # region 3

    def a_lat(t):
        return v**2 / rs if t1 <= t < t2 else v**2 / rr

    # a piecewise-constant integrand with its breaks given: quad is exact to rounding
    value, _ = quad(lambda t: a_lat(t) ** 2, 0.0, t3, points=[t1, t2], epsabs=0, epsrel=1e-12)
    assert energy_integral(v, math.hypot(d, h), rs, h) == pytest.approx(value, rel=1e-10)


@pytest.mark.parametrize(("v", "dd"), [(20.0, 200.0), (75.0, 300.0), (150.0, 1500.0)])
def test_energy_integral_increases_with_rs(v, dd):
    rs = dd * np.linspace(1e-4, 1 - 1e-4, 2001)
    energy = energy_integral(v, dd, rs)
    assert np.all(np.diff(energy) > 0)


@pytest.mark.parametrize(("v", "dd"), [(20.0, 200.0), (75.0, 300.0), (150.0, 1500.0)])
@pytest.mark.parametrize("x", [1e-2, 1e-3])
def test_energy_integral_tends_to_4_v3_over_dd(v, dd, x):
    # J dd / (4 V^3) = atan(x) (1/x + 2x/(1 - x^2)) = 1 + 5 x^2/3 + 23 x^4/15 + O(x^6) with
    # x = Rs / dd, so J -> 4 V^3 / dd as Rs -> 0. The tolerance covers the x^6 term (1e-12
    # at x = 1e-2) and the rounding of chi1 = acos(1 - O(x^2)), ~1e-16 / x^2 relative.
    ratio = energy_integral(v, dd, x * dd) / (4 * v**3 / dd)
    assert ratio == pytest.approx(1 + 5 * x**2 / 3 + 23 * x**4 / 15, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# Eqs. 6.9-6.13


@SETTINGS
@given(
    v=speeds,
    dd=st.floats(100.0, 1500.0),
    ro=st.floats(5.0, 99.0),
    a_g=st.floats(1.0, 10.0),
)
def test_radius_bounds(v, dd, ro, a_g):
    a_max = a_g * G0
    r_min, r_max, r_min2, r_max13 = radius_bounds(v, dd, ro, a_max)
    k = v**2 / a_max
    assert r_min2 == pytest.approx(k, rel=1e-15)
    assert r_min == pytest.approx(max(ro, k), rel=1e-15)
    # the region-1/3 limit is always tighter than dd for V > 0, and binds at r_max
    assert r_max == r_max13
    assert r_max < dd
    r2_at_max = (dd**2 - r_max**2) / (2 * r_max)
    assert v**2 / r2_at_max == pytest.approx(a_max, rel=1e-9)  # r_max solves a quadratic
    # region 2 binds at r_min = V^2 / a_max
    assert v**2 / r_min2 == pytest.approx(a_max, rel=1e-15)


def truncate(x, digits=2):
    return math.floor(x * 10**digits) / 10**digits


def test_notes_check_dd300_v75_rs157():
    v, dd, rs = 75.0, 300.0, 157.0
    m = maneuver(v, dd, rs)
    a13, a2 = m[4][0] / G0, m[4][1] / G0
    assert round(a2, 2) == 3.65
    assert truncate(a13) == 2.75  # the thesis truncates this one (2.756)
    assert round(pointwise_cost(v, dd, rs) / G0**2) == 21


# The effective detection distance: Pythagoras, and the number of the line it replaced.


PYTHAGORAS = [(150.0, 90.0, 120.0), (5.0, 3.0, 4.0), (300.0, 0.0, 300.0), (75.0, 75.0, 0.0)]


@pytest.mark.parametrize(("dd", "miss", "d"), PYTHAGORAS)
def test_effective_detection_distance_is_pythagoras(dd, miss, d):
    assert effective_detection_distance(dd, miss) == d
    assert scalar_call(effective_detection_distance, dd, miss)["distance"] == d


def test_effective_detection_distance_beyond_the_detection_distance_is_nan():
    # no point of the line is dd from the centre; the callers test miss < dd first
    assert math.isnan(effective_detection_distance(100.0, 120.0))


@settings(max_examples=50, deadline=None)
@given(st.floats(1.0, 1e4), st.floats(0.0, 1.0))
def test_effective_detection_distance_is_the_square_root_written_out(dd, fraction):
    miss = dd * fraction
    assert effective_detection_distance(dd, miss) == math.sqrt(dd * dd - miss * miss)


def test_the_arc_centers_sit_at_the_effective_detection_distance():
    dd, rs, h = 300.0, 157.0, 40.0
    c2 = arc_centers.named(dd, rs, h)["center2"]
    assert c2.tolist() == [effective_detection_distance(dd, h), -h]


def test_r2_without_offset_is_the_clutter_laws_return_radius():
    dd, rs = 150.0, 50.0
    assert scalar_call(r2, dd, rs, 0.0)["r2"] == (dd * dd - rs * rs) / (2 * rs)
