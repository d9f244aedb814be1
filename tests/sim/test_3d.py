"""3D avoidance (Ch. 5): the geometric form's invariants in every direction of flight, the
planar special cases, Table 3 in both forms, the thesis form's own equations and its
singular directions, the comparison table and bad input."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ccm_opt import Obstacle, Scenario, load_scenario
from ccm_opt.cli.simulate import add_simulate_command
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.frames import (
    avoidance_direction,
    flight_frame,
    thesis_rates,
    thesis_turn_direction,
)
from ccm_opt.models.kinematics import velocity_ned
from ccm_opt.sim.guidance import TRANSITIONS, plane_frame
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.comparisons import (
    COMPARISON_COLUMNS,
    compare_directions,
    compare_forms,
    direction_scenario,
)
from ccm_opt.studies.thesis import scenario as thesis_scenario

DEG = math.pi / 180
SINGULAR = {  # (heading, elevation) [deg] named in the issue
    "straight up": (0.0, 90.0),
    "straight down": (0.0, -90.0),
    "level north": (0.0, 0.0),
    "level east": (90.0, 0.0),
    "level south": (180.0, 0.0),
    "level west": (-90.0, 0.0),
}


def in_plane_error(traj) -> float:
    """Largest distance of the samples from the plan's plane through the commanded line."""
    rel = traj.position - np.asarray(traj.scenario.start)
    return float(np.max(np.abs(rel @ traj.plan.normal)))


def assert_geometric_invariants(traj):
    s = traj.scenario
    assert traj.status == "ok", traj.status
    m = traj.metrics()
    scale = 1.0 + float(np.max(np.abs(traj.position)))
    assert in_plane_error(traj) < 1e-6 * max(1.0, scale / 1e3)
    assert m.plane_deviation < 1e-6 * max(1.0, scale / 1e3)
    assert m.min_distance >= s.r_sphere * (1 - 1e-8)
    # the closed-form path ends on the line: the replay ends off it by no more than its own
    # distance from that path (integration error, which grows with a long, slow flight)
    assert m.settled and m.rejoin_offset < max(
        1e-6 * max(1.0, scale / 1e3), 1.01 * traj.geometry_error()
    )
    assert m.rejoin_heading_error < 1e-6
    np.testing.assert_allclose(
        traj.velocity[-1] / s.speed, np.asarray(s.velocity) / s.speed, atol=1e-6
    )
    assert np.all(np.isfinite(traj.position)) and np.all(np.isfinite(traj.elevation))


# --------------------------------------------------------------------------- scenarios
def test_table_3():
    s = thesis_scenario(3)
    assert s.plane == "3d" and s.avoidance == "away" and s.turn is None
    assert s.start == (0.0, 0.0, 0.0) and s.speed == pytest.approx(30.0, rel=1e-15)
    t = np.asarray(s.velocity) / 30.0
    chi, gamma = math.atan2(t[1], t[0]), math.asin(-t[2])  # NED, nose-up positive
    assert (chi, gamma) == pytest.approx((60 * DEG, 30 * DEG), abs=1e-15)
    np.testing.assert_allclose(s.obstacle.center, 200.0 * t, atol=1e-12)  # 200 m ahead
    assert (s.r_sphere, s.detection_distance) == (50.0, 100.0)


@pytest.mark.parametrize("avoidance", ["away", "horizontal", "vertical", 0.3, (0.0, 1.0, 0.0)])
def test_toml_round_trip_3d(tmp_path, avoidance):
    s = thesis_scenario(3, avoidance=avoidance)
    assert load_scenario(s.to_toml(tmp_path / "s.toml")) == s


def test_planar_files_keep_their_format(tmp_path):
    text = thesis_scenario(1).to_toml(tmp_path / "t1.toml").read_text()
    assert "avoidance" not in text and 'plane = "horizontal"' in text


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        (dict(avoidance="sideways"), "avoidance"),
        (dict(avoidance=(0.0, 0.0, 0.0)), "avoidance"),  # zero length
        (dict(avoidance=math.nan), "avoidance"),
        (dict(avoidance=(1.0, 2.0)), "avoidance"),
        (dict(avoidance=True), "avoidance"),
        (dict(avoidance=tuple(velocity_ned(2.0, 60 * DEG, 30 * DEG))), "avoidance"),  # parallel
        (dict(turn="right"), "turn"),  # "away" names its own side
        (dict(avoidance="vertical", turn="left"), "turn"),
        (dict(plane="horizontal"), "velocity"),  # Table 3 climbs
    ],
)
def test_bad_3d_scenarios(changes, field):
    with pytest.raises(InvalidParameterError) as err:
        thesis_scenario(3, **changes)
    assert err.value.parameter == field


