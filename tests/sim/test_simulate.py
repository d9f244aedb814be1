"""The integrator replay against the closed-form three-arc geometry (circles and lines)."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ccm_opt import Obstacle, ReplaySettings, Scenario, Sensor, Vehicle
from ccm_opt.cli.simulate import add_simulate_command
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import G0, energy_integral, maneuver, sharp_maneuver
from ccm_opt.models.kinematics import velocity_ned
from ccm_opt.sim.guidance import plane_frame
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.thesis import scenario as thesis_scenario

V = 30 * math.sqrt(2)
T_DET = (150 * math.sqrt(2) - 75.0) / V  # Tables 1-2: obstacle on the path, dd = 75 m
CURVATURE_EVENTS = ["detection", "tangent point", "leave avoidance circle"]


@pytest.fixture(scope="module", params=[1, 2])
def thesis(request):
    return thesis_scenario(request.param)


def test_thesis_replay_is_the_three_arc_geometry(thesis):
    traj = simulate(thesis)
    assert traj.status == "ok"
    assert [e.name for e in traj.events] == [*CURVATURE_EVENTS, "commanded heading regained"]
    assert traj.geometry_error() < 1e-4
    m = traj.metrics()
    assert m.min_distance == pytest.approx(50.0, abs=1e-6)
    assert m.rejoin_offset < 1e-6 and m.rejoin_heading_error < 1e-6
    # switch times: detection, then the closed-form durations of the arcs
    durations = maneuver(V, 75.0, 50.0)[3]
    expected = T_DET + np.concatenate([[0.0], np.cumsum(durations)])
    np.testing.assert_allclose([e.time for e in traj.events], expected, atol=1e-7)
    # metrics against the closed forms of geometry.py
    assert m.energy == pytest.approx(energy_integral(V, 75.0, 50.0), rel=1e-6)
    assert m.maneuver_duration == pytest.approx(durations.sum(), abs=1e-7)
    assert m.path_length == pytest.approx(V * durations.sum(), rel=1e-7)
    assert m.time_lost == pytest.approx(durations.sum() - 150.0 / V, abs=1e-6)
    a = maneuver(V, 75.0, 50.0)[4]
    np.testing.assert_allclose(m.peak_a_lat[1:4], a, rtol=1e-6)
    assert m.peak_a_lat[0] == 0.0 and m.peak_a_lat[4] == 0.0


def test_thesis_sharp_turn_jumps_by_alpha(thesis):
    traj = simulate(thesis, "sharp")
    assert traj.status == "ok" and traj.geometry_error() < 1e-4
    alpha = math.asin(50.0 / 75.0)  # Eq. 4.1
    jumps = [e.heading_jump for e in traj.events]
    np.testing.assert_allclose([jumps[0], jumps[-1]], [alpha, alpha], atol=1e-7)
    m = traj.metrics()
    assert m.min_distance == pytest.approx(50.0, abs=1e-6)
    assert m.maneuver_duration == pytest.approx(sharp_maneuver(V, 75.0, 50.0)[6], abs=1e-7)
    np.testing.assert_allclose(m.peak_a_lat[1:4], [0.0, V**2 / 50.0, 0.0], atol=1e-6)


def test_heading_and_elevation_follow_the_plane():
    h = simulate(thesis_scenario(1))
    v = simulate(thesis_scenario(2))
    assert np.ptp(h.elevation) < 1e-9 and np.ptp(h.heading) > 1.0
    # the vertical plane keeps the heading (flipping by 180 deg past the vertical)
    folded = np.minimum(np.abs(v.heading), np.abs(np.abs(v.heading) - math.pi))
    np.testing.assert_allclose(folded, 0.0, atol=1e-9)
    assert np.ptp(v.elevation) > 1.0
    # the in-plane angle is continuous and turns by chi1, -2 chi1, chi1 (Eq. 4.17)
    chi1 = maneuver(V, 75.0, 50.0)[6]
    for traj, start in [(h, math.pi / 4), (v, -math.pi / 4)]:
        ends = [traj.plane_angle[np.flatnonzero(traj.region == r)[-1]] for r in (1, 2, 3)]
        np.testing.assert_allclose(ends, start + np.array([chi1, -chi1, 0.0]), atol=1e-7)
    assert h.a_lat[h.region == 1].min() > 0 and h.a_lat[h.region == 2].max() < 0
    np.testing.assert_allclose(np.linalg.norm(h.velocity, axis=1), V, rtol=1e-8)


def test_tighter_tolerance_tightens_the_geometry_error():
    s = thesis_scenario(1)
    errors = [simulate(s, abstol=tol, reltol=tol).geometry_error() for tol in (1e-7, 1e-9, 1e-12)]
    assert errors[0] > 10 * errors[1] > 100 * errors[2]


def test_switches_do_not_depend_on_the_output_grid():
    s = thesis_scenario(1)
    fine = [e.time for e in simulate(s, dt=0.01).events]
    coarse = [e.time for e in simulate(s, dt=0.37).events]
    np.testing.assert_allclose(coarse, fine, atol=1e-7)


def _random_scenario(plane, heading, elevation, speed, r_sphere, ratio, gap, h, p, start):
    """An encounter built in the plane's own frame: obstacle ahead, offset h and p."""
    gamma = 0.0 if plane == "horizontal" else elevation
    velocity = velocity_ned(speed, heading, gamma)
    probe = Scenario(start, velocity, Obstacle(np.add(start, 1e4)), 1.0, 2.0, plane=plane)
    tangent, side = plane_frame(probe)
    normal = np.cross(tangent, side)
    dd = ratio * r_sphere
    center = np.add(start, (dd + gap) * tangent + h * r_sphere * side + p * r_sphere * normal)
    return Scenario(start, velocity, Obstacle(center), r_sphere, dd, plane=plane)


