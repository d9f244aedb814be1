"""The classical collision-cone guidance law against moving obstacles (issue 13, item 3b)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import ccm_opt
from ccm_opt import InvalidParameterError, Obstacle, Scenario, Vehicle, simulate, thesis
from ccm_opt.sim.guidance.cone_law import ConeGuidance
from ccm_opt.sim.obstacles import Track

V, R, DD, A_MAX = 30.0, 50.0, 250.0, 60.0
VEHICLE = Vehicle(a_max=A_MAX)


def _encounter(plane, heading, speed_ratio, course, miss_frac, t_cpa, side=1.0, elev=0.0):
    """An intruder whose straight relative motion passes ``miss_frac R`` from the vehicle."""
    v = V * np.array([math.cos(elev) * math.cos(heading), math.cos(elev) * math.sin(heading),
                      -math.sin(elev)])  # fmt: skip
    u = speed_ratio * V * np.array([math.cos(course), math.sin(course), 0.0])
    w = v - u
    if plane == "3d":
        perp = np.cross(w, [0.3, -0.5, 0.8])
    else:
        perp = np.cross(w, [0.0, 0.0, 1.0])
    perp = side * perp / np.linalg.norm(perp)
    start = np.array([0.0, 0.0, -100.0])
    center = start + miss_frac * R * perp + w * t_cpa  # r(t_cpa) = r0 - w t_cpa
    return Scenario(
        start=tuple(start), velocity=tuple(v), obstacle=Obstacle(tuple(center), velocity=tuple(u)),
        r_sphere=R, detection_distance=DD, plane=plane, vehicle=VEHICLE,
        avoidance="away" if plane == "3d" else None, turn=None if plane == "3d" else "right",
    )  # fmt: skip


def _fly(scenario, t_final=80.0, **kw):
    return simulate(scenario, t_final=t_final, guidance=ConeGuidance(scenario, **kw))


def _dense_min_distance(traj, k=40):
    """Least distance to the moving centre on the cubic Hermite interpolant of the samples.

    The samples carry position and velocity, so each step is interpolated at order 3
    independently of the replay (its error is ``a dt**2 / 384``-small here).
    """
    t, p, v = traj.t, traj.position, traj.velocity
    h = np.diff(t)
    keep = h > 0
    t0, h, p0, p1, v0, v1 = (
        t[:-1][keep],
        h[keep],
        p[:-1][keep],
        p[1:][keep],
        v[:-1][keep],
        v[1:][keep],
    )
    s = np.linspace(0.0, 1.0, k)[:, None, None]
    h3 = h[None, :, None]
    pos = ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * h3 * v0
           + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * h3 * v1)  # fmt: skip
    times = t0[None, :] + s[..., 0] * h[None, :]
    center = traj.scenario.obstacle.position(times)
    return float(np.linalg.norm(pos - center, axis=-1).min())


def _check_flight(traj):
    m = traj.metrics()
    assert traj.status == "ok", traj.detail
    names = [e.name for e in traj.events]
    assert names[0] == "detection" and names[-1] == "commanded line regained"
    assert _dense_min_distance(traj) >= R * (1 - 1e-6)
    assert m.min_distance >= R * (1 - 1e-6)
    a = np.linalg.norm(np.cross(traj.turn_rate, traj.velocity), axis=1)
    assert a.max() <= A_MAX * (1 + 1e-9)
    assert traj.a_lat_peak <= A_MAX * (1 + 1e-9)
    assert m.settled and m.final_offset <= 1e-6 * DD and m.final_heading_error <= 1e-6
    # the velocity is the derivative of the position (the turn is flown, not only reported)
    speed = np.linalg.norm(traj.velocity, axis=1)
    np.testing.assert_allclose(speed, V, rtol=1e-8)


def _edge_error(traj):
    """Angle between w and the cone's edge in region 2, against asin(R / |r|) (independent)."""
    inside = traj.region == 2
    c = traj.scenario.obstacle.position(traj.t[inside])
    r = c - traj.position[inside]
    w = traj.velocity[inside] - traj.scenario.obstacle.velocity(traj.t[inside])
    dist = np.linalg.norm(r, axis=1)
    far = dist > 1.2 * R  # asin is ill-conditioned at the tangent point
    beta = np.arctan2(np.linalg.norm(np.cross(r, w), axis=1), np.einsum("ij,ij->i", r, w))
    return np.abs(beta - np.arcsin(np.minimum(R / dist, 1.0)))[far], int(far.sum())


encounters = st.tuples(
    st.floats(-math.pi, math.pi),  # heading
    st.floats(0.0, 0.7),  # intruder speed / vehicle speed
    st.floats(-math.pi, math.pi),  # intruder course
    st.floats(0.0, 0.9),  # miss distance / R of the straight relative motion
    st.sampled_from([-1.0, 1.0]),  # side of the miss
)


