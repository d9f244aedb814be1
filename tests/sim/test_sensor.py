"""The sensor model: the perfect sensor is today's replay; a Sensor detects where it sees."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ccm_opt import Obstacle, PerfectSensor, Scenario, Sensor, simulate, thesis
from ccm_opt.errors import InvalidParameterError
from ccm_opt.sim.sensors import SensorModel, bearing_angle


def _head_on(**kw) -> Scenario:
    return Scenario(
        start=[0, 0, 0],
        velocity=[30, 0, 0],
        r_sphere=50.0,
        detection_distance=150.0,
        obstacle=Obstacle([300, 0, 0], **kw),
    )


def _intruder() -> Scenario:
    return Scenario(
        start=[0, 0, 0],
        velocity=[30, 0, 0],
        r_sphere=50.0,
        detection_distance=150.0,
        obstacle=Obstacle([300, -60, 0], velocity=[0, 10, 0]),
    )


CASES = [thesis.scenario(1), thesis.scenario(2), thesis.scenario(3), _intruder()]


def _same(a, b, tol):
    assert [(e.name, e.region_from, e.region_to) for e in a.events] == [
        (e.name, e.region_from, e.region_to) for e in b.events
    ]
    assert np.allclose([e.time for e in a.events], [e.time for e in b.events], atol=1e-12)
    assert a.t.shape == b.t.shape
    assert np.max(np.abs(a.position - b.position)) <= tol
    assert a.status == b.status


@pytest.mark.parametrize("scenario", CASES, ids=["t1", "t2", "t3", "intruder"])
def test_perfect_sensor_is_the_default_replay_exactly(scenario):
    a, b = simulate(scenario), simulate(scenario, sensor=PerfectSensor())
    _same(a, b, 0.0)
    assert [e.time for e in a.events] == [e.time for e in b.events]
    assert isinstance(a.sensor, PerfectSensor)
    assert a.metrics().detection_range == pytest.approx(scenario.detection_distance, rel=1e-9)


@pytest.mark.parametrize("scenario", CASES, ids=["t1", "t2", "t3", "intruder"])
def test_continuous_all_round_sensor_at_dd_is_the_perfect_sensor(scenario):
    sensor = Sensor(scenario.detection_distance, 360.0, None)
    _same(simulate(scenario), simulate(scenario, sensor=sensor), 1e-9)


@pytest.mark.parametrize("rate", [4.0, 10.0, 7.0])
def test_a_sensor_with_a_rate_detects_at_its_first_update_inside_range(rate):
    s, reach = _head_on(), 100.0
    traj = simulate(s, sensor=Sensor(reach, 90.0, rate))
    # independent: the straight cruise 30 t along x, the obstacle 300 m ahead
    k = np.arange(0, 200)
    first = int(k[300.0 - 30.0 * k / rate <= reach][0])
    det = traj.events[0]
    assert det.name == "detection"
    assert det.time == pytest.approx(first / rate, abs=1e-12)
    dist = 300.0 - 30.0 * first / rate
    assert traj.metrics().detection_range == pytest.approx(dist, rel=1e-12)
    # Eq. 4.8 with the actual range, and the sphere kept by the three arcs flown from there
    assert traj.plan.r2 == pytest.approx((dist**2 - 50.0**2) / (2 * 50.0), rel=1e-12)
    assert traj.status == "ok"
    assert traj.metrics().clearance == pytest.approx(0.0, abs=1e-6)


def test_a_narrow_field_of_view_that_never_sees_the_obstacle_is_never_reacted_to():
    s = Scenario(
        start=[0, 0, 0],
        velocity=[30, 0, 0],
        r_sphere=50.0,
        detection_distance=150.0,
        obstacle=Obstacle([300, 40, 0]),
    )
    # within 150 m the bearing is at least asin(40 / 150) = 15.5 deg > 5 deg
    assert math.degrees(math.asin(40 / 150)) > 5.0
    traj = simulate(s, sensor=Sensor(150.0, 10.0, 20.0))
    assert traj.events == () and traj.plan is None
    assert np.all(traj.region == 0)
    assert traj.status == "Sphere_Violated"
    assert "Detection_Missed" not in traj.status and "never had it in its footprint" in traj.detail
    assert math.isnan(traj.metrics().detection_range)


def test_detection_inside_the_avoidance_sphere_says_it_cannot_avoid():
    traj = simulate(_head_on(), sensor=Sensor(40.0, 360.0, 10.0))
    assert traj.events[0].name == "detection (inside the avoidance sphere)"
    assert traj.metrics().detection_range <= 40.0
    assert "within r_sphere 50 m: no three-arc maneuver" in traj.detail
    assert traj.status in ("Collision", "Sphere_Violated")


def test_the_same_seed_gives_the_same_replay_and_another_seed_another():
    s = _head_on()
    make = lambda seed: Sensor(100.0, 60.0, 50.0, range_noise=5.0, bearing_noise=1.0, seed=seed)  # noqa: E731
    a, b, c = (simulate(s, sensor=make(seed)) for seed in (1, 1, 2))
    _same(a, b, 0.0)
    assert a.events[0].time != c.events[0].time


def test_measured_range_and_bearing_errors_have_the_specified_statistics():
    sigma_r, sigma_b, n = 3.0, 2.0, 20000
    sensor = Sensor(150.0, 360.0, 10.0, range_noise=sigma_r, bearing_noise=sigma_b, seed=7)
    rel = np.tile([80.0, 60.0, 0.0], (n, 1))
    vel = np.tile([30.0, 0.0, 0.0], (n, 1))
    rng, bearing = sensor.measure(sensor.generator(), rel, vel)
    err_r, err_b = rng - 100.0, bearing - math.degrees(math.atan2(60.0, 80.0))
    for err, sigma in ((err_r, sigma_r), (err_b, sigma_b)):
        assert abs(err.mean()) < 4 * sigma / math.sqrt(n)
        assert abs(err.std(ddof=1) / sigma - 1) < 4 / math.sqrt(2 * n)
    # the two draws of an update are independent
    assert abs(np.corrcoef(err_r, err_b)[0, 1]) < 4 / math.sqrt(n)


def test_bearing_angle_against_closed_forms():
    assert bearing_angle([0, 100, 0], [30, 0, 0]) == pytest.approx(90.0)
    assert bearing_angle([-50, 0, 0], [30, 0, 0]) == pytest.approx(180.0)
    assert bearing_angle([100, 0, 100], [30, 0, 0]) == pytest.approx(45.0)


def test_sensors_implement_the_protocol():
    assert isinstance(PerfectSensor(), SensorModel)
    assert isinstance(Sensor(100.0, 90.0, 10.0), SensorModel)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(range=-1.0), "range"),
        (dict(range=0.0), "range"),
        (dict(field_of_view=0.0), "field_of_view"),
        (dict(field_of_view=361.0), "field_of_view"),
        (dict(rate=0.0), "rate"),
        (dict(range_noise=-0.1), "range_noise"),
        (dict(bearing_noise=-0.1), "bearing_noise"),
        (dict(seed=-1), "seed"),
        (dict(rate=None, range_noise=1.0), "rate"),
    ],
)
def test_bad_sensor_input_is_refused_naming_the_field(kwargs, name):
    args = dict(range=100.0, field_of_view=90.0, rate=10.0) | kwargs
    with pytest.raises(InvalidParameterError, match=name):
        Sensor(**args)


def test_simulate_refuses_what_is_not_a_sensor_and_the_thesis_form_with_one():
    with pytest.raises(InvalidParameterError, match="sensor"):
        simulate(thesis.scenario(1), sensor="lidar")
    with pytest.raises(InvalidParameterError, match="sensor"):
        simulate(thesis.scenario(3), form="thesis", sensor=Sensor(100.0, 90.0, 10.0))