def test_avoidance_needs_plane_3d():
    with pytest.raises(InvalidParameterError) as err:
        thesis_scenario(1, avoidance="away")
    assert err.value.parameter == "avoidance"
    assert thesis_scenario(1, avoidance="horizontal").avoidance is None  # the plane's own


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(form="quaternion"), "form"),
        (dict(form="thesis", maneuver="sharp"), "maneuver"),
        (dict(form="thesis", elevation_band=-0.1), "elevation_band"),
        (dict(form="thesis", settle_tol=0.0), "settle_tol"),
    ],
)
def test_bad_simulate_options(kwargs, field):
    with pytest.raises(InvalidParameterError) as err:
        simulate(thesis_scenario(3), **kwargs)
    assert err.value.parameter == field


# --------------------------------------------------------------------------- directions
def test_avoidance_directions_by_name_angle_and_vector():
    v = velocity_ned(30.0, 60 * DEG, 30 * DEG)
    t, right, up = flight_frame(v)
    assert abs(right @ t) < 1e-15 and abs(up @ t) < 1e-15 and right[2] == 0.0 and up[2] < 0
    np.testing.assert_allclose(np.cross(right, t), up, atol=1e-15)
    np.testing.assert_allclose(avoidance_direction(v, "horizontal"), right)
    np.testing.assert_allclose(avoidance_direction(v, "vertical"), up)
    np.testing.assert_allclose(avoidance_direction(v, math.pi / 2), right, atol=1e-15)
    np.testing.assert_allclose(avoidance_direction(v, 0.0), up, atol=1e-15)
    np.testing.assert_allclose(avoidance_direction(v, math.pi), -up, atol=1e-15)
    n = avoidance_direction(v, tuple(3 * right + 5 * t))  # only the perpendicular part counts
    np.testing.assert_allclose(n, right, atol=1e-15)
    off = 200 * t + 20 * up  # obstacle above the path: turn down, away from it
    np.testing.assert_allclose(avoidance_direction(v, "away", [0, 0, 0], off), -up, atol=1e-12)