@settings(max_examples=8, deadline=None)
@given(encounters, st.sampled_from(["horizontal", "3d"]))
def test_clearance_acceleration_and_rejoin_on_random_encounters(enc, plane):
    heading, ratio, course, miss, side = enc
    w = np.linalg.norm(np.array([math.cos(heading), math.sin(heading)]) * V
                       - ratio * V * np.array([math.cos(course), math.sin(course)]))  # fmt: skip
    t_cpa = (DD + 150.0) / w  # detection well after the start
    s = _encounter(plane, heading, ratio, course, miss, t_cpa, side, 0.2 if plane == "3d" else 0)
    traj = _fly(s, t_final=t_cpa + 80.0)
    _check_flight(traj)
    err, n = _edge_error(traj)
    if n:
        assert err.max() < 1e-6
    if plane == "horizontal":
        assert np.ptp(traj.position[:, 2]) < 1e-9  # stays in its plane


@pytest.mark.parametrize(
    ("name", "ratio", "course", "miss"),
    [("head-on", 0.5, math.pi, 0.0), ("crossing", 0.5, math.pi / 2, 0.3),
     ("overtaking", 0.4, 0.0, 0.2), ("static", 0.0, 0.0, 0.1)],
)  # fmt: skip
@pytest.mark.parametrize("plane", ["horizontal", "vertical", "3d"])
def test_encounter_classes_hold_the_edge(name, ratio, course, miss, plane):
    s = _encounter(plane if plane != "vertical" else "horizontal", 0.0, ratio, course, miss,
                   12.0 if ratio < 0.45 else 8.0)  # fmt: skip
    if plane == "vertical":  # the same encounter turned into the vertical plane
        swap = lambda x: (x[0], x[2], x[1])  # noqa: E731
        ob = s.obstacle
        s = Scenario(
            start=swap(s.start), velocity=swap(s.velocity),
            obstacle=Obstacle(swap(ob.center), velocity=swap(ob.velocity(0.0))), r_sphere=R,
            detection_distance=DD, plane="vertical", vehicle=VEHICLE, turn="up",
        )  # fmt: skip
    s = dataclasses.replace(s, detection_distance=300.0) if ratio < 0.45 else s
    traj = _fly(s, t_final=90.0)
    _check_flight(traj)
    err, n = _edge_error(traj)
    assert n > 10 and err.max() < 1e-6
    # on the edge the feedforward is zero: region 2 flies straight
    inside = traj.region == 2
    assert np.abs(traj.a_lat[inside]).max() < 1e-6 * A_MAX
    # the closest approach is the tangent point: at the sphere, where the range rate is zero
    m = traj.metrics()
    assert m.min_distance == pytest.approx(R, rel=1e-6)


def test_static_first_turn_against_closed_form():
    """Region 1 of a static encounter: a circle of radius V**2 / a_lat, ended where the
    tangent of the path is tangent to the sphere (solved here by brentq on that condition)."""
    s = thesis.scenario(1, vehicle=VEHICLE)
    traj = _fly(s, t_final=40.0)
    t_det, t_edge = traj.events[0].time, traj.events[1].time
    p0 = np.asarray(s.start) + t_det * np.asarray(s.velocity)  # detection on the straight path
    assert np.linalg.norm(np.asarray(s.obstacle.center) - p0) == pytest.approx(75.0, rel=1e-9)
    c, v0 = np.asarray(s.obstacle.center), np.asarray(s.velocity)
    speed = s.speed  # 30 sqrt(2)
    omega = A_MAX / speed
    side = -1.0 if np.cross(v0, c - p0)[2] > 0 else 1.0  # turn away from the obstacle
    axis = np.array([0.0, 0.0, side])

    def state(tau):
        a = omega * tau
        k = np.cross(axis, v0)
        pos = p0 + (np.sin(a) * v0 + (1 - np.cos(a)) * k) / omega
        vel = np.cos(a) * v0 + np.sin(a) * k
        return pos, vel

    def miss(tau):
        pos, vel = state(tau)
        return np.linalg.norm(np.cross(c - pos, vel)) / speed - R

    grid = np.linspace(0.0, math.pi / omega, 2001)
    k = int(np.flatnonzero(np.diff(np.sign([miss(x) for x in grid])) > 0)[0])
    tau = brentq(miss, grid[k], grid[k + 1], xtol=1e-14)  # the first crossing
    assert t_edge - t_det == pytest.approx(tau, abs=1e-8)
    k = np.searchsorted(traj.t, t_edge) - 1
    pos, _ = state(traj.t[k] - t_det)
    np.testing.assert_allclose(traj.position[k], pos, atol=1e-6)