scenarios = st.builds(
    _random_scenario,
    plane=st.sampled_from(["horizontal", "vertical"]),
    heading=st.floats(-math.pi, math.pi),
    elevation=st.floats(-1.2, 1.2),
    speed=st.floats(5.0, 250.0),
    r_sphere=st.floats(5.0, 400.0),
    ratio=st.floats(1.15, 5.0),
    gap=st.floats(0.0, 300.0),
    h=st.floats(-0.8, 0.8),
    p=st.floats(-0.5, 0.5),
    start=st.tuples(*[st.floats(-5e3, 5e3)] * 3),
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=scenarios, sharp=st.booleans())
def test_random_scenarios_follow_the_closed_form(scenario, sharp):
    traj = simulate(scenario, "sharp" if sharp else "curvature")
    assert traj.status == "ok", traj.status
    assert traj.geometry_error() < 1e-4
    m = traj.metrics()
    assert m.min_distance == pytest.approx(scenario.r_sphere, abs=1e-5)
    assert m.rejoin_offset < 1e-5 and m.rejoin_heading_error < 1e-6
    assert traj.plan.needed and traj.events[-1].region_to == 4


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=scenarios, sharp=st.booleans())
def test_random_scenarios_settle_a_detection_distance_past_the_obstacle(scenario, sharp):
    """Sec. 5.1's distance rule ends region 3 where the heading rule does, off-path too."""
    maneuver = "sharp" if sharp else "curvature"
    traj = simulate(scenario, maneuver, transition="distance")
    assert traj.status == "ok", traj.detail
    assert traj.events[-1].name == "settled at the detection distance"
    assert traj.geometry_error() < 1e-4
    k = np.flatnonzero(traj.region == 3)[-1]
    center = np.asarray(scenario.obstacle.center)
    dd, s = traj.plan.detection_distance, scenario
    assert np.linalg.norm(traj.position[k] - center) == pytest.approx(dd, rel=1e-9, abs=1e-7)
    # the mirror image of the detection point about the normal through the obstacle
    tangent = traj.plan.tangent
    mirror = traj.plan.detection_point + 2 * (traj.plan.along * tangent)
    assert np.linalg.norm(traj.position[k] - mirror) < 1e-4  # as geometry_error
    # the two rules cross at the same point, to the replay's accuracy of position (1e-4 m)
    heading = simulate(scenario, maneuver)
    assert traj.events[-1].time == pytest.approx(heading.events[-1].time, abs=1e-4 / s.speed)


