"""The three-arc CCM against a moving obstacle (sim/guidance/intruder.py): detection on the
obstacle's motion, the cone test in relative velocity, the clearance of the flown path against
the moving centre (hypothesis, planar and 3D, checked densely with a dip bound), the static
limit, encounters that cannot be won, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import G0, InvalidParameterError, Obstacle, Scenario, Track, Vehicle, simulate
from ccm_opt.sim.guidance.intruder import IntruderGuidance, intruder_signals, plan_intruder
from ccm_opt.sim.obstacles import REVISION_PERIOD
from ccm_opt.sim.trajectory import CONTACT_TOL, STATUSES
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.thesis import scenario as thesis_scenario

V, RS = 30.0, 50.0
SETTINGS = settings(max_examples=8, deadline=None)


def crossing(speed_ratio, angle, miss, dd=200.0, a_max=80.0, plane="horizontal", **kw):
    """An intruder crossing the commanded line (north, at V) at ``angle``, aimed so that the
    straight relative motion misses by ``miss`` (a closed form, not the code under test)."""
    u = speed_ratio * V * np.array([math.cos(angle), math.sin(angle), 0.0])
    w = np.array([V, 0.0, 0.0]) - u  # relative velocity
    e = w / np.linalg.norm(w)
    normal = np.array([-e[1], e[0], 0.0])
    t_meet = 20.0  # the relative closest approach 20 s after the start
    # relative position r(t) = r0 - w t must be miss * normal at t_meet
    r0 = miss * normal + w * t_meet
    obstacle = Obstacle(r0.tolist(), 5.0, velocity=u.tolist())
    data = dict(
        start=[0.0, 0.0, 0.0],
        velocity=[V, 0.0, 0.0],
        r_sphere=RS,
        detection_distance=dd,
        obstacle=obstacle,
        plane=plane,
        vehicle=ccm_opt.Vehicle(a_max=a_max),
        **kw,
    )
    return Scenario(**data)


def fly_densely(scenario):
    """The replay at dt = 2 ms up to 2 s after the rejoin (a coarse replay finds it)."""
    coarse = simulate(scenario, dt=0.05)
    t_end = coarse.event_time(4)
    t_final = t_end + 2.0 if math.isfinite(t_end) else coarse.t[-1]
    return simulate(scenario, t_final=t_final, dt=0.002)


def dense_min_distance(traj) -> float:
    """Least distance to the moving centre, with the dip between samples bounded.

    Between two samples ``|r|`` has ``|d2|r|/dt2| <= |r'|**2 / |r| + |r''|``; the minimum of
    the samples less ``M dt**2 / 8`` is a lower bound of the continuous minimum.
    """
    s = traj.scenario
    c = s.obstacle.position(traj.t)
    d = np.linalg.norm(traj.position - c, axis=1)
    rel_speed = np.linalg.norm(traj.velocity - s.obstacle.velocity(traj.t), axis=1).max()
    a = np.abs(traj.a_lat).max()
    dt = np.diff(traj.t).max()
    bound = (rel_speed**2 / d.min() + a) * dt**2 / 8
    return float(d.min() - bound)


# ------------------------------------------------------------------ signals and decision
def test_intruder_signals_follow_a_track_as_a_sum_of_ramps():
    track = Track([-5.0, 4.0, 30.0], [[400, 0, 0], [310, 0, 0], [310, 260, 0]])
    obstacle = Obstacle(None, motion=track)
    g = IntruderGuidance(thesis_scenario(1).replace(obstacle=obstacle))
    q = g.signal_parameters()
    for t in (0.0, 2.0, 4.0, 9.5, 35.0):
        x = [0.0, 0.0, 0.0, 30.0, 0.0, 0.0, t]
        detection = intruder_signals(1).named(x, q)["detection"]
        expected = np.linalg.norm(track.position(t)) - thesis_scenario(1).detection_distance
        assert detection == pytest.approx(expected, abs=1e-9)


@given(ratio=st.floats(0.1, 0.8), angle=st.floats(-math.pi, math.pi), miss=st.floats(60.0, 150.0))
@SETTINGS
def test_an_intruder_on_a_non_colliding_course_is_not_avoided(ratio, angle, miss):
    scenario = crossing(ratio, angle, miss)
    assume(np.linalg.norm(np.subtract(scenario.obstacle.center, scenario.start)) > 250)
    traj = simulate(scenario, t_final=40.0, dt=0.05)
    assert traj.status in ("No_Maneuver", "No_Detection")
    assert [e.region_to for e in traj.events] in ([0], [])
    if traj.plan is not None:  # the decision is the relative miss distance
        assert traj.plan.miss_distance == pytest.approx(miss, rel=1e-6)


def test_detection_is_where_the_moving_centre_is():
    scenario = crossing(0.5, math.radians(120), 10.0)
    traj = simulate(scenario, t_final=40.0)
    t_det = traj.events[0].time
    p = np.asarray(scenario.start) + t_det * np.asarray(scenario.velocity)
    gap = np.linalg.norm(p - scenario.obstacle.position(t_det))
    assert gap == pytest.approx(scenario.detection_distance, abs=1e-6)


# ------------------------------------------------------------------ the clearance property
@given(
    ratio=st.floats(0.0, 0.7),
    angle=st.floats(-math.pi, math.pi),
    miss=st.floats(0.0, 45.0),
    side=st.sampled_from([-1.0, 1.0]),
)
@SETTINGS
def test_a_feasible_plan_keeps_the_sphere_clear_of_the_moving_obstacle(ratio, angle, miss, side):
    assume(ratio > 0.02)
    scenario = crossing(ratio, angle, side * miss, dd=250.0)
    traj = fly_densely(scenario)
    plan = traj.plan
    assume(plan is not None and plan.needed and plan.feasible)
    assert traj.status == "ok", traj.detail
    assert dense_min_distance(traj) >= RS * (1 - 1e-6)
    assert traj.metrics().peak_a_lat_max <= scenario.vehicle.a_max * (1 + 1e-9)
    assert traj.metrics().settled  # back on the commanded line, with its heading
    assert traj.geometry_error() < 1e-4  # the integrator flew the planned arcs


@pytest.mark.slow
@given(ratio=st.floats(0.05, 0.6), angle=st.floats(-math.pi, math.pi), miss=st.floats(0, 40))
@SETTINGS
def test_the_clearance_holds_in_3d(ratio, angle, miss):
    scenario = crossing(ratio, angle, miss, dd=250.0, plane="3d", avoidance="vertical")
    traj = fly_densely(scenario)
    plan = traj.plan
    assume(plan is not None and plan.needed and plan.feasible)
    assert traj.status == "ok", traj.detail
    assert dense_min_distance(traj) >= RS * (1 - 1e-6)
    assert traj.metrics().settled


def test_the_planning_radius_is_the_smallest_that_keeps_the_sphere():
    """Against brute force: the plan at R' keeps r_sphere; at R' (1 - 1e-4) on the same side
    and passage it would not (the distance on a fine grid of the closed-form arcs)."""
    scenario = crossing(0.5, math.radians(100), 0.0, dd=250.0)
    traj = simulate(scenario, dt=0.01)
    plan = traj.plan
    assert plan.feasible and plan.planning_radius > RS
    t = np.linspace(plan.detection_time, traj.t[-1], 200_001)
    pos = ccm_opt.sim.guidance.planar.planned_path(scenario, plan, t)[0]
    d = np.linalg.norm(pos - scenario.obstacle.position(t), axis=1)
    assert d.min() >= RS * (1 - 1e-9)
    assert d.min() == pytest.approx(RS, rel=1e-5)  # tight: no larger radius than needed


# ------------------------------------------------------------------ static limit
@pytest.mark.parametrize("number", [1, 2, 3])
def test_a_plan_against_an_obstacle_at_rest_is_the_thesis_geometry(number):
    scenario = thesis_scenario(number)
    reference = simulate(scenario)
    plan = reference.plan
    mine = plan_intruder(
        scenario, plan.detection_point, scenario.velocity, time=plan.detection_time
    )
    assert mine.needed and mine.feasible
    assert mine.planning_radius == pytest.approx(scenario.r_sphere, rel=1e-9)
    np.testing.assert_allclose(mine.passage_point, scenario.obstacle.center, atol=1e-9)
    assert mine.r2 == pytest.approx(plan.r2, rel=1e-9)


@pytest.mark.parametrize("number", [1, 3])
def test_an_obstacle_at_rest_replays_as_today(number):
    static = thesis_scenario(number)
    at_rest = static.replace(obstacle=Obstacle(static.obstacle.center, velocity=[0, 0, 0]))
    a, b = simulate(static), simulate(at_rest)
    np.testing.assert_allclose(a.position, b.position, rtol=0, atol=1e-9)
    assert a.events == b.events


# ------------------------------------------------------------------ cannot be won
@pytest.mark.parametrize(
    "ratio, angle, dd",
    [(0.9, math.pi, 120.0), (1.5, math.radians(90), 120.0), (0.6, math.pi, 80.0)],
    ids=["head-on", "crossing-faster", "head-on-short-dd"],
)
def test_an_encounter_that_cannot_be_won_says_so(ratio, angle, dd):
    scenario = crossing(ratio, angle, 0.0, dd=dd, a_max=30.0)
    traj = simulate(scenario, dt=0.01)
    plan = traj.plan
    assert plan.needed and not plan.feasible
    assert traj.status in ("Cannot_Keep_Sphere", "Collision")
    assert "Cannot_Keep_Sphere" in STATUSES and "would have sufficed" in traj.detail
    assert plan.predicted_distance < RS
    assert plan.sufficient_detection_distance > dd
    if math.isfinite(plan.sufficient_detection_distance):  # it does suffice
        longer = scenario.replace(detection_distance=plan.sufficient_detection_distance * 1.01)
        assert simulate(longer, dt=0.01).plan.feasible


def test_separation_is_measured_to_the_surface_of_the_moving_obstacle():
    traj = simulate(crossing(0.5, math.radians(100), 0.0, dd=250.0), dt=0.01)
    m, s = traj.metrics(), traj.scenario
    d = np.linalg.norm(traj.position - s.obstacle.position(traj.t), axis=1)
    assert m.clearance == pytest.approx(d.min() - RS, abs=1e-12)
    # between samples too: below the least sample (1.2e-4 m here, the relative motion steps
    # about 1 m a sample), and at the least sample of a replay fifty times finer (whose own
    # sampling error is about 2e-9 m)
    assert m.separation < d.min() - s.obstacle.radius - 1e-5
    fine = simulate(s, dt=0.0002)
    d_fine = np.linalg.norm(fine.position - s.obstacle.position(fine.t), axis=1)
    assert m.separation == pytest.approx(d_fine.min() - s.obstacle.radius, abs=1e-7)


# ------------------------------------------------------------------ refusals
def test_the_thesis_form_refuses_a_moving_obstacle():
    with pytest.raises(InvalidParameterError) as err:
        simulate(crossing(0.5, 2.0, 0.0), form="thesis")
    assert err.value.parameter == "form"


def test_an_intruder_that_starts_inside_the_sphere_is_refused():
    with pytest.raises(InvalidParameterError) as err:
        Scenario(
            start=[0, 0, 0],
            velocity=[V, 0, 0],
            r_sphere=RS,
            detection_distance=200.0,
            obstacle=Obstacle([30, 0, 0], velocity=[-10, 0, 0]),
        )
    assert err.value.parameter == "start"


@pytest.mark.parametrize(("speed", "dt"), [(250.0, 0.05), (100.0, 0.25), (200.0, 1.0)])
def test_a_fast_intruder_through_the_vehicle_between_samples_is_a_collision(speed, dt):
    # the intruder crosses the path at `speed` and passes through the vehicle's position at
    # t* = 40.5 dt, half-way between two samples: both samples beside it are
    # dt/2 sqrt(30^2 + speed^2) > 6 m away, beyond its 2 m radius (and outside dd = 4 m,
    # so nothing is detected); the relative chord between them goes through the centre
    t_star = 40.5 * dt
    ob = Obstacle((30.0 * t_star, -speed * t_star, 0.0), 2.0, velocity=(0.0, speed, 0.0))
    s = Scenario((0, 0, 0), (30, 0, 0), ob, 3.0, 4.0)
    traj = simulate(s, dt=dt)
    gaps = np.linalg.norm(traj.position - ob.position(traj.t), axis=1)
    assert gaps.min() > 3 * ob.radius  # the premise: no sample comes near
    m = traj.metrics()
    assert m.collision and traj.status == "Collision"
    assert m.separation < -0.99 * ob.radius  # the pass is through the centre, to 2 cm


# ------------------------------------------------------------- an intruder that turns later
def _turns_after_clear_detection(motion=None):
    """The intruder is 600 m off the path and parallel to it when detected (no threat); at
    30 s it turns onto a course that crosses the vehicle's path where the vehicle will be."""
    track = Track((0, 30, 80), ((1500, 600, 0), (2700, 600, 0), (2700, -1400, 0)))
    obstacle = (
        Obstacle(track.position(0.0).tolist(), 20.0, motion=motion)
        if motion
        else (Obstacle(None, 20.0, motion=track))
    )
    return Scenario([0, 0, 0], [60, 0, 0], obstacle, 150.0, 1200.0, vehicle=Vehicle(a_max=2 * G0))


