"""NED kinematics (thesis Ch. 3, Sec. 4.2) against matrices and derivatives written out here."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ccm_opt._casadi import scalar_call
from ccm_opt.models.kinematics import (
    angle_between,
    body_to_ned,
    heading_elevation,
    point_mass_rhs,
    range_rate,
    rotation_elevation,
    rotation_heading,
    turn_acceleration,
    turn_rate_vector,
    velocity_ned,
)

SETTINGS = settings(max_examples=50, deadline=None)

# Products and sums of a few sines and cosines: rounding is a few ulps of 1.
ATOL = 1e-13

angles = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
# |gamma| < pi/2 strictly: at the poles the heading is undefined
elevations = st.floats(-1.55, 1.55, allow_nan=False)
headings = st.floats(-math.pi + 1e-6, math.pi - 1e-6, allow_nan=False)
speeds = st.floats(0.1, 500.0, allow_nan=False)
vectors = st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=3).map(np.array)


def printed_eq_3_7(chi, gamma):
    """The body-to-NED matrix exactly as printed in Eqs. 3.7 and 4.14."""
    cg, sg, cc, sc = math.cos(gamma), math.sin(gamma), math.cos(chi), math.sin(chi)
    return np.array(
        [
            [cg * cc, -sc, sg * cc],
            [cg * sc, cc, sc * sg],
            [-sg, 0.0, cg],
        ]
    )


def printed_eq_4_9(chi):
    c, s = math.cos(chi), math.sin(chi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def printed_eq_4_11(gamma):
    c, s = math.cos(gamma), math.sin(gamma)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@pytest.mark.parametrize("rotation", [rotation_heading, rotation_elevation])
@SETTINGS
@given(angle=angles)
def test_rotations_are_proper_orthonormal(rotation, angle):
    m = rotation(angle)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=ATOL)
    assert np.linalg.det(m) == pytest.approx(1.0, abs=ATOL)


@SETTINGS
@given(chi=angles, gamma=angles)
def test_body_to_ned_is_proper_orthonormal(chi, gamma):
    m = body_to_ned(chi, gamma)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=ATOL)
    assert np.linalg.det(m) == pytest.approx(1.0, abs=ATOL)


@SETTINGS
@given(angle=angles)
def test_rotations_are_the_printed_matrices(angle):
    np.testing.assert_allclose(rotation_heading(angle), printed_eq_4_9(angle), atol=ATOL)
    np.testing.assert_allclose(rotation_elevation(angle), printed_eq_4_11(angle), atol=ATOL)


@SETTINGS
@given(chi=angles, gamma=angles)
def test_body_to_ned_is_heading_after_elevation_and_the_printed_matrix(chi, gamma):
    m = body_to_ned(chi, gamma)
    np.testing.assert_allclose(m, rotation_heading(chi) @ rotation_elevation(gamma), atol=ATOL)
    np.testing.assert_allclose(m, printed_eq_3_7(chi, gamma), atol=ATOL)


def test_body_to_ned_broadcasts_over_angles():
    chi = np.linspace(-3, 3, 7)
    gamma = np.linspace(-1, 1, 7)
    m = body_to_ned(chi, gamma)
    assert m.shape == (7, 3, 3)
    for k in range(7):
        np.testing.assert_allclose(m[k], printed_eq_3_7(chi[k], gamma[k]), atol=ATOL)


@SETTINGS
@given(v=speeds, chi=angles, gamma=angles)
def test_velocity_ned_components(v, chi, gamma):
    u, e, w = velocity_ned(v, chi, gamma)
    scale = ATOL * v
    assert u == pytest.approx(v * math.cos(gamma) * math.cos(chi), abs=scale)
    assert e == pytest.approx(v * math.cos(gamma) * math.sin(chi), abs=scale)
    # nose-up positive in NED: a climb has a negative down-velocity
    assert w == pytest.approx(-v * math.sin(gamma), abs=scale)


@pytest.mark.parametrize(
    ("gamma", "sign"), [(0.3, -1.0), (-0.3, 1.0), (math.pi / 2, -1.0), (-math.pi / 2, 1.0)]
)
def test_climb_means_negative_down_velocity(gamma, sign):
    w = velocity_ned(30.0, 0.7, gamma)[2]
    assert np.sign(w) == sign
    assert abs(w) == pytest.approx(30.0 * abs(math.sin(gamma)), rel=1e-14)


def test_velocity_keeps_the_speed():
    v = velocity_ned(np.array([10.0, 75.0]), np.array([0.3, -2.0]), np.array([0.5, -1.2]))
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), [10.0, 75.0], rtol=1e-14)


@SETTINGS
@given(v=speeds, chi=headings, gamma=elevations)
def test_heading_elevation_inverts_velocity_ned(v, chi, gamma):
    chi_back, gamma_back = heading_elevation(velocity_ned(v, chi, gamma))
    # asin loses accuracy near +-pi/2 (condition number 1/cos(gamma) <= ~50 here)
    assert gamma_back == pytest.approx(gamma, abs=1e-12)
    assert chi_back == pytest.approx(chi, abs=1e-12)


@pytest.mark.parametrize(
    ("vel", "chi_deg", "gamma_deg"),
    [
        ([30.0, 0.0, 0.0], 0.0, 0.0),
        ([0.0, 30.0, 0.0], 90.0, 0.0),
        ([-30.0, 0.0, 0.0], 180.0, 0.0),
        ([0.0, -30.0, 0.0], -90.0, 0.0),
        ([30.0, 30.0, 0.0], 45.0, 0.0),
        ([30.0, 0.0, -30.0], 0.0, 45.0),  # Table 2's V = [30 0 30] has w > 0: a descent
        ([30.0, 0.0, 30.0], 0.0, -45.0),
    ],
)
def test_heading_elevation_known_directions(vel, chi_deg, gamma_deg):
    chi, gamma = heading_elevation(vel)
    assert math.degrees(chi) == pytest.approx(chi_deg, abs=1e-12)
    assert math.degrees(gamma) == pytest.approx(gamma_deg, abs=1e-12)


def distance(pos, vel, obstacle, t):
    return float(np.linalg.norm(pos + vel * t - obstacle))


@SETTINGS
@given(pos=vectors, vel=vectors, obstacle=vectors)
def test_range_rate_is_the_derivative_of_the_distance(pos, vel, obstacle):
    sep = float(np.linalg.norm(pos - obstacle))
    speed = float(np.linalg.norm(vel))
    assume(sep > 1.0 and speed > 1e-3)  # the distance is not differentiable at the center
    h = 1e-3 * sep / speed  # moves the vehicle by 0.1 % of its distance
    numeric = (distance(pos, vel, obstacle, h) - distance(pos, vel, obstacle, -h)) / (2 * h)
    # central difference: truncation ~ (speed h)^2 / sep^2 * speed ~ 1e-6 speed; rounding
    # ~ 1e-16 sep / h = 1e-13 speed
    assert range_rate(pos, vel, obstacle) == pytest.approx(numeric, abs=1e-5 * speed)


@pytest.mark.parametrize(
    ("vel", "sign"),
    [
        ([30.0, 0.0, 0.0], -1.0),  # straight at the obstacle: closing
        ([30.0, 20.0, 5.0], -1.0),  # still closing
        ([-30.0, 0.0, 0.0], 1.0),  # flying away: receding
        ([-10.0, 15.0, 0.0], 1.0),
    ],
)
def test_range_rate_sign_closing_and_receding(vel, sign):
    rate = range_rate([0.0, 0.0, 0.0], vel, [100.0, 0.0, 0.0])
    assert np.sign(rate) == sign


def test_range_rate_head_on_and_abeam():
    assert range_rate([0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [100.0, 0.0, 0.0]) == -30.0
    assert range_rate([0.0, 0.0, 0.0], [0.0, 30.0, 0.0], [100.0, 0.0, 0.0]) == 0.0


@SETTINGS
@given(pos=vectors, vel=vectors, acc=vectors)
def test_point_mass_rhs_is_velocity_then_acceleration(pos, vel, acc):
    rate = point_mass_rhs(pos, vel, acc)
    assert rate.shape == (6,)
    np.testing.assert_array_equal(rate[:3], vel + 0.0)
    np.testing.assert_array_equal(rate[3:], acc + 0.0)


def test_point_mass_rhs_integrates_a_constant_acceleration():
    # x(t) = x0 + v0 t + a t^2 / 2 exactly; RK4 is exact for this quadratic
    x = np.array([0.0, 0.0, -10.0, 30.0, 30.0, 0.0])
    acc = np.array([0.0, 2.0, 9.80665])
    dt, steps = 0.1, 50
    for _ in range(steps):

        def f(state):
            return point_mass_rhs(state[:3], state[3:], acc)

        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = dt * steps
    np.testing.assert_allclose(x[:3], [30 * t, 30 * t + t**2, -10 + 9.80665 * t**2 / 2], atol=1e-9)
    np.testing.assert_allclose(x[3:], [30.0, 30 + 2 * t, 9.80665 * t], atol=1e-9)


def test_point_mass_rhs_broadcasts():
    rate = point_mass_rhs(np.zeros((4, 3)), np.ones(3), np.arange(3.0))
    assert rate.shape == (4, 6)
    np.testing.assert_array_equal(rate, np.tile([1.0, 1.0, 1.0, 0.0, 1.0, 2.0], (4, 1)))


def test_the_trajectorys_written_out_cross_product_is_turn_acceleration():
    from ccm_opt.models.kinematics import turn_acceleration
    from ccm_opt.sim.trajectory import _cross

    rng = np.random.default_rng(3)
    omega, vel = rng.normal(size=(50, 3)), rng.normal(size=(50, 3)) * 30
    np.testing.assert_allclose(
        _cross(omega, vel), turn_acceleration(vel, omega), rtol=1e-14, atol=1e-13
    )


# The angle between two vectors and the turn-rate vector: closed forms, and the numbers of
# the numpy lines they replaced (the same operations: a cross product, a sequential dot).


@pytest.mark.parametrize(
    ("a", "b", "angle"),
    [
        ([30.0, 0.0, 0.0], [100.0, 100.0, 0.0], math.pi / 4),
        ([1.0, 0.0, 0.0], [0.0, 0.0, -2.0], math.pi / 2),
        ([1.0, 2.0, 3.0], [-2.0, -4.0, -6.0], math.pi),
        ([0.0, 3.0, 0.0], [0.0, 1.0, 0.0], 0.0),
    ],
)
def test_angle_between_known_vectors(a, b, angle):
    assert angle_between(a, b) == pytest.approx(angle, abs=1e-15)


def test_angle_between_resolves_tiny_angles_and_zero_vectors():
    eps = 1e-10  # acos of the cosine would give 0 here (cos = 1 - 5e-21 rounds to 1)
    assert angle_between([1.0, 0.0, 0.0], [1.0, eps, 0.0]) == pytest.approx(eps, rel=1e-15)
    assert angle_between([0.0, 0.0, 0.0], [1.0, 2.0, 3.0]) == 0.0


@SETTINGS
@given(vectors, vectors)
def test_angle_between_is_the_atan2_of_sine_and_cosine_bit_for_bit(a, b):
    expected = math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))
    assert scalar_call(angle_between, a, b)["angle"] == expected
    assert angle_between(a, b) == expected


def test_angle_between_broadcasts():
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert np.allclose(angle_between(a, [1.0, 1.0, 0.0]), [math.pi / 4, math.pi / 4])


@SETTINGS
@given(vectors, vectors)
def test_turn_rate_vector_turns_the_velocity_by_a_perpendicular_acceleration(v, a):
    vv = float(v @ v)
    assume(vv > 1e-6)
    lateral = a - (a @ v) / vv * v
    omega = turn_rate_vector(v, lateral, vv)
    assert np.allclose(turn_acceleration(v, omega), lateral, atol=1e-9 * (1 + np.abs(a).max()))
    assert abs(float(omega @ v)) <= 1e-9 * (1 + np.linalg.norm(omega) * np.linalg.norm(v))


def test_turn_rate_vector_is_the_cross_product_over_the_speed_squared_bit_for_bit():
    rng = np.random.default_rng(4)
    v, a = rng.normal(size=(500, 3)) * 30, rng.normal(size=(500, 3)) * 9
    v2 = np.einsum("ij,ij->i", v, v)
    assert np.array_equal(turn_rate_vector(v, a, v2), np.cross(v, a) / v2[:, None])


def test_turn_rate_vector_of_an_acceleration_along_the_velocity_is_zero():
    assert turn_rate_vector([30.0, 0.0, 0.0], [5.0, 0.0, 0.0], 900.0).tolist() == [0.0, 0.0, 0.0]