@settings(max_examples=15, deadline=None)
@given(scenario=scenarios, u=st.floats(0.02, 0.98))
def test_path_clear_flies_straight(scenario, u):
    """Detected (miss < dd) but the collision-cone test finds the path clear (miss > R)."""
    rs, dd = scenario.r_sphere, scenario.detection_distance
    tangent, side = plane_frame(scenario)
    center = np.asarray(scenario.start) + (2 * dd) * tangent + (rs + u * (dd - rs)) * side
    s = scenario.replace(obstacle=Obstacle(center))
    traj = simulate(s, dt=max(0.01, dd / s.speed / 50))
    assert np.all(traj.region == 0)
    assert [e.name for e in traj.events] == ["detection (path clear)"]
    assert traj.status == "No_Maneuver" and "clears the avoidance zone" in traj.detail
    assert traj.geometry_error() < 1e-6


def test_a_max_violation_is_flagged_not_clipped():
    s = thesis_scenario(1, vehicle=Vehicle(a_max=3 * G0))
    traj = simulate(s)
    r2 = (75.0**2 - 50.0**2) / 100.0
    assert traj.exceeds_a_max and traj.a_lat_peak == pytest.approx(V**2 / r2, rel=1e-12)
    assert traj.status == "A_Max_Exceeded" and "a_max exceeded" in traj.detail
    assert traj.geometry_error() < 1e-4
    assert not simulate(thesis_scenario(1, vehicle=Vehicle(a_max=6 * G0))).exceeds_a_max


def test_discrete_guidance_switches_on_its_samples():
    s = thesis_scenario(1)
    rate = 20.0
    traj = simulate(s, guidance_rate=rate)
    times = np.array([e.time for e in traj.events])
    np.testing.assert_allclose(times * rate, np.round(times * rate), atol=1e-6)
    exact = [e.time for e in simulate(s).events]
    assert np.all(times >= np.array(exact) - 1e-9) and np.all(times < np.array(exact) + 0.3)
    m = traj.metrics()
    assert m.min_distance < 50.0 + 1.0 and not m.sphere_crossed
    # switched late on its samples, region 3 overshoots the commanded heading: the vehicle
    # ends off the line, and the status says so (judged on the samples, not on the switches)
    assert m.maneuver_complete and not m.settled and m.final_offset > 1.0
    assert traj.status == "Not_Rejoined" and "off the commanded line" in traj.detail


def test_start_inside_detection_distance():
    s = thesis_scenario(1)
    start = (150 - 60 / math.sqrt(2), 150 - 60 / math.sqrt(2), 10.0)
    traj = simulate(s.replace(start=start))
    assert traj.events[0].time == 0.0 and traj.plan.detection_distance == pytest.approx(60.0)
    assert traj.geometry_error() < 1e-4
    assert traj.metrics().min_distance == pytest.approx(50.0, abs=1e-6)


def test_short_t_final_is_incomplete():
    traj = simulate(thesis_scenario(1), t_final=5.0)
    assert traj.status == "Simulation_Incomplete" and traj.t[-1] == 5.0
    assert "came before the rejoin" in traj.detail
    assert math.isnan(traj.metrics().maneuver_duration) and not traj.metrics().settled
    early = simulate(thesis_scenario(1), t_final=1.0)
    assert early.status == "No_Detection" and early.detail == "no detection before t_final=1 s"


def test_samples_and_dataframes():
    traj = simulate(thesis_scenario(1), dt=0.05)
    df = traj.to_dataframe()
    assert list(df.columns[:4]) == ["t", "north", "east", "down"]
    assert len(df) == len(traj.t) and np.all(np.diff(traj.t) >= 0)
    assert set(np.unique(traj.region)) == {0, 1, 2, 3, 4}
    assert len(traj.events_dataframe()) == 4
    assert traj.metrics().to_series()["peak_a_lat_region2"] == pytest.approx(36.0, rel=1e-6)
    assert traj.r_sphere == 50.0 and traj.radius_source == "given"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(maneuver="loop"), "maneuver"),
        (dict(dt=0.0), "dt"),
        (dict(dt=math.nan), "dt"),
        (dict(t_final=-1.0), "t_final"),
        (dict(guidance_rate=0.0), "guidance_rate"),
        (dict(method="euler"), "method"),
        (dict(event_tol=0.0), "event_tol"),
    ],
)
def test_bad_options_raise_before_work(kwargs, field):
    with pytest.raises(InvalidParameterError) as err:
        simulate(thesis_scenario(1), **kwargs)
    assert err.value.parameter == field
    with pytest.raises(InvalidParameterError):
        simulate("thesis-1")


