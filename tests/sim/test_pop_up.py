"""Pop-up obstacles (issue 14 item 1): never reacted to before ``pop_up_time``, then as usual.

Expected values are closed forms of the straight cruise (the vehicle at ``start + V t``) and
of Eq. 4.8, or replays of the same encounter without the pop-up.
"""

import dataclasses
import math

import numpy as np
import pytest

from ccm_opt.errors import InvalidParameterError
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.replay import simulate
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.sensors import Sensor
from ccm_opt.studies.thesis import scenario as thesis_scenario


def _popping(scenario, pop_up_time, **kwargs):
    obstacle = scenario.obstacle
    popped = Obstacle(obstacle.center, obstacle.radius, obstacle.motion, pop_up_time=pop_up_time)
    return dataclasses.replace(scenario, obstacle=popped, **kwargs)


def _range_at(scenario, t):
    """Distance from the straight cruise at time ``t`` to the static obstacle's centre."""
    position = np.add(scenario.start, np.multiply(scenario.velocity, t))
    return float(np.linalg.norm(np.subtract(scenario.obstacle.center, position)))


@pytest.fixture(scope="module")
def today():
    return simulate(thesis_scenario(1))


@pytest.mark.parametrize("pop_up_time", [None, 0, 0.0])
def test_no_pop_up_is_todays_replay(today, pop_up_time):
    traj = simulate(_popping(thesis_scenario(1), pop_up_time))
    assert traj.scenario.obstacle.pop_up_time is None
    np.testing.assert_array_equal(traj.t, today.t)
    np.testing.assert_allclose(traj.position, today.position, rtol=0, atol=1e-9)
    assert [e.name for e in traj.events] == [e.name for e in today.events]


def test_pop_up_before_detection_flies_todays_maneuver(today):
    # the natural detection (t = 3.23 s) comes after the pop-up: the same maneuver
    traj = simulate(_popping(thesis_scenario(1), 1.0))
    assert [e.name for e in traj.events] == [e.name for e in today.events]
    for ours, theirs in zip(traj.events, today.events, strict=True):
        assert ours.time == pytest.approx(theirs.time, abs=1e-9)
    np.testing.assert_allclose(traj.plan.radius, today.plan.radius, rtol=1e-12)
    assert traj.status == today.status == "ok"


def test_pop_up_inside_dd_is_detected_there_at_eq_4_8():
    base = thesis_scenario(1)
    t_dd = (math.hypot(150, 150) - base.detection_distance) / base.speed  # today's detection
    pop_up_time = 3.5
    assert t_dd < pop_up_time
    traj = simulate(_popping(base, pop_up_time))
    detection = traj.events[0]
    assert detection.name == "detection"
    assert detection.time == pop_up_time
    rng = _range_at(base, pop_up_time)  # 63.64 m: inside dd = 75, outside r_sphere = 50
    r = base.r_sphere
    assert traj.plan.detection_distance == pytest.approx(rng, rel=1e-9)
    r2 = (rng**2 - r**2) / (2 * r)  # Eq. 4.8 at the actual range
    np.testing.assert_allclose(traj.plan.radius, [r2, r, r2], rtol=1e-9)
    assert traj.status == "ok"
    assert traj.metrics().min_distance >= r * (1 - 1e-8)  # the sphere is kept


def test_pop_up_inside_r_sphere_cannot_be_avoided():
    base = thesis_scenario(1)
    traj = simulate(_popping(base, 4.5))
    assert [(e.name, e.time) for e in traj.events] == [
        ("detection (inside the avoidance sphere)", 4.5)
    ]
    assert not traj.plan.feasible
    assert traj.plan.detection_distance == pytest.approx(_range_at(base, 4.5), rel=1e-9)
    assert _range_at(base, 4.5) < base.r_sphere
    assert "within r_sphere" in traj.detail and "no three-arc maneuver" in traj.detail
    assert traj.status == "Collision"  # ranked first: the obstacle is on the path


