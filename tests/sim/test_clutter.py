"""The CCM in a cluttered world: several obstacles, pop-ups, late detection (ClutterGuidance)."""

import math
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0, InvalidParameterError, Obstacle, Scenario, Sensor, Track, Vehicle, simulate
from ccm_opt.sim.guidance.clutter_law import ClutterGuidance
from ccm_opt.sim.guidance.paths import return_path
from ccm_opt.sim.trajectory import CONTACT_TOL

R, DD, V = 50.0, 150.0, 30.0


def field(*obstacles, dd=DD, a_max=math.inf, **kw) -> Scenario:
    return Scenario(
        [0, 0, 0],
        [V, 0, 0],
        obstacles=list(obstacles),
        r_sphere=R,
        detection_distance=dd,
        vehicle=Vehicle(a_max=a_max),
        **kw,
    )


def kept(traj, tol=CONTACT_TOL):
    """Every obstacle's clearance from its radius in force, to tol r_sphere."""
    return bool((traj.obstacle_metrics()["clearance"] >= -tol * R).all())


# --------------------------------------------------------------------- reductions
def test_one_obstacle_in_a_list_is_todays_scenario_and_replay():
    s = ccm_opt.thesis.scenario(1)
    listed = s.replace(obstacles=[s.obstacle])
    assert listed == s and listed.obstacle == s.obstacle
    a, b = simulate(s), simulate(listed)
    assert np.array_equal(a.position, b.position) and a.events == b.events


@pytest.mark.parametrize("number", [1, 2])
def test_clutter_law_on_one_obstacle_flies_the_thesis_maneuver(number):
    s = ccm_opt.thesis.scenario(number)
    today = simulate(s)
    clutter = simulate(s, guidance=ClutterGuidance(s))
    assert clutter.status == today.status == "ok"
    assert len(clutter.t) == len(today.t)
    # the clutter law integrates the time as a 7th state: the same path to the integrator's
    # tolerance (measured 5e-8 m), not bit for bit
    assert np.max(np.abs(clutter.position - today.position)) < 1e-7  # README: "5e-8 m"
    for e1, e2 in zip(clutter.events, today.events, strict=True):
        assert abs(e1.time - e2.time) < 1e-9
    assert clutter.metrics().energy == pytest.approx(today.metrics().energy, rel=1e-8)
    assert clutter.geometry_error() < 1e-4


# --------------------------------------------------------------------- threat order
def test_earliest_closest_approach_is_avoided_first():
    # both detected at t = 0 (dd = 800): A (index 0) first in the list, B (index 1) with the
    # earlier closest approach
    s = field(Obstacle([700, 20, 0]), Obstacle([200, -30, 0]), dd=800.0)
    traj = simulate(s)
    assert traj.maneuvers[0].threats == (1,)
    assert traj.status == "ok" and kept(traj)


def test_a_head_on_intruder_comes_before_a_nearer_static_threat():
    # C closes at 60 m/s (t_close 6.5 s), D is static (t_close 7.3 s)
    s = field(Obstacle([220, -25, 0]), Obstacle([390, 0, 0], velocity=[-30, 0, 0]), dd=400.0)
    traj = simulate(s)
    assert traj.maneuvers[0].threats == (1,)
    assert traj.maneuvers[0].plan.planning_radius > 0  # the intruder law's plan
    assert traj.status == "ok" and kept(traj)


def test_an_obstacle_off_the_path_is_no_threat():
    traj = simulate(field(Obstacle([500, 100, 0]), Obstacle([900, -80, 0])))  # seen, missed
    assert traj.status == "No_Maneuver" and not traj.maneuvers
    assert traj.metrics().final_offset == 0.0


# --------------------------------------------------------------------- enclosing sphere
def test_overlapping_spheres_are_avoided_as_their_enclosing_sphere():
    a, b = np.array([400.0, 30.0, 0.0]), np.array([400.0, -30.0, 0.0])  # 60 m < 2 r_sphere
    traj = simulate(field(Obstacle(a), Obstacle(b)))
    first = traj.maneuvers[0]
    assert first.threats == (0, 1)
    np.testing.assert_allclose(first.center, 0.5 * (a + b), atol=1e-9)
    assert first.radius == pytest.approx(30.0 + R, rel=1e-12)
    # flown around the enclosing sphere, exactly: its closest approach is its radius
    closest = np.linalg.norm(traj.position - first.center, axis=1).min()
    assert closest == pytest.approx(first.radius, abs=1e-6 * R)
    assert traj.status == "ok" and kept(traj)