def test_unknown_integrator_option_is_a_type_error():
    with pytest.raises(TypeError, match=r"abstol_typo.*did you mean abstol"):
        simulate(thesis_scenario(1), abstol_typo=1e-8)
    # a misspelled keyword of simulate itself: named, with simulate's own keywords listed
    with pytest.raises(
        TypeError,
        match=r"simulate\(\) got an unexpected keyword argument "
        r"'t_finl' \(it takes scenario, maneuver, t_final, dt, ",
    ):
        simulate(thesis_scenario(1), t_finl=10)


@pytest.mark.parametrize("method", ["rk", "collocation"])
def test_other_casadi_integrators(method):
    traj = simulate(thesis_scenario(1), method=method, dt=0.005)
    assert traj.status == "ok" and traj.geometry_error() < 1e-3


def test_flies_the_chosen_radius():
    optimize = pytest.importorskip("ccm_opt.optimize")
    vehicle = Vehicle(a_max=10 * G0)
    s = thesis_scenario(
        1, r_sphere="optimal", vehicle=vehicle, obstacle=Obstacle((150, 150, 10), 10.0)
    )
    traj = simulate(s)
    sol = optimize.optimize_radius(V, 75.0, 10.0, vehicle.a_max)
    assert traj.r_sphere == pytest.approx(sol.r_sphere, rel=1e-9)
    assert traj.radius_source.startswith("optimize_radius(")
    assert traj.metrics().min_distance == pytest.approx(sol.r_sphere, abs=1e-6)
    assert not traj.exceeds_a_max


def test_cli_prints_metrics_and_writes_files(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    add_simulate_command(parser.add_subparsers())
    path = thesis_scenario(2).to_toml(tmp_path / "t2.toml")
    png, csv = tmp_path / "out.png", tmp_path / "out.csv"
    argv = ["simulate", "--scenario", str(path), "--maneuver", "sharp", "--plot", str(png)]
    args = parser.parse_args([*argv, "--csv", str(csv)])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "min_distance" in out and "commanded path reached" in out
    assert png.stat().st_size > 0 and csv.read_text().startswith("t,north")
    args = parser.parse_args(["simulate", "--scenario", "thesis-1"])
    assert args.run(args) == 0


@pytest.mark.parametrize("dt", [0.1, 0.5, 2.0])
def test_switch_in_the_last_partial_step_is_found(dt):
    # the rejoin (9.3888 s) falls between the last output point and t_final
    s = Scenario([800, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), 157.0, 300.0)
    reference = simulate(s).event_time(4)
    short = simulate(s, t_final=9.398, dt=dt)
    assert short.status == "ok"
    assert short.event_time(4) == pytest.approx(reference, abs=1e-8)


@pytest.mark.parametrize("ulps", [0, 1, 2, 8])
def test_a_start_on_the_detection_sphere_to_rounding_is_detected(ulps):
    # the obstacle dead ahead on the x axis, ``ulps`` units in the last place beyond dd: the
    # start's distance is that number exactly on every machine (sqrt(fl(c^2)) = c), so the
    # premise holds by construction; the replay's detection signal, on positions relative
    # to the start, is then at most a few units above 0 and only falls
    dd = 5.75
    c = dd
    for _ in range(ulps):
        c = np.nextafter(c, np.inf)
    s = Scenario((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), Obstacle((c, 0.0, 0.0)), 5.0, dd)
    assert np.linalg.norm(np.subtract(s.obstacle.center, s.start)) == c >= dd
    traj = simulate(s)
    assert traj.status == "ok" and traj.event_time(1) == 0.0
    assert traj.metrics().min_distance == pytest.approx(s.r_sphere, abs=1e-5)


def test_a_start_on_a_rotated_detection_sphere_is_detected():
    # found by the property above: the start's distance rounds to 5.75 or a unit above it
    # against dd = 5.75, depending on the machine's kernels; either way it is detected at once
    s = _random_scenario(
        "horizontal", 0.5409541280890697, 0.0, 5.0, 5.0, 1.15, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0)
    )
    distance = np.linalg.norm(np.subtract(s.obstacle.center, s.start))
    assert abs(distance - s.detection_distance) <= 4 * np.spacing(s.detection_distance)
    traj = simulate(s)
    assert traj.status == "ok" and traj.event_time(1) == 0.0
    assert traj.metrics().min_distance == pytest.approx(s.r_sphere, abs=1e-5)