def test_away_on_path_is_the_thesis_plane():
    s = thesis_scenario(3)
    _, n = plane_frame(s)
    np.testing.assert_allclose(n, thesis_turn_direction(s.velocity), atol=1e-15)
    # Eqs. 5.2-5.3 at heading 60, elevation 30: phi_dot : mu_dot cos(phi) = 0.25 : 0.75
    _, right, up = flight_frame(s.velocity)
    np.testing.assert_allclose(n, (0.25 * up + 0.75 * right) / math.sqrt(0.625), atol=1e-12)
    # vertical flight: heading taken as 0, Eq. 5.3 turns "up" (towards South); both angles
    # 0: the first fix, elevation plane
    np.testing.assert_allclose(thesis_turn_direction([0, 0, -30.0]), [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(thesis_turn_direction([30.0, 0, 0]), [0, 0, -1], atol=1e-15)
    # level flight South: the equations give no turn; "away" falls back to up
    assert not np.any(thesis_turn_direction([-30.0, 0, 0]))
    south = direction_scenario(180.0, 0.0)
    np.testing.assert_allclose(plane_frame(south)[1], [0, 0, -1], atol=1e-12)


# --------------------------------------------------------------------------- geometric form
@pytest.mark.parametrize("name", SINGULAR)
@pytest.mark.parametrize("avoidance", ["away", "horizontal", "vertical", 1.0])
def test_geometric_form_has_no_singular_direction(name, avoidance):
    s = direction_scenario(*SINGULAR[name], thesis_scenario(3, avoidance=avoidance))
    assert_geometric_invariants(simulate(s))


@pytest.mark.parametrize("name", SINGULAR)
def test_geometric_form_settles_a_detection_distance_past_in_every_direction(name):
    """Sec. 5.1's distance rule in the geometric 3D form: the same rejoin, 2 dd along."""
    s = direction_scenario(*SINGULAR[name])
    traj = simulate(s, transition="distance")
    assert_geometric_invariants(traj)
    assert traj.events[-1].name == "settled at the detection distance"
    k = np.flatnonzero(traj.region == 3)[-1]
    dd, t = s.detection_distance, np.asarray(s.velocity) / s.speed
    np.testing.assert_allclose(traj.position[k], traj.plan.detection_point + 2 * dd * t, atol=1e-6)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


directions = st.one_of(
    st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1).map(_unit),
    st.sampled_from([(0, 0, 1.0), (0, 0, -1.0), (1.0, 0, 0), (0, -1.0, 0)]).map(_unit),
    st.tuples(st.floats(-math.pi, math.pi), st.floats(-1e-9, 1e-9)).map(  # near vertical
        lambda a: _unit([math.cos(a[0]) * 1e-7, math.sin(a[0]) * 1e-7, -1.0 + a[1]])
    ),
)
avoidances = st.one_of(
    st.sampled_from(["away", "horizontal", "vertical"]),
    st.floats(-2 * math.pi, 2 * math.pi),
    st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    direction=directions,
    avoidance=avoidances,
    speed=st.floats(5.0, 250.0),
    r_sphere=st.floats(5.0, 400.0),
    ratio=st.floats(1.15, 5.0),
    offset=st.tuples(st.floats(-0.7, 0.7), st.floats(-0.7, 0.7)),
    start=st.tuples(*[st.floats(-1e3, 1e3)] * 3),
    transition=st.sampled_from(TRANSITIONS),
)
def test_geometric_invariants_in_random_directions(
    direction, avoidance, speed, r_sphere, ratio, offset, start, transition
):
    t = np.asarray(direction)
    if isinstance(avoidance, tuple) and np.linalg.norm(np.cross(avoidance, t)) < 0.05:
        avoidance = "away"  # nearly parallel to the velocity: names no plane
    _, right, up = flight_frame(t)
    dd = ratio * r_sphere
    center = np.add(start, 1.5 * dd * t + r_sphere * (offset[0] * right + offset[1] * up))
    s = Scenario(
        start, tuple(speed * t), Obstacle(center), r_sphere, dd, plane="3d", avoidance=avoidance
    )
    traj = simulate(s, dt=max(0.01, dd / speed / 50), transition=transition)
    assert traj.plan.needed
    assert_geometric_invariants(traj)
    assert traj.geometry_error() < 1e-4 * max(1.0, r_sphere / 100)


@pytest.mark.parametrize(
    ("number", "changes"),
    [
        (1, dict(avoidance="horizontal")),
        (1, dict(avoidance="horizontal", turn="left")),
        (1, dict(avoidance=math.pi / 2)),
        (1, dict(avoidance=(2.0, 4.0, 0.0))),  # its part perpendicular to V is the right
        (2, dict(avoidance="vertical")),
        (2, dict(avoidance="vertical", turn="down")),
        (2, dict(avoidance=0.0)),
    ],
)
@pytest.mark.parametrize("maneuver", ["curvature", "sharp"])
def test_planar_scenarios_are_special_cases(number, changes, maneuver):
    planar = thesis_scenario(number, turn=changes.get("turn"))
    spatial = planar.replace(
        plane="3d", turn=changes.get("turn"), **{k: v for k, v in changes.items() if k != "turn"}
    )
    a, b = simulate(planar, maneuver), simulate(spatial, maneuver)
    assert a.status == b.status == "ok"
    assert [e.name for e in a.events] == [e.name for e in b.events]
    np.testing.assert_allclose([e.time for e in b.events], [e.time for e in a.events], atol=1e-9)
    np.testing.assert_allclose(b.t, a.t, atol=1e-9)
    np.testing.assert_allclose(b.position, a.position, atol=1e-8)
    np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-9)
    np.testing.assert_allclose(b.a_lat, a.a_lat, atol=1e-8)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_away_matches_the_planar_far_side_rule(side):
    planar = thesis_scenario(1)
    _, right = plane_frame(planar)
    moved = planar.replace(obstacle=Obstacle(np.add(planar.obstacle.center, side * 20 * right)))
    a = simulate(moved)
    b = simulate(moved.replace(plane="3d", turn=None, avoidance="away"))
    np.testing.assert_allclose(b.plan.avoid_direction, a.plan.avoid_direction, atol=1e-12)
    np.testing.assert_allclose(b.position, a.position, atol=1e-8)