@pytest.mark.parametrize("pop_up_time", [2.0, 3.5, 4.5, 6.0, 50.0])
def test_never_reacted_to_before_pop_up(pop_up_time):
    traj = simulate(_popping(thesis_scenario(1), pop_up_time))
    assert all(e.time >= pop_up_time for e in traj.events)
    before = traj.t < min(pop_up_time, traj.t[-1])
    assert np.all(traj.region[before] == 0)
    # flown straight until then: on the commanded line
    s = traj.scenario
    straight = np.add(s.start, np.outer(traj.t[before], s.velocity))
    np.testing.assert_allclose(traj.position[before], straight, rtol=0, atol=1e-6)


def test_pop_up_after_the_pass_is_never_detected():
    traj = simulate(_popping(thesis_scenario(1), 50.0))
    assert traj.events == ()
    # the obstacle was physically there: the metrics measure it all along
    assert traj.metrics().min_distance < 1e-6
    assert traj.status == "Collision"


@pytest.mark.parametrize(("pop_up_time", "expected"), [(2.6, 2.75), (3.0, 3.0), (1.0, 2.25)])
def test_sensor_first_update_at_or_after_pop_up(pop_up_time, expected):
    base = thesis_scenario(1)
    sensor = Sensor(range=120.0, field_of_view=360.0, rate=4.0)
    # without the pop-up: the first update within range, ceil(t_range * rate) / rate
    t_range = (math.hypot(150, 150) - 120.0) / base.speed
    first = math.ceil(t_range * 4.0) / 4.0
    assert first == 2.25
    # with it: the first update at or after the pop-up inside the footprint
    assert expected == max(first, math.ceil(pop_up_time * 4.0) / 4.0)
    traj = simulate(_popping(base, pop_up_time), sensor=sensor)
    assert traj.events[0].name == "detection"
    assert traj.events[0].time == pytest.approx(expected, abs=1e-12)
    assert traj.plan.detection_distance == pytest.approx(_range_at(base, expected), rel=1e-9)
    assert traj.status == "ok"


def test_noisy_sensor_draws_are_those_without_pop_up():
    base = thesis_scenario(1)
    sensor = Sensor(range=120.0, field_of_view=90.0, rate=10.0, range_noise=5.0, seed=7)
    free = simulate(base, sensor=sensor)
    late = simulate(_popping(base, 1.0), sensor=sensor)  # before any update could see it
    assert free.events[0].time > 1.0
    assert late.events[0].time == free.events[0].time


def test_toml_round_trip(tmp_path):
    popped = _popping(thesis_scenario(1), 4.0)
    data = popped.to_dict()
    assert data["obstacle"]["pop_up_time"] == 4.0
    assert "pop_up_time" not in thesis_scenario(1).to_dict()["obstacle"]
    assert Scenario.from_dict(data) == popped
    path = popped.to_toml(tmp_path / "pop.toml")
    assert "pop_up_time = 4.0" in path.read_text()
    assert Scenario.from_toml(path) == popped


def test_moving_pop_up_round_trip():
    intruder = Obstacle([1100, 0, 0], 20.0, velocity=[-25, 0, 0], pop_up_time=2.5)
    assert intruder.pop_up_time == 2.5
    assert intruder.position(4.0).tolist() == [1000.0, 0.0, 0.0]


@pytest.mark.parametrize("bad", [-1.0, -1e-9, math.nan, math.inf, "soon", True, [1.0]])
def test_bad_pop_up_time_refused(bad):
    with pytest.raises(InvalidParameterError, match=r"obstacle\.pop_up_time"):
        Obstacle([150, 150, 10], pop_up_time=bad)
    data = thesis_scenario(1).to_dict()
    data["obstacle"]["pop_up_time"] = bad
    with pytest.raises(InvalidParameterError, match=r"obstacle\.pop_up_time"):
        Scenario.from_dict(data)