def test_the_pruned_search_between_samples_decides_as_every_step_densely():
    # the collision test searches only the steps whose relative chord can come within the
    # limit; on random paths past a point it decides as the least distance of an
    # independent cubic Hermite interpolant (scipy's), sampled densely on every step, does
    import dataclasses

    from scipy.interpolate import CubicHermiteSpline

    rng = np.random.default_rng(21)
    traj = simulate(thesis_scenario(1))
    for trial in range(40):
        n = int(rng.integers(2, 60))
        t = np.cumsum(rng.uniform(0.2, 1.0, n))
        pos = np.cumsum(rng.normal(0.0, rng.uniform(1, 30), (n, 3)), axis=0)
        vel = np.gradient(pos, t, axis=0) + rng.normal(0.0, 1.0, (n, 3))
        fake = dataclasses.replace(
            traj,
            t=t,
            position=pos,
            velocity=vel,
            region=np.zeros(n, int),
            turn_rate=np.zeros((n, 3)),
        )
        center = pos[rng.integers(n)] + rng.normal(0.0, 20.0, 3)
        obstacle = Obstacle(center)
        dense = np.linspace(t[0], t[-1], 4000 * (n - 1) + 1)
        path = CubicHermiteSpline(t, pos, vel)(dense)
        least = float(np.linalg.norm(path - center, axis=1).min())
        distance = np.linalg.norm(pos - center, axis=1)
        for limit in (0.5 * least, least * (1 - 1e-3), least * (1 + 1e-3), 2 * least):
            got = fake._passes_within(obstacle, np.tile(center, (n, 1)), distance, limit)
            assert got == (least < limit), (trial, limit)


@pytest.mark.parametrize(
    "obstacle",
    [
        Obstacle((-100.0, 0.0, 0.0), 10.0),  # behind, within dd
        Obstacle((0.0, 120.0, 0.0), 10.0),  # abeam, within dd
        Obstacle((100.0, 0.0, 0.0), 10.0, velocity=(60.0, 0.0, 0.0)),  # ahead, receding
        Obstacle((100.0, 0.0, 0.0), 10.0, velocity=(30.0, 0.0, 0.0)),  # moving with it
    ],
    ids=["behind", "abeam", "receding", "co-moving"],
)
def test_an_obstacle_never_closed_on_is_no_missed_detection(obstacle):
    # within dd but never closing (Eq. 4.16): the perfect sensor is not meant to see it, so
    # the flight is straight and no detection failed
    s = Scenario((0, 0, 0), (30, 0, 0), obstacle, 50.0, 150.0)
    traj = simulate(s)
    assert traj.status == "No_Detection", traj.detail
    assert "never closing" in traj.detail
    assert traj.events == () and np.all(traj.region == 0)


def test_a_guidance_loop_that_never_samples_a_closing_obstacle_misses_it():
    # a 0.5 Hz loop samples at 0, 2, 4 s; the intruder, 60 m abeam of the path and closing at
    # 130 m/s, is within dd = 75 m only for 2 sqrt(75^2 - 60^2) / 130 = 0.69 s around
    # t = 200 / 130 = 1.54 s: closed on within dd, never sampled there
    s = Scenario(
        (0, 0, 0), (30, 0, 0), Obstacle((200.0, 60.0, 0.0), velocity=(-100.0, 0, 0)), 50.0, 75.0
    )
    traj = simulate(s, guidance_rate=0.5)
    assert traj.status == "Detection_Missed", traj.detail
    assert "closed on the obstacle within dd=75 m" in traj.detail


