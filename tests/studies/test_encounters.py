"""Intruder encounter classes: the straight flights collide (or miss by ``miss``) at the
collision point, checked by brute force on the two lines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ccm_opt import InvalidParameterError
from ccm_opt.studies.encounters import ENCOUNTER_CLASSES, intruder_scenario


def closest(s, t_end):
    t = np.linspace(0.0, t_end, 400_001)
    vehicle = np.asarray(s.start) + np.outer(t, s.velocity)
    gap = np.linalg.norm(s.obstacle.position(t) - vehicle, axis=1)
    k = int(np.argmin(gap))
    return t[k], gap[k], t[1] - t[0]


@settings(max_examples=25, deadline=None)
@given(
    theta=st.floats(-math.pi, math.pi),
    ratio=st.floats(0.0, 2.0),
    miss=st.floats(-300.0, 300.0),
)
def test_the_straight_flights_meet_at_the_collision_point(theta, ratio, miss):
    v = 75.0
    u = ratio * v
    closing = math.hypot(v - u * math.cos(theta), u * math.sin(theta))
    if closing < 1.0:
        return  # nearly the vehicle's own velocity: covered by the refusal test
    s = intruder_scenario(theta, u, speed=v, miss=miss)
    t_c = 1.25 * s.detection_distance / closing
    t, gap, dt = closest(s, 2 * t_c)
    assert t == pytest.approx(t_c, abs=2 * dt)
    assert gap == pytest.approx(abs(miss), abs=closing * dt + 1e-9)
    start_range = np.linalg.norm(np.subtract(s.obstacle.position(0.0), s.start))
    assert start_range > s.detection_distance
    np.testing.assert_allclose(np.linalg.norm(s.obstacle.velocity(0.0)), u, atol=1e-12)


@pytest.mark.parametrize("name", list(ENCOUNTER_CLASSES))
def test_the_classes_fly_their_crossing_angle(name):
    s = intruder_scenario(name, 30.0)
    u = s.obstacle.velocity(0.0)
    angle = math.acos(np.clip(u @ np.asarray(s.velocity) / (30.0 * s.speed), -1, 1))
    assert angle == pytest.approx(abs(ENCOUNTER_CLASSES[name]), abs=1e-12)
    assert s.plane == "horizontal" and name in s.name


def test_a_static_intruder_is_the_thesis_obstacle_on_the_path():
    s = intruder_scenario("head-on", 0.0, speed=75.0, detection_distance=400.0)
    assert s.obstacle.velocity(3.0).tolist() == [0.0, 0.0, 0.0]
    assert s.obstacle.center == pytest.approx((500.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(crossing_angle="sideways", intruder_speed=10.0), "crossing_angle"),
        (dict(crossing_angle=0.0, intruder_speed=75.0), "intruder_speed"),
        (dict(crossing_angle=1.0, intruder_speed=-1.0), "intruder_speed"),
        (dict(crossing_angle=math.nan, intruder_speed=10.0), "crossing_angle"),
        (dict(crossing_angle=math.pi, intruder_speed=10.0, lead_time=1.0), "lead_time"),
        (dict(crossing_angle=math.pi, intruder_speed="10"), "intruder_speed"),
    ],
)
def test_bad_encounters_are_refused(kwargs, name):
    with pytest.raises(InvalidParameterError, match=f"^{name}="):
        intruder_scenario(**kwargs)


# ---- the studies ------------------------------------------------------------------------------


def test_the_laws_compared_on_a_crossing_intruder():
    from ccm_opt.studies.encounters import compare_intruder_laws

    s = intruder_scenario("crossing", 25.0)
    table, flights = compare_intruder_laws(s)
    assert list(table.index) == ["ccm", "cone", "optimal"]
    # recomputed here from the flights and the obstacle's own motion model
    for law, path in flights.items():
        gap = np.linalg.norm(path.position - s.obstacle.position(path.t), axis=1)
        assert table.loc[law, "min_distance"] == pytest.approx(gap.min(), rel=1e-12)
        assert table.loc[law, "separation"] == pytest.approx(gap.min() - 50.0, rel=1e-12)
    keep = 150.0 * (1 - 1e-6)
    assert table.loc["ccm", "min_distance"] >= keep and table.loc["cone", "min_distance"] >= keep
    assert 50.0 * (1 - 1e-6) <= table.loc["optimal", "min_distance"] < 150.0
    assert table.loc["optimal", "energy"] < table[["energy"]].drop("optimal").min().item()
    with pytest.raises(InvalidParameterError, match=r"^laws="):
        compare_intruder_laws(s, ["fastest"])


def test_the_detection_range_needed_grows_head_on_and_is_the_static_one_at_rest():
    from ccm_opt.studies.encounters import detection_range_study

    table = detection_range_study([0.0, 20.0, 40.0], ["head-on"])
    static = math.sqrt(3) * 75.0**2 / (5 * 9.80665)  # R_min = V^2/a_max meets R_max at dd
    need = table["detection_distance_needed"].to_numpy()
    assert need[0] == pytest.approx(static, rel=1e-5)
    assert np.all(np.diff(need) > 0)
    np.testing.assert_allclose(table["closing_speed"], [75.0, 95.0, 115.0])
    with pytest.raises(InvalidParameterError, match=r"^classes="):
        detection_range_study([10.0], ["sideways"])


def test_an_optimal_radius_is_refused_against_a_moving_obstacle():
    import ccm_opt

    moving = intruder_scenario("crossing", 25.0).replace(r_sphere="optimal")
    with pytest.raises(InvalidParameterError, match="optimize_encounter"):
        ccm_opt.simulate(moving)
    at_rest = intruder_scenario("crossing", 0.0).replace(r_sphere="optimal")
    expected = ccm_opt.optimize_radius(75.0, 600.0, 50.0, 5 * 9.80665).r_sphere
    assert ccm_opt.simulate(at_rest).r_sphere == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("law", ["ccm", "cone"])
def test_the_cli_flies_intruder_presets_with_either_law(law, capsys):
    from ccm_opt.cli import main

    assert main(["simulate", "--scenario", "intruder-crossing", "--guidance", law]) == 0
    out = capsys.readouterr().out
    assert "intruder crossing, U 25 m/s" in out and "status     ok" in out
