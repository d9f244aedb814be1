"""The collision cone in relative velocity (models/cone.py): against brute-force closest
approach on dense time samples, the angle form of the cone, finite differences, the static
test the replay uses today, 2D and 3D, broadcasting and CasADi symbols."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import InvalidParameterError, collision_cone
from ccm_opt.models import geometry
from ccm_opt.sim.guidance.base import TANGENT_TOL, collision_course

SETTINGS = settings(max_examples=60, deadline=None)
coordinate = st.floats(-1000.0, 1000.0, allow_nan=False)
radius = st.floats(1.0, 300.0)


@st.composite
def relative_states(draw, dim=None):
    """(r, v, R): a relative position, a relative velocity aimed near or away from it."""
    dim = draw(st.sampled_from([2, 3])) if dim is None else dim
    r = np.array([draw(coordinate) for _ in range(dim)])
    noise = np.array([draw(st.floats(-100.0, 100.0)) for _ in range(dim)])
    v = draw(st.floats(-0.2, 0.2)) * r + noise  # closing, receding, crossing
    assume(np.linalg.norm(r) > 1.0 and np.linalg.norm(v) > 1e-2)
    return r, v, draw(radius)


def samples(r, v, t):
    """Distances |r - v t| at the times t, one per row."""
    return np.linalg.norm(r[None, :] - t[:, None] * v[None, :], axis=1)


def grid(r, v, two_sided):
    """A dense time grid covering the closest approach: |t_cpa| <= |r| / |v|."""
    horizon = 2.0 * np.linalg.norm(r) / np.linalg.norm(v) + 1.0
    t = np.linspace(-horizon if two_sided else 0.0, horizon, 200_001)
    return t, t[1] - t[0]


@SETTINGS
@given(relative_states())
def test_miss_and_time_match_dense_sampling_of_the_whole_line(state):
    r, v, R = state
    cone = collision_cone.named(r, v, R)
    t, dt = grid(r, v, two_sided=True)
    dist = samples(r, v, t)
    speed, scale = np.linalg.norm(v), np.linalg.norm(r)
    # the minimum is global (never above a sample) and within the Lipschitz bound |v| dt / 2
    assert cone["miss_distance"] <= dist.min() + 1e-9 * scale
    assert dist.min() - cone["miss_distance"] <= speed * dt / 2 + 1e-9 * scale
    # |r(t)|^2 is a parabola: its nearest sample is the sampled minimum
    assert abs(t[np.argmin(dist)] - cone["time_to_closest"]) <= dt


@SETTINGS
@given(relative_states())
def test_inside_is_the_future_path_entering_the_sphere(state):
    r, v, R = state
    assume(np.linalg.norm(r) > R * (1 + 1e-6))  # the vehicle outside the sphere now
    cone = collision_cone.named(r, v, R)
    t, dt = grid(r, v, two_sided=False)
    dist = samples(r, v, t)
    future = dist.min()  # brute force, t >= 0 only
    assume(abs(future - R) > np.linalg.norm(v) * dt + 1e-6 * R)
    assert cone["inside"] == float(future < R)
    if cone["time_to_closest"] <= 0:  # past approach: the nearest future point is now
        assert np.argmin(dist) == 0
    else:
        assert cone["miss_distance"] == pytest.approx(future, abs=np.linalg.norm(v) * dt)


@SETTINGS
@given(relative_states())
def test_inside_is_the_angle_below_the_cone_half_angle(state):
    r, v, R = state
    dist = np.linalg.norm(r)
    assume(dist > R * (1 + 1e-6))
    beta = np.arccos(np.clip(r @ v / (dist * np.linalg.norm(v)), -1.0, 1.0))
    alpha = np.arcsin(R / dist)  # Eq. 4.1 at the current distance
    assume(abs(beta - alpha) > 1e-7)
    assert collision_cone.named(r, v, R)["inside"] == float(beta < alpha)


@SETTINGS
@given(relative_states())
def test_range_rate_is_the_derivative_of_the_distance(state):
    r, v, R = state
    h = 1e-4 * np.linalg.norm(r) / np.linalg.norm(v)
    fd = (np.linalg.norm(r - v * h) - np.linalg.norm(r + v * h)) / (2 * h)
    rate = collision_cone.named(r, v, R)["range_rate"]
    assert rate == pytest.approx(fd, rel=1e-6, abs=1e-9 * np.linalg.norm(v))


@pytest.mark.parametrize("dim", [2, 3])
def test_zero_relative_velocity_has_no_approach_ahead_and_no_nan(dim):
    r, v = np.arange(1.0, dim + 1.0), np.zeros(dim)
    cone = collision_cone.named(r, v, 100.0)  # even inside the sphere: the distance stays
    assert cone == {
        "miss_distance": pytest.approx(np.linalg.norm(r), rel=1e-15),
        "time_to_closest": 0.0,
        "range_rate": 0.0,
        "inside": 0.0,
    }
    rs, vs = ca.SX.sym("r", dim), ca.SX.sym("v", dim)
    out = collision_cone.named(rs, vs, 100.0)
    x = ca.vertcat(rs, vs)
    jac = ca.Function("jacobians", [rs, vs], [ca.jacobian(out[k], x) for k in out])
    assert all(np.all(np.isfinite(np.asarray(d))) for d in jac(r, v))
    # at r = 0 the miss distance is 0, a norm's kink (documented); the rest stays finite
    for at in ((np.zeros(dim), np.ones(dim)), (np.zeros(dim), np.zeros(dim))):
        _, *others = (np.asarray(d) for d in jac(*at))
        assert all(np.all(np.isfinite(d)) for d in others), at
    assert not np.isnan(collision_cone(np.zeros(dim), np.zeros(dim), 1.0)).any()


@SETTINGS
@given(relative_states(dim=3))
def test_planar_cases_equal_their_3d_embedding(state):
    r, v, R = state
    r2, v2 = r[:2], v[:2]
    assume(np.linalg.norm(v2) > 1e-2)
    planar = collision_cone.named(r2, v2, R)
    spatial = collision_cone.named(np.append(r2, 0.0), np.append(v2, 0.0), R)
    assert planar.keys() == spatial.keys()
    for key in planar:
        assert planar[key] == pytest.approx(spatial[key], rel=1e-13, abs=1e-9)


def test_broadcasting_matches_element_by_element_calls():
    rng = np.random.default_rng(7)
    r, v, R = rng.normal(0, 300, (4, 1, 3)), rng.normal(0, 30, (5, 3)), rng.uniform(10, 300, 5)
    outs = collision_cone(r, v, R)
    assert len(outs) == 4 and all(o.shape == (4, 5) for o in outs)
    for i in range(4):
        for j in range(5):
            one = collision_cone(r[i, 0], v[j], R[j])
            assert all(isinstance(x, float) for x in one)
            np.testing.assert_allclose([o[i, j] for o in outs], one, rtol=1e-14, atol=1e-12)
    planar = collision_cone(r[..., :2], v[..., :2], 50.0)
    assert all(o.shape == (4, 5) for o in planar)


def test_dimensions_must_agree():
    with pytest.raises(InvalidParameterError) as err:
        collision_cone([1.0, 2.0], [1.0, 2.0, 3.0], 1.0)
    assert err.value.parameter == "relative_velocity"
    with pytest.raises(InvalidParameterError) as err:
        collision_cone([1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0], 1.0)
    assert err.value.parameter == "relative_position"
    with pytest.raises(TypeError):
        collision_cone([1.0, 2.0, 3.0], [1.0, 0.0, 0.0], radius=1.0, range=2.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_symbolic_miss_distance_derivative_matches_finite_differences(dim):
    rng = np.random.default_rng(dim)
    rs, vs = ca.SX.sym("r", dim), ca.SX.sym("v", dim)
    out = collision_cone.named(rs, vs, 50.0)
    assert isinstance(out["miss_distance"], ca.SX)
    x = ca.vertcat(rs, vs)
    grad = ca.Function("grad", [x], [ca.jacobian(out["miss_distance"], x)])
    for _ in range(20):
        point = np.concatenate([rng.normal(0, 300, dim), rng.normal(0, 30, dim)])
        h = 1e-6 * np.maximum(1.0, np.abs(point))
        fd = []
        for k in range(2 * dim):
            up, down = point.copy(), point.copy()
            up[k] += h[k]
            down[k] -= h[k]
            miss = [collision_cone(p[:dim], p[dim:], 50.0)[0] for p in (up, down)]
            fd.append((miss[0] - miss[1]) / (2 * h[k]))
        np.testing.assert_allclose(np.asarray(grad(point)).ravel(), fd, rtol=1e-5, atol=1e-7)


def test_casadi_functions_of_both_dimensions():
    assert collision_cone is ccm_opt.models.cone.collision_cone
    assert isinstance(collision_cone, ccm_opt.SymbolicFunction)
    spatial, planar = collision_cone.casadi, collision_cone.planar.casadi
    assert [spatial.size1_in(i) for i in range(3)] == [3, 3, 1]
    assert [planar.size1_in(i) for i in range(3)] == [2, 2, 1]
    assert spatial.name_out() == planar.name_out() == collision_cone.output_names
    assert np.asarray(planar([300, 40], [30, 0], 50)[0]).item() == pytest.approx(40.0)


# --------------------------------------------------------------- static special case
@st.composite
def static_encounters(draw):
    """A vehicle, its velocity, a static obstacle and a radius, in NED."""
    start = np.array([draw(coordinate) for _ in range(3)])
    velocity = np.array([draw(st.floats(-80.0, 80.0)) for _ in range(3)])
    center = np.array([draw(coordinate) for _ in range(3)])
    assume(np.linalg.norm(velocity) > 1.0)
    return start, velocity, center, draw(radius)


@SETTINGS
@given(static_encounters())
def test_static_case_is_the_replays_collision_course_test(case):
    start, velocity, center, R = case
    needed, miss, t_close = collision_course(start, velocity, center, R)
    cone = collision_cone.named(center - start, velocity, R)
    scale = np.linalg.norm(center - start)
    assert cone["miss_distance"] == pytest.approx(miss, rel=1e-9, abs=1e-9 * scale)
    assert cone["time_to_closest"] == pytest.approx(t_close, rel=1e-9, abs=1e-12 * scale)
    # away from the tangency tolerance and from t = 0 the two tests decide alike
    assume(abs(miss - R) > 10 * TANGENT_TOL * R and abs(t_close) > 1e-9)
    assert bool(cone["inside"]) == needed


def test_static_case_matches_the_geometry_cone_on_its_example():
    cone = collision_cone.named([100.0, 40.0, 0.0], [30.0, 0.0, 0.0], 50.0)
    old = geometry.cone_angles.named([0, 0, 0], [30, 0, 0], [100, 40, 0], 50.0)
    assert cone["miss_distance"] == pytest.approx(old["miss_distance"], rel=1e-14)
    assert cone["time_to_closest"] == pytest.approx(old["time_to_closest"], rel=1e-14)
    assert cone["inside"] == float(old["bearing"] < old["half_angle"]) == 1.0


def test_head_on_intruder_closes_at_the_sum_of_speeds():
    # vehicle at 75 m/s north, intruder 1500 m ahead at 25 m/s south: the relative velocity
    # is 100 m/s, the approach in 15 s, dead centre
    miss, t_cpa, rate, inside = collision_cone([1500.0, 0.0, 0.0], [100.0, 0.0, 0.0], 50.0)
    assert (miss, t_cpa, rate, inside) == (0.0, 15.0, -100.0, 1.0)
    # the same intruder overtaken at 50 m/s: relative 25 m/s, 60 s
    assert collision_cone([1500.0, 0.0, 0.0], [25.0, 0.0, 0.0], 50.0)[1] == 60.0
    # faster and pulling away: receding, never inside
    miss, t_cpa, rate, inside = collision_cone([1500.0, 0.0, 0.0], [-25.0, 0.0, 0.0], 50.0)
    assert t_cpa < 0 and rate == 25.0 and inside == 0.0