def test_a_static_obstacle_the_plan_would_enter_joins_the_group():
    # B, known from the start, lies clear of the straight path but on the arcs around A
    solo = simulate(field(Obstacle([400, 10, 0]), dd=500.0))
    k = np.argmax(np.abs(solo.position[:, 1]))
    bump = solo.position[k]
    b = bump + np.array([0.0, np.sign(bump[1]) * 30.0, 0.0])  # 30 m beyond the widest point
    traj = simulate(field(Obstacle([400, 10, 0]), Obstacle(b), dd=500.0))
    assert set(traj.maneuvers[0].threats) == {0, 1}
    assert traj.status == "ok" and kept(traj)


# --------------------------------------------------------------------- re-planning
def test_a_pop_up_during_region_2_re_plans_from_that_state():
    solo = simulate(field(Obstacle([400, 10, 0])))
    t2, t3 = solo.event_time(2), solo.event_time(3)
    t_pop = 0.5 * (t2 + t3)
    # on the planned path, 140 m ahead of where the vehicle is at the pop-up
    k = np.searchsorted(solo.t, t_pop + 140.0 / V)
    ahead = solo.position[k]
    popped = Obstacle(ahead + np.array([0.0, 5.0, 0.0]), pop_up_time=float(t_pop))
    traj = simulate(field(Obstacle([400, 10, 0]), popped))
    replan = [e for e in traj.events if "re-planned" in e.name]
    assert replan and replan[0].time == pytest.approx(t_pop, abs=1e-9)
    assert replan[0].region_from == 2  # it came during region 2
    table = traj.obstacle_metrics()
    assert table.loc[1, "detection_time"] == pytest.approx(t_pop, abs=1e-9)
    assert any(1 in m.threats for m in traj.maneuvers)
    assert traj.status == "ok" and kept(traj) and traj.metrics().settled


def test_a_pop_up_obstacle_is_not_reacted_to_before_it_appears():
    popped = Obstacle([500, 0, 0], pop_up_time=14.0)  # within dd from t = 11.7 s
    traj = simulate(field(Obstacle([1500, 300, 0]), popped))
    first = next(e for e in traj.events if "detected" in e.name)
    assert first.time == pytest.approx(14.0, abs=1e-9)
    assert np.all(traj.region[traj.t < 14.0] == 0)


def test_an_obstacle_outside_the_footprint_is_never_detected():
    sensor = Sensor(range=100.0, field_of_view=60.0, rate=None)
    traj = simulate(field(Obstacle([500, 0, 0]), Obstacle([800, 300, 0])), sensor=sensor)
    table = traj.obstacle_metrics()
    assert bool(table.loc[0, "detected"]) and not bool(table.loc[1, "detected"])


# --------------------------------------------------------------------- late detection
def test_a_late_detection_re_sizes_the_radius_at_the_actual_range():
    a_max = 5 * G0
    s = field(Obstacle([600, 5, 0], 10.0), Obstacle([2000, 400, 0], 10.0), a_max=a_max)
    traj = simulate(s, sensor=Sensor(range=60.0, field_of_view=360.0, rate=None))
    first = traj.maneuvers[0]
    assert first.resized and first.feasible
    sol = ccm_opt.optimize_radius(V, first.range, 10.0, a_max)
    assert first.radius == pytest.approx(sol.r_sphere, rel=1e-9)
    k = V**2 / a_max  # Eq. 6.10 at the actual range: R_max(d) = d^2 / (k + sqrt(k^2 + d^2))
    assert first.radius <= first.range**2 / (k + math.hypot(k, first.range)) * (1 + 1e-9)
    assert traj.status == "Sphere_Reduced"
    assert kept(traj)  # the re-sized sphere is kept
    assert traj.a_lat_peak <= a_max * (1 + 1e-9)


def test_no_feasible_radius_turns_away_at_a_max_and_says_by_how_much():
    a_max = 5 * G0
    s = field(Obstacle([600, 5, 0], 10.0), Obstacle([2000, 400, 0], 10.0), a_max=a_max)
    traj = simulate(s, sensor=Sensor(range=30.0, field_of_view=360.0, rate=None))
    escape = traj.maneuvers[0]
    assert escape.kind == "escape" and not escape.feasible
    k = V**2 / a_max
    low = max(10.0, k)
    assert escape.needed_range == pytest.approx(math.sqrt(low**2 + 2 * k * low), rel=1e-12)
    assert traj.status == "Avoidance_Infeasible"
    assert f"{escape.needed_range:.6g}" in traj.detail
    assert traj.a_lat_peak == pytest.approx(a_max, rel=1e-9)
    assert traj.metrics().settled  # back on the commanded line after the escape