# --------------------------------------------------------------------------- Table 3
def test_table_3_geometric():
    traj = simulate(thesis_scenario(3))
    assert_geometric_invariants(traj)
    assert traj.geometry_error() < 1e-4
    r2 = (100.0**2 - 50.0**2) / 100.0  # Eq. 4.8: 75 m
    np.testing.assert_allclose(traj.metrics().peak_a_lat[1:4], [12.0, 18.0, 12.0], rtol=1e-8)
    assert traj.plan.r2 == pytest.approx(r2)
    assert traj.metrics().min_distance == pytest.approx(50.0, abs=1e-6)


@pytest.fixture(scope="module")
def table3_thesis():
    return simulate(thesis_scenario(3), form="thesis")


def test_table_3_thesis_form_flags_its_trouble(table3_thesis):
    traj = table3_thesis
    m = traj.metrics()
    names = [e.name for e in traj.events]
    assert names == [
        "detection",
        "tangent point",
        "leave avoidance circle",
        "commanded heading and elevation regained",
    ]
    # Sec. 5.1's transition logic holds: the maneuver ends on the commanded direction ...
    assert m.maneuver_complete and m.rejoin_heading_error < 1e-6
    assert m.sphere_crossed and m.clearance < -5.0  # ... but the sphere is crossed
    assert m.plane_deviation > 0.1 and m.rejoin_offset > 0.5  # ... out of plane, off the line
    assert m.final_offset > 0.5 and not m.settled  # and it stays off the line
    assert traj.status == "Sphere_Violated"  # the first of its troubles
    for flag in ("avoidance sphere crossed", "leaves the plane", "off the commanded line"):
        assert flag in traj.detail
    # the turn is weaker than V / R away from special directions: less peak and energy
    assert m.peak_a_lat_max < 0.85 * 18.0
    assert m.energy < simulate(thesis_scenario(3)).metrics().energy
    assert traj.form == "thesis" and np.all(np.isfinite(traj.velocity))


def test_thesis_form_integrates_eqs_5_2_to_5_5(table3_thesis):
    """An independent integration of Eqs. 5.2-5.4 (scipy) over region 1, radius R2."""
    traj = table3_thesis
    first = traj.region == 1
    t = traj.t[first]
    r2, v = traj.plan.r2, 30.0

    def rates(_t, y):
        phi, mu = y
        vn, ve = v * math.cos(phi) * math.cos(mu), v * math.cos(phi) * math.sin(mu)
        return [vn * math.tan(phi) / r2, ve / (r2 * math.cos(phi))]

    sol = solve_ivp(rates, (t[0], t[-1]), [30 * DEG, 60 * DEG], t_eval=t, rtol=1e-11, atol=1e-12)
    expected = velocity_ned(v, sol.y[1], sol.y[0])  # Eq. 5.5
    np.testing.assert_allclose(traj.velocity[first], expected, atol=1e-6)
    np.testing.assert_allclose(traj.elevation[first], sol.y[0], atol=1e-8)
    # the recorded turn rate is that of the equations: |a| = V sqrt(phi_dot^2 + ...)
    phid, mud = thesis_rates(sol.y[0], sol.y[1], v, 1 / r2, 0.0, 0.0)
    expected_a = v * np.hypot(phid, mud * np.cos(sol.y[0]))
    np.testing.assert_allclose(np.abs(traj.a_lat[first]), expected_a, rtol=1e-6)


def test_first_fix_turns_in_the_elevation_plane():
    traj = simulate(direction_scenario(0.0, 0.0), form="thesis")
    assert np.ptp(traj.heading) < 1e-12 and traj.metrics().plane_deviation < 1e-9
    assert traj.elevation.max() > 0.5  # it climbs: 1 fed for tan(phi)
    assert traj.metrics().maneuver_complete


def test_thesis_form_on_level_flight_turns_only_in_heading():
    traj = simulate(thesis_scenario(1), form="thesis")
    assert np.ptp(traj.elevation) < 1e-12 and np.ptp(traj.heading) > 0.5
    assert traj.metrics().plane_deviation < 1e-9