def test_an_intruder_that_turns_after_a_clear_detection_is_watched_and_avoided():
    # detected at 23 s on a course that clears the path; the law looks again at its turn at
    # 30 s, finds a threat, and flies a maneuver from there (it flew on into it before)
    traj = simulate(_turns_after_clear_detection())
    names = [(round(e.time, 6), e.name) for e in traj.events]
    assert names[0][1] == "detection (path clear)"
    assert names[1] == (30.0, "prediction changed: re-planned")
    assert traj.status == "ok", traj.detail
    assert traj.metrics().clearance >= -CONTACT_TOL * 150.0
    assert traj.metrics().separation > 129.9


@dataclasses.dataclass(frozen=True)
class _Replayed:
    """A user's motion model that flies a track: its changes are not known in advance."""

    track: Track

    def displacement(self, t):
        return self.track.displacement(t)

    def velocity(self, t):
        return self.track.velocity(t)


def test_a_users_turning_motion_is_looked_at_every_revision_period():
    scenario = _turns_after_clear_detection(
        _Replayed(Track((0, 30, 80), ((1500, 600, 0), (2700, 600, 0), (2700, -1400, 0))))
    )
    traj = simulate(scenario)
    replans = [e.time for e in traj.events if e.name.startswith("prediction changed")]
    # looked at every REVISION_PERIOD from the detection at 23 s (24, 25, ... s): the first
    # look at or after the turn is at 30 s, where the velocity is the new segment's
    assert REVISION_PERIOD == 1.0
    assert replans and replans[0] == pytest.approx(30.0, abs=1e-9)
    assert traj.metrics().clearance >= -CONTACT_TOL * 150.0