def test_a_sphere_closer_to_the_obstacle_than_the_contact_tolerance_is_kept_not_hit():
    # r_sphere 50.0000001 m around an obstacle of 50 m: the allowance CONTACT_TOL r_sphere
    # (5e-5 m) is wider than the gap (1e-7 m), and the chords of region 2 cut 2e-4 m inside
    # the arc; the flight on the sphere neither enters nor touches the obstacle
    t1 = thesis_scenario(1)
    s = Scenario(
        t1.start,
        t1.velocity,
        Obstacle(t1.obstacle.center, 50.0),
        50.0000001,
        t1.detection_distance,
    )
    traj = simulate(s)
    m = traj.metrics()
    assert m.separation > 0.0 and not m.collision
    assert traj.status == "ok", traj.detail


def test_a_rated_sensor_with_more_updates_than_max_samples_is_refused_before_flying():
    with pytest.raises(InvalidParameterError, match="sensor updates") as err:
        simulate(thesis_scenario(1), sensor=Sensor(150.0, 360.0, 1e9))
    assert err.value.parameter == "sensor.rate" and err.value.value == 1e9
    # 200 Hz over 10 s: 2001 updates, against 1001 output samples at dt = 0.01 s
    with pytest.raises(InvalidParameterError, match="sensor updates"):
        simulate(
            thesis_scenario(1), sensor=Sensor(150.0, 360.0, 200.0), t_final=10.0, max_samples=2000
        )
    assert simulate(
        thesis_scenario(1), sensor=Sensor(150.0, 360.0, 200.0), t_final=10.0, max_samples=2001
    ).status


@pytest.mark.parametrize("rate", [1e-40, 1e-8])
def test_a_guidance_loop_slower_than_any_grid_is_refused_by_name(rate):
    # a period of 1e40 s (or 1e8 s) is more output steps than any replay makes: refused
    # before any work, not an OverflowError from the loop's sample count
    with pytest.raises(InvalidParameterError, match="period") as err:
        simulate(thesis_scenario(1), guidance_rate=rate)
    assert err.value.parameter == "guidance_rate" and err.value.value == rate


def test_settings_whole_fly_as_the_same_knobs_field_by_field():
    """``simulate(s, settings=ReplaySettings(...))`` is ``simulate(s, dt=..., reltol=...)``:
    the same integrator calls, so the same samples to the bit."""
    s = thesis_scenario(2)
    by_field = simulate(s, dt=0.02, event_tol=1e-11, reltol=1e-11)
    whole = simulate(s, settings=ReplaySettings(dt=0.02, event_tol=1e-11, reltol=1e-11))
    assert np.array_equal(whole.t, by_field.t)
    assert np.array_equal(whole.position, by_field.position)
    assert whole.integrator_options == by_field.integrator_options


@pytest.mark.parametrize(
    ("keywords", "message"),
    [
        (dict(dt=0.02), r"settings=.*holds the knobs given beside it too: \['dt'\]"),
        (dict(reltol=1e-9), r"settings=.*\['reltol'\]"),
        (dict(settings="fine"), r"settings='fine': must be a ReplaySettings"),
    ],
)
def test_settings_beside_their_own_knobs_are_refused(keywords, message):
    keywords = {"settings": ReplaySettings(), **keywords}
    with pytest.raises(InvalidParameterError, match=message):
        simulate(thesis_scenario(1), **keywords)


@pytest.mark.parametrize(
    ("field", "value"), [("dt", 0.0), ("event_tol", -1.0), ("max_samples", 2.5), ("method", "x")]
)
def test_settings_are_checked_when_made(field, value):
    with pytest.raises(InvalidParameterError, match=field):
        ReplaySettings(**{field: value})
    with pytest.raises(TypeError, match="bogus"):
        ReplaySettings(bogus=1)
