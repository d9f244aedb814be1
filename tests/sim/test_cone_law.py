"""The classical collision-cone guidance law against moving obstacles (issue 13, item 3b;
issue 23: a finite turn rate reaches a conflict-free track whenever one exists on its side)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import ccm_opt
from ccm_opt import G0, InvalidParameterError, Obstacle, Scenario, Vehicle, simulate, thesis
from ccm_opt._casadi import scalar_call
from ccm_opt.models.cone import collision_cone
from ccm_opt.sim.guidance.base import detection_time
from ccm_opt.sim.guidance.cone_law import ConeGuidance, cone_command, reachable_track
from ccm_opt.sim.obstacles import Track

V, R, DD, A_MAX = 30.0, 50.0, 250.0, 60.0
VEHICLE = Vehicle(a_max=A_MAX)


def _encounter(plane, heading, speed_ratio, course, miss_frac, t_cpa, side=1.0, elev=0.0):
    """An intruder whose straight relative motion passes ``miss_frac R`` from the vehicle."""
    v = V * np.array(
        [math.cos(elev) * math.cos(heading), math.cos(elev) * math.sin(heading), -math.sin(elev)]
    )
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
        start=tuple(start),
        velocity=tuple(v),
        obstacle=Obstacle(tuple(center), velocity=tuple(u)),
        r_sphere=R,
        detection_distance=DD,
        plane=plane,
        vehicle=VEHICLE,
        avoidance="away" if plane == "3d" else None,
        turn=None if plane == "3d" else "right",
    )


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
    pos = (
        (2 * s**3 - 3 * s**2 + 1) * p0
        + (s**3 - 2 * s**2 + s) * h3 * v0
        + (-2 * s**3 + 3 * s**2) * p1
        + (s**3 - s**2) * h3 * v1
    )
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
    w = np.linalg.norm(
        np.array([math.cos(heading), math.sin(heading)]) * V
        - ratio * V * np.array([math.cos(course), math.sin(course)])
    )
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
    [
        ("head-on", 0.5, math.pi, 0.0),
        ("crossing", 0.5, math.pi / 2, 0.3),
        ("overtaking", 0.4, 0.0, 0.2),
        ("static", 0.0, 0.0, 0.1),
    ],
)
@pytest.mark.parametrize("plane", ["horizontal", "vertical", "3d"])
def test_encounter_classes_hold_the_edge(name, ratio, course, miss, plane):
    s = _encounter(
        plane if plane != "vertical" else "horizontal",
        0.0,
        ratio,
        course,
        miss,
        12.0 if ratio < 0.45 else 8.0,
    )
    if plane == "vertical":  # the same encounter turned into the vertical plane
        swap = lambda x: (x[0], x[2], x[1])  # noqa: E731
        ob = s.obstacle
        s = Scenario(
            start=swap(s.start),
            velocity=swap(s.velocity),
            obstacle=Obstacle(swap(ob.center), velocity=swap(ob.velocity(0.0))),
            r_sphere=R,
            detection_distance=DD,
            plane="vertical",
            vehicle=VEHICLE,
            turn="up",
        )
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
@given(
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 0.7),
    st.floats(-math.pi, math.pi),
    st.floats(1.05, 3.0),
    st.sampled_from(["horizontal", "3d"]),
)
def test_a_non_colliding_intruder_is_not_avoided(heading, ratio, course, miss, plane):
    w = np.linalg.norm(
        np.array([math.cos(heading), math.sin(heading)]) * V
        - ratio * V * np.array([math.cos(course), math.sin(course)])
    )
    t_cpa = (DD + 150.0) / w
    s = _encounter(plane, heading, ratio, course, miss, t_cpa)
    traj = _fly(s, t_final=t_cpa + 5.0)
    assert [e.name for e in traj.events] == ["detection (path clear)"]
    assert traj.status == "No_Maneuver"
    np.testing.assert_array_equal(traj.turn_rate, 0.0)
    np.testing.assert_allclose(
        traj.velocity, np.broadcast_to(s.velocity, traj.velocity.shape), rtol=0, atol=1e-9
    )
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
        (dict(obstacle=Obstacle((600, 0, 0), velocity=(-10, 0, 3))), "obstacle.velocity"),
        (dict(vehicle=Vehicle()), "a_lat"),
    ],
)
def test_refuses(change, parameter):
    base = dict(
        start=(0, 0, 0),
        velocity=(30, 0, 0),
        obstacle=Obstacle((600, 0, 0)),
        r_sphere=R,
        detection_distance=DD,
        plane="horizontal",
        vehicle=VEHICLE,
    )
    with pytest.raises(InvalidParameterError) as err:
        ConeGuidance(Scenario(**{**base, **change}))
    assert err.value.parameter == parameter


@pytest.mark.parametrize(
    ("kw", "parameter"),
    [(dict(a_lat=70.0), "a_lat"), (dict(a_lat=-1.0), "a_lat"), (dict(gain=0.0), "gain")],
)
def test_refuses_bad_settings(kw, parameter):
    with pytest.raises(InvalidParameterError) as err:
        ConeGuidance(thesis.scenario(1, vehicle=VEHICLE), **kw)
    assert err.value.parameter == parameter


def test_is_a_guidance():
    assert isinstance(ConeGuidance(thesis.scenario(1, vehicle=VEHICLE)), ccm_opt.Guidance)


# --------------------------------------------------------------------------------------------
# A finite turn rate (issue 23): the law turns to a reachable conflict-free track
# --------------------------------------------------------------------------------------------
SPEED, SPHERE, RATE = 60.0, 1219.0, math.radians(3.0)  # 3 deg/s, 4000 ft
A_TURN = SPEED * RATE


def _rated_encounter(ratio, course, miss, side, dd):
    """An intruder at ``ratio`` times the speed on ``course``, its straight relative motion
    passing ``miss R`` from the vehicle (on ``side``), some 500 m after detection at ``dd``."""
    v = np.array([SPEED, 0.0, 0.0])
    u = ratio * SPEED * np.array([math.cos(course), math.sin(course), 0.0])
    w = v - u
    perp = side * np.cross(w, [0.0, 0.0, 1.0]) / np.linalg.norm(w)
    start = np.array([0.0, 0.0, -1000.0])
    center = start + miss * SPHERE * perp + w * (dd + 500.0) / np.linalg.norm(w)
    return Scenario(
        start=tuple(start),
        velocity=tuple(v),
        obstacle=Obstacle(tuple(center), velocity=tuple(u)),
        r_sphere=SPHERE,
        detection_distance=dd,
        plane="horizontal",
        vehicle=Vehicle(a_max=A_TURN),
        turn="right",
    )


def _random_encounters(n, seed):
    """A seeded set of head-on, crossing and overtaking encounters (intruders up to 2.5 V)."""
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        kind = ("head-on", "crossing", "overtaking")[k % 3]
        if kind == "head-on":
            course, ratio = math.pi + rng.uniform(-0.35, 0.35), rng.uniform(0.3, 1.8)
        elif kind == "crossing":
            course, ratio = rng.choice([-1, 1]) * rng.uniform(0.35, 2.8), rng.uniform(0.3, 2.2)
        else:  # overtaken by a fast intruder, or overtaking a slow one
            course = rng.uniform(-0.35, 0.35)
            ratio = rng.uniform(1.4, 2.5) if rng.random() < 0.5 else rng.uniform(0.1, 0.6)
        miss, side, dd = rng.uniform(0.0, 0.9), rng.choice([-1.0, 1.0]), rng.uniform(3, 8)
        cases.append(
            pytest.param(kind, ratio, course, miss, side, dd * SPHERE, id=f"{seed}-{k}-{kind}")
        )
    return cases


def _track_distances(p0, v0, c0, u, side, omega, turns, samples=6001):
    """Brute force: the least distance of each track, a turn of ``turns`` at ``omega`` to
    ``side`` (+1 right) then straight, against the intruder's straight motion.

    Written with the heading angle (``v = V (cos psi, sin psi)``, ``psi' = side omega``) and
    the arc's closed form, sampled densely in time, the least sample refined by golden
    section on its two neighbouring steps: independent of the law's plan.
    """
    speed, psi0 = float(np.hypot(*v0[:2])), math.atan2(v0[1], v0[0])
    rho = speed / omega
    turns = np.asarray(turns, dtype=float)[:, None]
    reach = np.linalg.norm(c0 - p0) / max(np.linalg.norm(v0 - u), 1.0)
    span = math.pi / omega + 4.0 * reach + 200.0

    def distance(t):  # t (n_turns, n_t)
        tau = turns / omega
        psi = psi0 + side * omega * np.minimum(t, tau)
        end = psi0 + side * turns
        after = np.maximum(t - tau, 0.0)
        x = p0[0] + side * rho * (np.sin(psi) - math.sin(psi0)) + after * speed * np.cos(end)
        y = p0[1] - side * rho * (np.cos(psi) - math.cos(psi0)) + after * speed * np.sin(end)
        return np.hypot(c0[0] + u[0] * t - x, c0[1] + u[1] * t - y)

    t = np.broadcast_to(np.linspace(0.0, span, samples), (len(turns), samples))
    d = distance(t)
    k = np.argmin(d, axis=1)
    h = span / (samples - 1)
    lo, hi = np.maximum(t[0, k] - h, 0.0)[:, None], np.minimum(t[0, k] + h, span)[:, None]
    for _ in range(60):
        a, b = lo + 0.381966 * (hi - lo), lo + 0.618034 * (hi - lo)
        left = distance(a) < distance(b)
        lo, hi = np.where(left, lo, a), np.where(left, b, hi)
    return np.minimum(d.min(axis=1), distance(0.5 * (lo + hi))[:, 0])


def _detection_state(traj):
    """The detection point on the straight flight, and the intruder there."""
    s = traj.scenario
    t_det = traj.events[0].time
    u = np.asarray(s.obstacle.velocity(0.0))
    p0 = np.asarray(s.start) + t_det * np.asarray(s.velocity)
    return p0, np.asarray(s.velocity, dtype=float), np.asarray(s.obstacle.center) + t_det * u, u


def _turn_side(traj):
    """+1 when region 1 turns right (a positive turn rate about the NED down axis)."""
    return float(np.sign(traj.turn_rate[traj.region == 1, 2][0]))


def _miss_along(traj, region):
    """Miss distance of the straight relative motion at each sample of a region."""
    inside = traj.region == region
    r = traj.scenario.obstacle.position(traj.t[inside]) - traj.position[inside]
    w = traj.velocity[inside] - traj.scenario.obstacle.velocity(traj.t[inside])
    return np.linalg.norm(np.cross(r, w), axis=1) / np.linalg.norm(w, axis=1)


def _check_against_brute_force(kind, ratio, course, miss, side, dd):
    s = _rated_encounter(ratio, course, miss, side, dd)
    law = ConeGuidance(s)
    traj = simulate(s, t_final=law.horizon(), dt=0.05, guidance=law)
    if traj.plan is None or not traj.plan.needed:
        return "clear"
    p0, v0, c0, u = _detection_state(traj)
    turns = np.linspace(0.0, math.pi, 721)
    best = _track_distances(p0, v0, c0, u, _turn_side(traj), RATE, turns).max()
    flown = _dense_min_distance(traj)  # between the samples too
    if best >= SPHERE * (1 + 1e-3):  # a conflict-free track on the side the law turns to
        assert traj.status == "ok", traj.detail
        assert flown >= SPHERE * (1 - 1e-6) and traj.metrics().settled
        return "kept"
    if best <= SPHERE * (1 - 1e-3):  # none: the best reachable one, and its shortfall
        assert traj.status == "Cannot_Keep_Sphere", traj.detail
        planned = traj.plan.predicted_distance
        assert planned >= best - 1e-4 * SPHERE  # at least the brute force's best
        assert flown == pytest.approx(planned, abs=1e-6 * SPHERE)  # and flown
        assert f"shortfall of {SPHERE - planned:.6g} m" in traj.detail
        return "short"
    return "borderline"


@pytest.mark.parametrize(
    ("kind", "ratio", "course", "miss", "side", "dd"), _random_encounters(6, seed=23)
)
def test_finite_rate_keeps_the_sphere_when_a_reachable_track_does(
    kind, ratio, course, miss, side, dd
):
    """Every encounter with a conflict-free track on the side turned to keeps the sphere, and
    every other says Cannot_Keep_Sphere with the shortfall, against the brute force."""
    _check_against_brute_force(kind, ratio, course, miss, side, dd)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "ratio", "course", "miss", "side", "dd"), _random_encounters(60, seed=2023)
)
def test_finite_rate_keeps_the_sphere_on_a_larger_set(kind, ratio, course, miss, side, dd):
    _check_against_brute_force(kind, ratio, course, miss, side, dd)


@pytest.mark.parametrize(
    ("kind", "ratio", "course", "miss", "side", "dd"), _random_encounters(6, seed=24)
)
def test_reachable_track_is_the_first_conflict_free_one(kind, ratio, course, miss, side, dd):
    """The plan against the brute force: every smaller turn enters the sphere, the planned
    one is tangent to it; or, with none free, the planned one is the best."""
    s = _rated_encounter(ratio, course, miss, side, dd)
    p0 = np.asarray(s.start) + detection_time(s) * np.asarray(s.velocity)
    u = np.asarray(s.obstacle.velocity(0.0))
    c0 = np.asarray(s.obstacle.center) + detection_time(s) * u
    v0 = np.asarray(s.velocity, dtype=float)
    for sign in (-1.0, 1.0):
        track = reachable_track(c0 - p0, v0, u, SPHERE, RATE, [0, 0, sign], [0, 0, 1])
        turns = np.linspace(0.0, math.pi, 721)
        brute = _track_distances(p0, v0, c0, u, sign, RATE, turns)
        at = _track_distances(p0, v0, c0, u, sign, RATE, [track.turn])[0]
        assert at == pytest.approx(track.least_distance, abs=1e-6 * SPHERE)
        if track.feasible:
            assert track.least_distance == pytest.approx(SPHERE, rel=1e-9)
            assert np.all(brute[turns < track.turn] < SPHERE * (1 + 1e-9))
        else:
            assert brute.max() < SPHERE * (1 + 1e-6)
            assert track.least_distance >= brute.max() - 1e-6 * SPHERE
            assert track.shortfall == pytest.approx(SPHERE - track.least_distance)


def test_the_turn_goes_on_past_a_local_maximum_of_the_miss_distance():
    """A fast crossing intruder: along the turn the miss distance rises to a maximum short of
    the sphere (where the gradient law stopped and lost separation) and falls again; the
    conflict-free tracks lie past it, and the law turns on to them."""
    s = _rated_encounter(1.88, 0.869, 0.056, 1.0, 8688.0)
    traj = _fly(s, t_final=ConeGuidance(s).horizon())
    m = _miss_along(traj, 1)
    peak = int(np.argmax(m[: len(m) // 2]))
    assert 0 < peak < len(m) // 2 and m[peak] < 0.9 * SPHERE  # the premise: a local maximum
    assert m.min() < m[peak] and m[-1] == pytest.approx(SPHERE, rel=1e-6)  # past it, the edge
    assert traj.status == "ok", traj.detail
    assert traj.metrics().min_distance == pytest.approx(SPHERE, rel=1e-6)
    assert [e.name for e in traj.events] == [
        "detection",
        "cone edge reached",
        "closest approach",
        "commanded line regained",
    ]


def test_a_long_hold_past_the_closest_approach_is_integrated():
    """An intruder at 1.3 V on a near course: the hold lasts some 260 s, and the integrator
    flies past its closest approach before the event is placed (it failed there)."""
    s = _rated_encounter(1.304, 0.447, 0.413, -1.0, 7566.0)
    traj = _fly(s, t_final=ConeGuidance(s).horizon())
    assert traj.status == "ok", traj.detail
    assert traj.metrics().min_distance == pytest.approx(SPHERE, rel=1e-6)


def _hold(x, law):
    """The command of region 2 (the hold) at the state ``x``."""
    law.region = 2
    return np.asarray(cone_command(x, law.command_parameters()), dtype=float).ravel()


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-300.0, 300.0),
    st.floats(0.5, 1.5),
    st.floats(-math.pi, math.pi),
    st.floats(0.3, 2.5),
    st.floats(-math.pi, math.pi),
)
def test_the_hold_never_drives_the_miss_away_from_the_edge(
    t_cpa, miss_frac, heading, ratio, course
):
    """``d(m - R)/dt = t_cpa (n_w . a)`` (independent of the law) has the sign of ``-(m - R)``
    on both sides of the closest approach, and is zero on the edge."""
    s = _rated_encounter(0.5, math.pi, 0.0, 1.0, 5000.0)
    law = ConeGuidance(s)
    v = SPEED * np.array([math.cos(heading), math.sin(heading), 0.0])
    u = ratio * SPEED * np.array([math.cos(course), math.sin(course), 0.0])
    law.u, law.c0 = u, np.zeros(3)
    w = v - u
    side = np.cross([0.0, 0.0, 1.0], w) / np.linalg.norm(w)
    r = w * t_cpa + miss_frac * law.radius * side  # the obstacle seen from the vehicle
    a = _hold(np.concatenate([-r, v, [0.0]]), law)
    assert abs(a @ v) <= 1e-9 * np.linalg.norm(a) * SPEED + 1e-12
    n_w = -(r - (r @ w) / (w @ w) * w)
    n_w /= np.linalg.norm(n_w)
    rate = t_cpa * (n_w @ a)
    assert rate * (miss_frac - 1.0) <= 1e-12


def test_the_hold_is_continuous_where_the_velocity_turns_perpendicular_to_w():
    """Where ``v ⊥ w`` (an intruder faster than the vehicle) the direction of the hold,
    ``P_v n_w``, passes through zero: the command does too, instead of jumping."""
    s = _rated_encounter(0.5, math.pi, 0.0, 1.0, 5000.0)
    law = ConeGuidance(s)
    u = np.array([0.0, 2.0 * SPEED, 0.0])
    law.u, law.c0 = u, np.zeros(3)
    # v at heading psi: v . (v - u) = V**2 (1 - 2 sin(psi)) vanishes at psi = 30 deg
    turn = []
    for psi in np.radians(30.0) + np.array([-1e-7, 1e-7]):
        v = SPEED * np.array([math.cos(psi), math.sin(psi), 0.0])
        w = v - u
        r = 40.0 * w + 1.05 * law.radius * np.cross([0.0, 0.0, 1.0], w) / np.linalg.norm(w)
        a = _hold(np.concatenate([-r, v, [0.0]]), law)
        assert np.linalg.norm(a) < 1e-3 * A_TURN
        turn.append(np.cross(v, a)[2])
    assert turn[0] * turn[1] < 0  # through zero, not a jump between +-a_max


@pytest.mark.parametrize("offset", [np.nextafter(0.0, 1.0), 1e-13, 0.0, -1e-13])
def test_a_track_reached_at_the_closest_approach_is_the_closest_approach(offset):
    """``t_cpa`` there is rounding: ``r . w`` a few ulps either side of 0 (made here exactly,
    ``offset |w|`` with ``r_x w_x = 0``: ``t_cpa = 3.3e-15`` s for ``1e-13``, which a test
    ``t_cpa <= 0`` called the edge), never "cone edge reached"."""
    s = Scenario(
        start=(0.0, 0.0, -100.0),
        velocity=(30.0, 0.0, 0.0),
        obstacle=Obstacle((600.0, 0.0, -100.0), velocity=(-15.0, 0.0, 0.0)),
        r_sphere=R,
        detection_distance=DD,
        plane="horizontal",
        vehicle=VEHICLE,
        turn="right",
    )
    law = ConeGuidance(s)
    x0 = np.array([600.0 - 15.0 * 8.0 - DD, 0.0, -100.0, 30.0, 0.0, 0.0])
    event, _ = law.switch(8.0, x0)  # detection at t = 8 s, dd from the centre
    assert event.name == "detection" and law.region == 1
    # at t = 8 s the centre is at (480, 0, -100); the vehicle beside it, moving with w = 30 y
    state = np.array([480.0 - 20.0, -offset, -100.0, -15.0, 30.0, 0.0])
    r, w = np.array([20.0, offset, 0.0]), np.array([0.0, 30.0, 0.0])
    assert np.sign(r @ w) == np.sign(offset)  # the premise, in exact arithmetic
    cone = scalar_call(collision_cone, r, w, law.radius)
    assert 0.0 <= cone["time_to_closest"] < 1e-14 if offset >= 0 else cone["time_to_closest"] < 0
    event, _ = law.switch(8.0, state)
    assert event.name == "closest approach (edge not reached)" and law.region == 3


def test_a_track_reached_while_closing_is_held():
    s = Scenario(
        start=(0.0, 0.0, -100.0),
        velocity=(30.0, 0.0, 0.0),
        obstacle=Obstacle((600.0, 0.0, -100.0), velocity=(-15.0, 0.0, 0.0)),
        r_sphere=R,
        detection_distance=DD,
        plane="horizontal",
        vehicle=VEHICLE,
        turn="right",
    )
    law = ConeGuidance(s)
    law.switch(8.0, np.array([600.0 - 120.0 - DD, 0.0, -100.0, 30.0, 0.0, 0.0]))
    state = np.array([460.0, -1e-3, -100.0, -15.0, 30.0, 0.0])  # r . w = 0.03 m^2/s
    event, _ = law.switch(8.0, state)
    assert event.name == "cone edge reached" and law.region == 2


def test_horizon_covers_the_rejoin_of_the_default_encounters():
    """Flown to ``horizon()``, the maneuver ends on its line (the replay's default for a
    moving obstacle need not cover a return at a slow turn rate)."""
    s = _rated_encounter(0.5, math.pi, 0.3, 1.0, 4000.0)
    law = ConeGuidance(s)
    traj = simulate(s, t_final=law.horizon(), dt=0.05, guidance=law)
    assert traj.status == "ok", traj.detail
    assert traj.events[-1].name == "commanded line regained"


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        (dict(radius=0.0), "radius"),
        (dict(turn_rate=-0.1), "turn_rate"),
        (dict(turn_rate=math.inf), "turn_rate"),
        (dict(velocity=[0, 0, 0]), "velocity"),
        (dict(axis=[1, 0, 0]), "axis"),
        (dict(axis=[0, 0, 2]), "axis"),
        (dict(normal=[0, 0, 3]), "normal"),
        (dict(relative_position=[1, 2]), "relative_position"),
    ],
)
def test_reachable_track_refuses(change, parameter):
    args = dict(
        relative_position=[3000, 0, 0],
        velocity=[60, 0, 0],
        radius=1000.0,
        obstacle_velocity=[-60, 0, 0],
        turn_rate=0.1,
        axis=[0, 0, 1],
    )
    with pytest.raises(InvalidParameterError) as err:
        reachable_track(**{**args, **change})
    assert err.value.parameter == parameter


def test_a_closest_approach_inside_the_sphere_is_not_the_edge():
    """An intruder at 1.79 V seen too late: the closest approach comes inside the sphere,
    during the turn, and is logged as such (it was "cone edge reached", a ``t_cpa`` of
    rounding taken for a positive one), with the best reachable track and its shortfall."""
    s = _rated_encounter(1.787, -1.055, 0.226, 1.0, 4115.0)
    law = ConeGuidance(s)
    traj = simulate(s, t_final=law.horizon(), dt=0.05, guidance=law)
    assert [e.name for e in traj.events] == [
        "detection",
        "closest approach (edge not reached)",
        "commanded line regained",
    ]
    assert traj.status == "Cannot_Keep_Sphere"
    assert _dense_min_distance(traj) == pytest.approx(
        traj.plan.predicted_distance, abs=1e-6 * SPHERE
    )
    assert traj.plan.predicted_distance < 0.9 * SPHERE


def test_the_cone_law_looks_again_at_an_intruder_that_turns_after_a_clear_detection():
    # the trust issue's turning intruder: clear at detection (23 s), it turns at 30 s onto a
    # course through the vehicle's path; the cone law predicts from its new velocity there,
    # turns to a conflict-free track, and keeps the sphere (it could not fly a Track before)
    track = Track((0, 30, 80), ((1500, 600, 0), (2700, 600, 0), (2700, -1400, 0)))
    s = Scenario(
        (0, 0, 0),
        (60, 0, 0),
        Obstacle(None, 20.0, motion=track),
        150.0,
        1200.0,
        vehicle=Vehicle(a_max=2 * G0),
    )
    law = ConeGuidance(s)
    traj = simulate(s, guidance=law)
    names = [(e.time, e.name) for e in traj.events]
    assert names[0][1] == "detection (path clear)"
    assert names[1] == (30.0, "prediction changed: re-planned")
    assert traj.metrics().clearance >= -1e-6 * 150.0, traj.detail
    assert traj.status == "ok", traj.detail