@pytest.mark.parametrize("name", SINGULAR)
def test_thesis_form_in_singular_directions(name):
    traj = simulate(direction_scenario(*SINGULAR[name]), form="thesis")
    m = traj.metrics()
    for arr in (traj.position, traj.velocity, traj.heading, traj.elevation, traj.a_lat):
        assert np.all(np.isfinite(arr))
    if name in ("straight up", "straight down", "level south"):
        # no turn: straight on through the (point) obstacle on the path
        assert "thesis form cannot avoid" in traj.detail and traj.status == "Collision"
        assert m.sphere_crossed and m.collision and not m.maneuver_complete
    else:  # North uses the first fix, East and West turn in heading
        assert m.maneuver_complete and "cannot avoid" not in traj.detail
        assert not m.collision and traj.status == "Sphere_Violated"


@pytest.mark.parametrize("elevation", [89.5, 89.99, -89.7, 90 - 1e-9])
def test_thesis_band_near_vertical_flags_not_nan(elevation):
    traj = simulate(direction_scenario(45.0, elevation), form="thesis")
    assert np.all(np.isfinite(traj.position)) and np.all(np.isfinite(traj.a_lat))
    assert traj.status != "ok"


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(direction=directions)
def test_thesis_form_never_raises_or_nans(direction):
    chi = math.degrees(math.atan2(direction[1], direction[0]))
    gamma = math.degrees(math.atan2(-direction[2], math.hypot(direction[0], direction[1])))
    traj = simulate(direction_scenario(chi, gamma), form="thesis", dt=0.05)
    assert np.all(np.isfinite(traj.position)) and np.all(np.isfinite(traj.velocity))
    m = traj.metrics()
    assert math.isfinite(m.clearance) and math.isfinite(m.plane_deviation)
    assert (traj.status == "ok") == (
        not m.sphere_crossed
        and m.plane_deviation <= 1e-6
        and m.settled
        and m.rejoin_offset <= 1e-6
    )


# --------------------------------------------------------------------------- comparison
def test_compare_forms_on_table_3():
    table = compare_forms(thesis_scenario(3))
    assert list(table.columns) == list(COMPARISON_COLUMNS)
    assert list(table.index) == ["geometric", "thesis"]
    geo, th = table.loc["geometric"], table.loc["thesis"]
    assert geo["clearance"] == pytest.approx(0.0, abs=1e-6) and geo["status"] == "ok"
    assert th["clearance"] < -5 and th["plane_deviation"] > 0.1
    assert th["settle_time"] > geo["settle_time"]
    assert geo["peak_a_lat_g"] == pytest.approx(18.0 / 9.80665, rel=1e-8)


def test_compare_directions_reports_the_singular_ones():
    dirs = [SINGULAR["straight up"], SINGULAR["level south"], (60.0, 30.0)]
    table = compare_directions(dirs, dt=0.05)
    assert len(table) == 6 and table.index.names == ["heading_deg", "elevation_deg", "form"]
    geo = table.xs("geometric", level="form")
    assert geo["settled"].all() and (geo["clearance"] > -1e-6).all()
    thesis = table.xs("thesis", level="form")
    assert thesis["detail"].str.contains("cannot avoid").sum() == 2
    assert list(thesis["status"]) == ["Collision", "Collision", "Sphere_Violated"]
    assert isinstance(table["status"].dtype, pd.CategoricalDtype)


def test_cli_prints_the_comparison(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    add_simulate_command(parser.add_subparsers())
    png = tmp_path / "t3.png"
    args = parser.parse_args(
        [
            "simulate",
            "--scenario",
            "thesis-3",
            "--form",
            "thesis",
            "--plot",
            str(png),
            "--dt",
            "0.05",
        ]
    )
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "thesis form" in out and "form comparison" in out and "plane_deviation" in out
    assert "geometric: ok" in out and png.stat().st_size > 10_000


@pytest.mark.parametrize("scale", [1e-200, 1.0, 1e200])
def test_an_avoidance_vector_of_any_magnitude_gives_its_direction(scale):
    # the vector is scaled by its largest component before it is measured: 1e200 does not
    # overflow into "parallel to the velocity", 1e-200 does not underflow into it
    from ccm_opt.models.frames import avoidance_direction

    n = avoidance_direction([30.0, 0.0, 0.0], [0.0, 3.0 * scale, 4.0 * scale])
    np.testing.assert_allclose(n, [0.0, 0.6, 0.8], rtol=0, atol=1e-15)
    with pytest.raises(InvalidParameterError) as err:
        avoidance_direction([30.0, 0.0, 0.0], [2.0 * scale, 0.0, 0.0])
    assert err.value.parameter == "avoidance"