# --------------------------------------------------------------------- the return
@pytest.mark.parametrize("seed", range(8))
def test_return_path_ends_on_the_line_with_the_commanded_heading(seed):
    rng = np.random.default_rng(seed)
    y0, psi0, rho = rng.uniform(0, 400), rng.uniform(-1.4, 1.4), rng.uniform(20, 120)
    pieces, _ = return_path(y0, psi0, rho)
    y, psi = y0, psi0  # integrated independently: d psi = sign ds / rho, dy = sin(psi) ds
    for sign, end, length in pieces:
        n = 20000
        ds = length / n
        for _ in range(n):
            mid = psi + 0.5 * sign * ds / rho
            y += math.sin(mid) * ds
            psi += sign * ds / rho
        assert psi == pytest.approx(end, abs=1e-9)
    assert abs(y) < 1e-6 * max(rho, y0) and abs(psi) < 1e-9


# --------------------------------------------------------------------- inputs and files
def test_fields_round_trip_through_toml():
    s = field(
        Obstacle([400, 10, 0], 5.0), Obstacle([900, -15, 0], velocity=[-5, 0, 0], pop_up_time=6.0)
    )
    path = Path(tempfile.mkdtemp()) / "field.toml"
    assert ccm_opt.load_scenario(s.to_toml(path)) == s
    assert "[[obstacles]]" in path.read_text()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"obstacle": Obstacle([300, 0, 0]), "obstacles": [Obstacle([500, 0, 0])]}, "obstacles"),
        ({"obstacles": []}, "obstacle"),
        ({"obstacles": [Obstacle([300, 0, 0]), "x"]}, "obstacles[1]"),
        ({"obstacles": Obstacle([300, 0, 0])}, "obstacles"),
        ({"obstacles": [Obstacle([300, 0, 0]), Obstacle([30, 0, 0])]}, "start"),
        ({"obstacles": [Obstacle([300, 0, 0]), Obstacle([600, 0, 0], 60.0)]}, "r_sphere"),
        ({"obstacles": [Obstacle([300, 0, 0]), Obstacle([600, 0, 0])], "plane": "3d"}, "plane"),
    ],
)
def test_bad_fields_name_the_parameter(kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        Scenario([0, 0, 0], [V, 0, 0], r_sphere=R, detection_distance=DD, **kwargs)
    assert err.value.parameter == name


def test_a_field_refuses_what_flies_one_obstacle_only():
    s = field(Obstacle([400, 10, 0]), Obstacle([900, -15, 0]))
    with pytest.raises(InvalidParameterError) as err:
        simulate(s, form="thesis")
    assert err.value.parameter == "form"
    with pytest.raises(InvalidParameterError) as err:
        simulate(s, guidance_rate=10.0)
    assert err.value.parameter == "guidance_rate"
    with pytest.raises(InvalidParameterError) as err:
        ClutterGuidance(s, return_radius=0.0)
    assert err.value.parameter == "return_radius"


@pytest.mark.parametrize(
    "tool",
    [
        lambda s: ccm_opt.ReactiveGuidance(s),
        lambda s: ccm_opt.ConeGuidance(s),
        lambda s: ccm_opt.optimal_avoidance(s),
        lambda s: ccm_opt.compare_forms(s),
    ],
)
def test_single_obstacle_tools_refuse_a_field_naming_it(tool):
    s = field(Obstacle([400, 10, 0]), Obstacle([900, -15, 0]))
    with pytest.raises(InvalidParameterError) as err:
        tool(s)
    assert err.value.parameter == "scenario" and "2 obstacles" in str(err.value)


@pytest.mark.parametrize("seed", range(6))
def test_planned_path_clearances_are_exact_against_dense_samples(seed):
    from ccm_opt.sim.guidance.paths import _plan_pieces

    rng = np.random.default_rng(seed)
    s = field(Obstacle([400, rng.uniform(-40, 40), 0]), dd=rng.uniform(120, 300))
    g = ClutterGuidance(s)
    traj = simulate(s, guidance=g)
    sub = g._sub_reviews[0]
    pieces = _plan_pieces(sub, sub.plan, "curvature", sub.plan.detection_time)
    dense = np.concatenate([piece.sample(20000)[1] for piece in pieces])
    # the planned arcs are the flown ones (to the integrator's tolerance)
    flown = traj.position[(traj.region >= 1) & (traj.region <= 3)]
    assert min(p.distance(flown[len(flown) // 2]) for p in pieces) < 1e-6
    for point in rng.uniform([0, -300, -20], [900, 300, 20], size=(40, 3)):
        exact = min(p.distance(point) for p in pieces)
        brute = np.linalg.norm(dense - point, axis=1).min()
        assert exact <= brute + 1e-9 and brute - exact < 1e-4


# --------------------------------------------------- detections exactly on an output sample
def _round_field(*obstacles, **kw):
    """30 m/s along x from the origin, dd = 150 m: an obstacle at x = 600 m is exactly dd away
    at t = 15 s, an output sample (as the issue's field of round numbers)."""
    return Scenario(
        [0, 0, 0],
        [30, 0, 0],
        r_sphere=50,
        detection_distance=150,
        vehicle=Vehicle(a_max=3 * G0),
        obstacles=list(obstacles),
        **kw,
    )


@pytest.mark.parametrize(
    "obstacles",
    [
        [Obstacle([600, 0, 0], 10), Obstacle([1500, 0, 0], 10)],  # in a row
        [Obstacle([594, -42, 0], 10), Obstacle([594, 42, 0], 10)],  # a pair: 144^2 + 42^2 = dd^2
        [Obstacle([600, y, 0], 10) for y in (-40.0, 0.0, 40.0)],  # a wall at one x
        [Obstacle([600, 0, 0], 10, pop_up_time=15.0), Obstacle([2000, 0, 0], 10)],  # at dd
    ],
    ids=["row", "pair", "wall", "pop-up-at-dd"],
)
def test_a_detection_exactly_on_an_output_sample_is_placed_there(obstacles):
    # the grid sample at t = 15 s sees the first obstacle exactly at dd: the detection is
    # placed from that sample, not from the state integrated again to the same instant
    # (which may round to just outside dd and see nothing)
    traj = simulate(_round_field(*obstacles))
    assert traj.status in ("ok", "Sphere_Reduced"), traj.detail
    first = min(e.detection_time for e in traj.encounters if e.detected)
    assert first == pytest.approx(15.0, abs=1e-6)
    assert traj.metrics().separation > 0


def test_a_field_of_round_numbers_flies_from_the_command_line(tmp_path, capsys):
    from ccm_opt.cli import main

    path = _round_field(Obstacle([600, 0, 0], 10), Obstacle([1500, 0, 0], 10)).to_toml(
        tmp_path / "round.toml"
    )
    assert main(["simulate", "--scenario", str(path)]) == 0
    assert re.search(r"^status +ok$", capsys.readouterr().out, re.MULTILINE)


def _readme_field() -> Scenario:
    return field(
        Obstacle([400, 10, 0], 10.0),
        Obstacle([700, 30, 0], 10.0),
        Obstacle([700, -30, 0], 10.0),
        Obstacle([1300, 30, 0], 10.0, velocity=[-10, 0, 0]),
        Obstacle([1650, -20, 0], 10.0, pop_up_time=45.0),
        a_max=3 * G0,
    )


@pytest.mark.slow
def test_per_obstacle_minima_are_refined_between_samples():
    # the README's field: the least sample lies up to 5e-5 m above the least distance; the
    # table's minima agree with the least samples of a replay forty times finer (whose own
    # sampling error is below 1e-7 m here) and never exceed the least sample
    traj = simulate(_readme_field())
    table = traj.obstacle_metrics()
    raw = traj.obstacle_distances.min(axis=0)
    assert np.all(table["min_distance"].to_numpy() <= raw)
    assert np.max(raw - table["min_distance"].to_numpy()) > 1e-5
    fine = simulate(_readme_field(), dt=traj.t[1] / 40)
    np.testing.assert_allclose(
        table["min_distance"], fine.obstacle_distances.min(axis=0), atol=2e-7
    )
    np.testing.assert_allclose(table["separation"], table["min_distance"] - 10.0, atol=1e-12)


def test_a_field_law_looks_again_at_an_intruder_that_turns_after_a_clear_detection():
    # the trust issue's turning intruder in a field: detected at 23 s on a clear course, it
    # turns at 30 s towards the vehicle's path; the field law looks again there and avoids
    # it (the vehicle flew through it before), and flies on to the static obstacle beyond
    track = Track((0, 30, 80), ((1500, 600, 0), (2700, 600, 0), (2700, -1400, 0)))
    obstacles = [Obstacle(None, 20, motion=track), Obstacle([6000, 900, 0], 20)]
    s = Scenario(
        [0, 0, 0],
        [60, 0, 0],
        r_sphere=150,
        detection_distance=1200,
        vehicle=Vehicle(a_max=2 * G0),
        obstacles=obstacles,
    )
    traj = simulate(s)
    changed = [e for e in traj.events if e.name.startswith("prediction of obstacle 0 changed")]
    assert len(changed) == 1 and changed[0].time == 30.0 and changed[0].region_to == 1
    assert traj.status == "ok", traj.detail
    assert kept(traj) and traj.metrics().separation > 129.9