@pytest.mark.parametrize("t_turn", [12.0, 14.0, 16.0])
def test_a_maneuver_that_no_longer_keeps_the_sphere_is_re_planned(t_turn):
    # head-on, detected at 11.7 s; at t_turn the intruder turns 53 deg towards the side the
    # vehicle avoids on: the maneuver in force would cut its sphere (by 55 to 94 m before),
    # so the law re-plans from there (or leaves the maneuver when straight flight clears)
    c0 = np.array([1200.0, 20.0, 0.0])
    p1 = c0 + np.array([-20.0, 0.0, 0.0]) * t_turn
    p2 = p1 + np.array([-12.0, -16.0, 0.0]) * 60
    track = Track((0.0, t_turn, t_turn + 60.0), (tuple(c0), tuple(p1), tuple(p2)))
    s = Scenario(
        [0, 0, 0],
        [40, 0, 0],
        Obstacle(None, 10.0, motion=track),
        100.0,
        500.0,
        vehicle=Vehicle(a_max=3 * G0),
    )
    traj = simulate(s)
    changed = [e for e in traj.events if e.name.startswith("prediction changed")]
    assert len(changed) >= 1 and changed[0].time == pytest.approx(t_turn, abs=1e-12)
    assert changed[0].region_from in (1, 2, 3)
    assert traj.metrics().clearance >= -CONTACT_TOL * 100.0, traj.detail
    assert traj.status in ("ok", "Not_Rejoined"), traj.detail