def test_static_obstacle_against_the_default_law():
    """Both laws keep the sphere, a_max and the rejoin; they fly different maneuvers."""
    s = thesis.scenario(1, vehicle=VEHICLE)
    cone, ccm = _fly(s, t_final=40.0), simulate(s, t_final=40.0)
    for traj in (cone, ccm):
        assert traj.status == "ok"
        assert traj.metrics().min_distance >= R * (1 - 1e-6)
        assert traj.metrics().settled
    assert cone.a_lat_peak <= A_MAX * (1 + 1e-9)
    assert cone.metrics().min_distance == pytest.approx(R, rel=1e-9)
    assert np.abs(cone.position[-1] - ccm.position[-1]).max() > 1.0


@settings(max_examples=6, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 0.7), st.floats(-math.pi, math.pi),
       st.floats(1.05, 3.0), st.sampled_from(["horizontal", "3d"]))  # fmt: skip
def test_a_non_colliding_intruder_is_not_avoided(heading, ratio, course, miss, plane):
    w = np.linalg.norm(np.array([math.cos(heading), math.sin(heading)]) * V
                       - ratio * V * np.array([math.cos(course), math.sin(course)]))  # fmt: skip
    t_cpa = (DD + 150.0) / w
    s = _encounter(plane, heading, ratio, course, miss, t_cpa)
    traj = _fly(s, t_final=t_cpa + 5.0)
    assert [e.name for e in traj.events] == ["detection (path clear)"]
    assert traj.status == "No_Maneuver"
    np.testing.assert_array_equal(traj.turn_rate, 0.0)
    np.testing.assert_allclose(traj.velocity, np.broadcast_to(s.velocity, traj.velocity.shape),
                               rtol=0, atol=1e-9)  # fmt: skip
    assert traj.metrics().min_distance >= miss * R * (1 - 1e-9)


def test_cone_law_decides_as_the_collision_cone():
    """Detection's decision is the collision-cone test of the relative velocity."""
    for miss, expected in [(0.99, "detection"), (1.01, "detection (path clear)")]:
        s = _encounter("horizontal", 0.0, 0.5, math.pi / 2, miss, 20.0)
        traj = _fly(s, t_final=25.0)
        assert traj.events[0].name == expected


def test_too_late_a_detection_is_reported_not_hidden():
    """No reachable track keeps the sphere: the best is flown, and its shortfall reported."""
    s = _encounter("horizontal", 0.0, 0.5, math.pi, 0.0, 10.0)
    s = dataclasses.replace(s, detection_distance=60.0)
    traj = _fly(s, t_final=30.0)
    assert traj.status == "Cannot_Keep_Sphere"
    assert "Sphere_Violated" not in traj.detail and "avoidance sphere crossed" in traj.detail
    m, plan = traj.metrics(), traj.plan
    assert m.min_distance < R and not plan.feasible
    # the flown path is the planned best track: it passes where the plan said
    assert m.min_distance == pytest.approx(plan.predicted_distance, abs=1e-6 * R)
    assert f"shortfall of {R - plan.predicted_distance:.6g} m" in traj.detail
    # the detection distance that would have sufficed does: flown from it, the sphere holds
    enough = plan.sufficient_detection_distance
    assert DD > enough > s.detection_distance
    late = _fly(dataclasses.replace(s, detection_distance=enough), t_final=30.0)
    assert late.plan.feasible and late.metrics().min_distance >= R * (1 - 1e-6)


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        (dict(obstacle=Obstacle(None, motion=Track([0, 20], [[600, 0, 0], [400, 0, 0]]))),
         "obstacle.motion"),
        (dict(obstacle=Obstacle((600, 0, 0), velocity=(-10, 0, 3))), "obstacle.velocity"),
        (dict(vehicle=Vehicle()), "a_lat"),
    ],
)  # fmt: skip
def test_refuses(change, parameter):
    base = dict(start=(0, 0, 0), velocity=(30, 0, 0), obstacle=Obstacle((600, 0, 0)),
                r_sphere=R, detection_distance=DD, plane="horizontal",
                vehicle=VEHICLE)  # fmt: skip
    with pytest.raises(InvalidParameterError) as err:
        ConeGuidance(Scenario(**{**base, **change}))
    assert err.value.parameter == parameter


@pytest.mark.parametrize(("kw", "parameter"), [(dict(a_lat=70.0), "a_lat"),
                                               (dict(a_lat=-1.0), "a_lat"),
                                               (dict(gain=0.0), "gain")])  # fmt: skip
def test_refuses_bad_settings(kw, parameter):
    with pytest.raises(InvalidParameterError) as err:
        ConeGuidance(thesis.scenario(1, vehicle=VEHICLE), **kw)
    assert err.value.parameter == parameter


def test_is_a_guidance():
    assert isinstance(ConeGuidance(thesis.scenario(1, vehicle=VEHICLE)), ccm_opt.Guidance)