def test_an_intruder_overtaken_at_1_m_per_s_keeps_the_sphere_to_the_contact_tolerance():
    # closing at 1 m/s the virtual obstacle lies 45 km ahead and region 1 lasts 600 s: with
    # positions integrated relative to each call's start (not the region's) the flight
    # follows the plan to 4e-5 m and keeps r_sphere (it entered it by 0.27 mm, 1.8 CONTACT_TOL
    # r_sphere, integrating tens of km under one relative tolerance)
    from ccm_opt.sim.guidance.planar import planned_path

    s = intruder_scenario("overtaking", 74.0)
    traj = simulate(s)
    assert traj.status == "ok", traj.detail
    planned = planned_path(s, traj.plan, traj.t, "curvature")[0]
    assert np.max(np.linalg.norm(planned - traj.position, axis=1)) < 1e-3
    assert traj.metrics().clearance >= -CONTACT_TOL * s.r_sphere


def test_cannot_keep_sphere_says_what_the_intruder_law_searched():
    traj = simulate(intruder_scenario("oblique", 75.0))
    assert traj.status == "Cannot_Keep_Sphere"
    assert "no three-arc maneuver the intruder law searched" in traj.detail
    assert "planning radii from r_sphere to the detection range" in traj.detail


def test_a_sphere_off_the_maneuvers_plane_is_not_flown_around_in_it():
    # |p| >= r_sphere: the sphere does not cut the plane, so even a maneuver asked for
    # (needed=True, as the intruder law's fallback asks) is not needed in it; this once
    # raised a math domain error from sqrt(r_sphere**2 - p**2)
    from ccm_opt.sim.guidance.planar import plan_about

    s = thesis_scenario(3)
    ahead = np.array([100.0, 0.0, 0.0])

    def plan(center):
        return plan_about(s, [0, 0, 0], [30, 0, 0], "curvature", 0.0, center, 50.0, needed=True)

    normal = plan(ahead).normal  # the maneuver plane's normal
    off, near = plan(ahead + 60.0 * normal), plan(ahead + 30.0 * normal)
    assert abs(off.out_of_plane) == pytest.approx(60.0) and not off.needed
    assert near.needed and near.r_effective == pytest.approx(40.0)  # sqrt(50**2 - 30**2)


def test_an_intruder_whose_fallback_plane_misses_it_flies_to_a_status():
    sc = Scenario(
        (0, 0, 0),
        (4.036425477528525, -28.942102251308967, -1.350226259178655),
        Obstacle(
            (357.1761404179587, 488.00882558067417, -115.42345871915107),
            10.0,
            velocity=(-1.4184199096744268, -38.50544499603054, 0.7930485755919692),
        ),
        152.4,
        600.0,
        plane="3d",
        vehicle=Vehicle(a_max=G0),
    )
    flown = simulate(sc)
    assert flown.status == "Cannot_Keep_Sphere"
    assert "detection distance of inf m would have sufficed" in flown.detail
